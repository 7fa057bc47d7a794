"""A recorded bag replays with `rosbag play --clock` and rviz, under Xvfb with the project's config,
draws the obstacle scan (screenshot not blank, scan colour present)."""
import os
import shutil
import subprocess
import time

import numpy as np
import pytest

from ezrassor_autonomy.tools.processes import free_port, stop_group

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
RVIZ_CONFIG = os.path.join(ROOT, "rviz", "ezrassor.rviz")

pytestmark = [pytest.mark.ros, pytest.mark.skipif(shutil.which("rviz") is None or shutil.which("Xvfb") is None,
                                                  reason="rviz/Xvfb not installed (scripts/setup.sh installs them)")]


def write_bag(path, seconds=6.0):
    import rosbag
    import rospy
    from rosgraph_msgs.msg import Clock
    from tf2_msgs.msg import TFMessage

    from ezrassor_autonomy.ros_convert import make_laserscan, make_transform

    with rosbag.Bag(path, "w") as bag:
        n = int(seconds * 10)
        for k in range(n):
            t = rospy.Time.from_sec(100.0 + 0.1 * k)
            bag.write("/clock", Clock(clock=t), t)
            tfs = [make_transform("map", "odom", [0, 0, 0], [0, 0, 0, 1], stamp=t),
                   make_transform("odom", "base_link", [0.02 * k, 0, 0], [0, 0, 0, 1], stamp=t)]
            bag.write("/tf", TFMessage(transforms=tfs), t)
            ranges = np.full(200, np.inf)
            ranges[60:140] = 2.5                      # a wall 2.5 m ahead across the middle of the view
            scan = make_laserscan(ranges, -0.6458, 1.2916 / 199, 0.1, 10.0, stamp=t, frame_id="base_link")
            bag.write("/obstacle_detection/combined", scan, t)
    return path


def red_pixels(png):
    import cv2
    img = cv2.imread(png)          # BGR
    assert img is not None, f"no screenshot at {png}"
    img = img[70:700, 370:980]     # the 3-D view of the project's window layout (panels carry red icons too)
    b, g, r = img[..., 0].astype(int), img[..., 1].astype(int), img[..., 2].astype(int)
    return int(np.count_nonzero((r > 180) & (g < 70) & (b < 70))), float(img.std())


def test_rviz_draws_replayed_scan(tmp_path):
    bag = write_bag(str(tmp_path / "replay.bag"))
    port = free_port()
    display = f":{90 + port % 50}"
    env = dict(os.environ, ROS_MASTER_URI=f"http://127.0.0.1:{port}", DISPLAY=display,
               ROS_HOME=str(tmp_path / "ros_home"))
    env.pop("QT_QPA_PLATFORM", None)
    procs = []

    def start(cmd, **kw):
        p = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                             start_new_session=True, **kw)
        procs.append(p)
        return p

    try:
        start(["Xvfb", display, "-screen", "0", "1280x800x24", "-nolisten", "tcp"])
        start(["roscore", "-p", str(port)])
        deadline = time.time() + 20
        while time.time() < deadline:
            if subprocess.run(["rosparam", "set", "/use_sim_time", "true"], env=env,
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL).returncode == 0:
                break
            time.sleep(0.3)
        else:
            pytest.fail("roscore did not come up")
        subprocess.run(["rosparam", "set", "/robot_description", "-t", os.path.join(ROOT, "urdf", "ezrassor.urdf")],
                       env=env, check=True, stdout=subprocess.DEVNULL)
        start(["rviz", "-d", RVIZ_CONFIG])
        time.sleep(4.0)
        start(["rosbag", "play", "--clock", "-l", "-q", bag])
        shot = str(tmp_path / "rviz.png")
        count, std = 0, 0.0
        for _ in range(12):                     # rviz's first 3-D frame takes 1.4-3.2 s under llvmpipe
            time.sleep(1.5)
            subprocess.run(["import", "-window", "root", shot], env=env, check=True)
            count, std = red_pixels(shot)
            if count > 200:
                break
        keep = os.path.join(ROOT, "build", "test_artifacts")
        os.makedirs(keep, exist_ok=True)
        shutil.copy(shot, os.path.join(keep, "rviz_replay.png"))
        assert std > 10.0, "screenshot is blank"
        assert count > 200, f"only {count} scan-coloured pixels in the rviz screenshot"
    finally:
        stop_group(procs, grace_s=10.0 * len(procs))
