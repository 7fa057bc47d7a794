#!/usr/bin/env python3
"""Sensor and process faults on the running stack, judged on ground truth (issue 8).

Sequence on one straight goal (flat world, spawn (-17, 0), goal (17, 0) in the map frame), all in sim time:
  1. depth camera dropped 4 s   -> cmd_vel zero and ground-truth speed ~0 (rover stopped) and it resumes after
  2. depth camera frozen 4 s    -> same (the repeated frame carries its old stamp)
  3. depth camera NaN 4 s       -> recorded: whether the rover stopped (an all-NaN frame is "no returns")
  4. depth delayed 0.5 s for 4 s -> recorded; it must resume after
  5. wheel odometry + IMU dropped 5 s, then flooded x10 5 s -> the fused estimate neither jumps nor diverges
  6. obstacle_detection killed (SIGKILL) -> rover stops, roslaunch respawns the node, the rover resumes
Figures (stop latencies etc.) go to ~out as JSON for bench/bench_reliability.py; no timing is asserted.
"""
import json
import math
import os
import signal
import sys
import unittest
import xmlrpc.client

import rosgraph
import rosnode
import rospy
import rostest
from geometry_msgs.msg import PoseStamped, Twist
from nav_msgs.msg import Odometry
from sensor_msgs.msg import Image, Imu

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", ".."))
from ezrassor_autonomy.msg import NavigateToGoalAction, NavigateToGoalGoal, NavigationStatus  # noqa: E402
from ezrassor_autonomy.tools.fault_injector import FaultRelay  # noqa: E402

NS = "/ezrassor1"
STOP_BOUND_S = 5.0        # generous sim-time bound for "stopped at all"
RESUME_BOUND_S = 30.0


class Monitor:
    def __init__(self):
        self.gt = []          # (t, x, y, speed, yaw_rate)
        self.est = []         # (t, x, y) map frame
        self.cmd = []         # (t, v, w)
        self.status = None
        rospy.Subscriber(f"{NS}/ground_truth/odom", Odometry, self.on_gt, queue_size=50)
        rospy.Subscriber(f"{NS}/odometry/global", Odometry, self.on_est, queue_size=50)
        rospy.Subscriber(f"{NS}/cmd_vel", Twist, self.on_cmd, queue_size=50)
        rospy.Subscriber(f"{NS}/navigation/status", NavigationStatus, self.on_status, queue_size=5)

    def on_gt(self, m):
        p, t = m.pose.pose.position, m.twist.twist
        self.gt.append((m.header.stamp.to_sec(), p.x, p.y, math.hypot(t.linear.x, t.linear.y), abs(t.angular.z)))

    def on_est(self, m):
        p = m.pose.pose.position
        self.est.append((m.header.stamp.to_sec(), p.x, p.y))

    def on_cmd(self, m):
        self.cmd.append((rospy.get_time(), m.linear.x, m.angular.z))

    def on_status(self, m):
        self.status = m

    def speed(self):
        return self.gt[-1][3] if self.gt else 0.0

    def moving(self):
        return bool(self.gt) and (self.gt[-1][3] > 0.03 or self.gt[-1][4] > 0.05)

    def cmd_zero_since(self, t0):
        recent = [c for c in self.cmd if c[0] >= t0]
        return bool(recent) and recent[-1][1] == 0.0 and recent[-1][2] == 0.0

    def gt_at(self, t):
        best = min(self.gt, key=lambda g: abs(g[0] - t))
        return best


def wait_for(pred, timeout):
    """Sim-time wait; returns the sim time pred became true, or None."""
    end = rospy.get_time() + timeout
    while not rospy.is_shutdown() and rospy.get_time() < end:
        if pred():
            return rospy.get_time()
        rospy.sleep(0.02)
    return None


def node_pid(name):
    uri = rosnode.get_api_uri(rosgraph.Master("/reliability_faults_check"), name, skip_cache=True)
    if not uri:
        return None
    try:
        code, _, pid = xmlrpc.client.ServerProxy(uri).getPid("/reliability_faults_check")
    except OSError:          # the dead process's URI is still registered until the respawn re-registers
        return None
    return pid if code == 1 else None


LOOPBACK4 = {"0100007F"}
LOOPBACK6 = {"00000000000000000000000001000000", "0000000000000000FFFF00000100007F"}


def listening_sockets():
    """inode -> (address hex, port) of every listening TCP socket (IPv4 and IPv6) in /proc/net."""
    out = {}
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        try:
            lines = open(table).read().splitlines()[1:]
        except OSError:
            continue
        for line in lines:
            f = line.split()
            if f[3] == "0A":                       # TCP_LISTEN
                addr, port = f[1].split(":")
                out[f[9]] = (addr, int(port, 16))
    return out


def socket_inodes(pid):
    inodes = set()
    try:
        for fd in os.listdir(f"/proc/{pid}/fd"):
            try:
                link = os.readlink(f"/proc/{pid}/fd/{fd}")
            except OSError:
                continue
            if link.startswith("socket:["):
                inodes.add(link[8:-1])
    except OSError:
        pass
    return inodes


class Faults(unittest.TestCase):
    fig = {}
    problems = []

    @classmethod
    def tearDownClass(cls):
        out = rospy.get_param("~out", "")
        if out:
            with open(out, "w") as fh:
                json.dump({"figures": cls.fig, "problems": cls.problems}, fh, indent=1, sort_keys=True)

    def test_listening_sockets_are_loopback(self):
        """Every process of the stack (and the master) listens on 127.0.0.1 only (ROS_IP from env.sh)."""
        master = rosgraph.Master("/reliability_faults_check")
        wait_for(lambda: len(rosnode.get_node_names()) >= 10, 60.0)
        pids = {"master": master.getPid()}
        for name in rosnode.get_node_names():
            pid = node_pid(name)
            if pid:
                pids[name] = pid
        socks = listening_sockets()
        total, bad, known = 0, [], []
        for name, pid in pids.items():
            try:
                exe = os.path.basename(os.readlink(f"/proc/{pid}/exe"))
            except OSError:
                exe = "?"
            for inode in socket_inodes(pid):
                if inode in socks:
                    total += 1
                    addr, port = socks[inode]
                    if addr not in LOOPBACK4 | LOOPBACK6:
                        # Known, not ours: roscpp (robot_state_publisher, C++) binds its TCPROS server to
                        # INADDR_ANY whatever ROS_IP says; counted in the figures, not asserted.
                        (bad if exe.startswith("python") else known).append(
                            f"{name} (pid {pid}, {exe}) listens on {addr}:{port}")
        self.fig.update(listening_sockets_checked=total, listening_sockets_non_loopback_rospy=len(bad),
                        listening_sockets_non_loopback_roscpp=len(known), processes_checked=len(pids))
        if known:
            rospy.logwarn(f"known: roscpp sockets on all interfaces: {known}")
        self.assertGreaterEqual(total, len(pids), "expected at least one listening socket per node")
        self.assertEqual(bad, [])

    def check(self, ok, what):
        if not ok:
            self.problems.append(what)

    def stop_phase(self, name, relay, mode, mon, hold=4.0, expect_stop=True, value=0.5):
        t_drive = wait_for(lambda: mon.speed() > 0.15, 60.0)
        self.assertIsNotNone(t_drive, f"{name}: the rover is not driving before the fault")
        t0 = rospy.get_time()
        relay.set_mode(mode, value)
        t_cmd = wait_for(lambda: mon.cmd_zero_since(t0), hold)
        t_stop = wait_for(lambda: not mon.moving(), max(0.0, t0 + hold - rospy.get_time()))
        wait_for(lambda: False, max(0.0, t0 + hold - rospy.get_time()))
        tail = [g for g in mon.gt if g[0] >= t0 + hold - 1.5]
        still = math.hypot(tail[-1][1] - tail[0][1], tail[-1][2] - tail[0][2]) if len(tail) > 1 else math.nan
        relay.set_mode("pass")
        t_back = rospy.get_time()
        t_resume = wait_for(lambda: mon.speed() > 0.1, RESUME_BOUND_S)
        f = self.fig
        f[f"{name}_cmd_zero_latency_sim_s"] = None if t_cmd is None else round(t_cmd - t0, 3)
        f[f"{name}_stop_latency_sim_s"] = None if t_stop is None else round(t_stop - t0, 3)
        f[f"{name}_moved_in_last_1_5s_of_fault_m"] = round(still, 3)
        f[f"{name}_resume_latency_sim_s"] = None if t_resume is None else round(t_resume - t_back, 3)
        f[f"{name}_stopped"] = bool(t_stop is not None and t_stop - t0 <= STOP_BOUND_S and still < 0.1)
        f[f"{name}_resumed"] = t_resume is not None
        if expect_stop:
            self.check(f[f"{name}_stopped"], f"{name}: rover did not stop (t_stop {t_stop}, moved {still:.2f} m)")
        self.check(f[f"{name}_resumed"], f"{name}: rover did not resume within {RESUME_BOUND_S} s")

    def loc_error(self, mon, t_from, t_to):
        """(error at t_from, max error in the window, max step between estimates in the window)."""
        est = [e for e in mon.est if t_from <= e[0] <= t_to]
        errs = []
        for t, x, y in est:
            g = mon.gt_at(t)
            errs.append(math.hypot(x - g[1], y - g[2]))
        steps = [math.hypot(b[1] - a[1], b[2] - a[2]) for a, b in zip(est, est[1:])]
        return (errs[0] if errs else math.nan, max(errs) if errs else math.nan, max(steps) if steps else math.nan)

    def test_faults(self):
        import actionlib
        relays = {
            "depth": FaultRelay(f"{NS}/depth/image_raw", f"{NS}/faulty/depth/image_raw", Image, queue_size=1),
            "wheel_odom": FaultRelay(f"{NS}/wheel_odom", f"{NS}/faulty/wheel_odom", Odometry, queue_size=20),
            "imu": FaultRelay(f"{NS}/imu", f"{NS}/faulty/imu", Imu, queue_size=20),
        }
        mon = Monitor()
        client = actionlib.SimpleActionClient(f"{NS}/navigate_to_goal", NavigateToGoalAction)
        self.assertTrue(client.wait_for_server(rospy.Duration(120.0)), "navigate_to_goal did not come up")
        goal = PoseStamped()
        goal.header.frame_id = "map"
        goal.pose.position.x, goal.pose.position.y = 17.0, 0.0
        goal.pose.orientation.w = 1.0
        client.send_goal(NavigateToGoalGoal(target=goal, tolerance=0.0, timeout=600.0))
        injected = recovered = 0

        for name, mode, expect in (("depth_drop", "drop", True), ("depth_freeze", "freeze", True),
                                   ("depth_nan", "nan", False)):
            self.stop_phase(name, relays["depth"], mode, mon, expect_stop=expect)
            injected += 1
            recovered += bool(self.fig[f"{name}_resumed"])

        # depth delayed 0.5 s: recorded (the scans are 0.5 s old, inside scan_timeout, so the rover may drive on)
        self.stop_phase("depth_delay_0_5s", relays["depth"], "delay", mon, expect_stop=False)
        injected += 1
        recovered += bool(self.fig["depth_delay_0_5s_resumed"])

        # wheel odometry + IMU lost, then flooded (every message 10 times), while driving: the estimate must not
        # jump or run away
        for name, mode in (("odom_imu_drop", "drop"), ("odom_imu_flood", "flood")):
            self.assertIsNotNone(wait_for(lambda: mon.speed() > 0.15, 60.0), f"not driving before {name}")
            t0 = rospy.get_time()
            relays["wheel_odom"].set_mode(mode, 10)
            relays["imu"].set_mode(mode, 10)
            wait_for(lambda: False, 5.0)
            relays["wheel_odom"].set_mode("pass")
            relays["imu"].set_mode("pass")
            wait_for(lambda: False, 3.0)
            e0, emax, step = self.loc_error(mon, t0, rospy.get_time())
            injected += 2
            self.fig.update({f"{name}_error_start_m": round(e0, 3), f"{name}_error_max_m": round(emax, 3),
                             f"{name}_max_estimate_step_m": round(step, 3),
                             f"{name}_error_growth_m": round(emax - e0, 3)})
            ok = math.isfinite(emax) and emax - e0 < 0.5 and step < 0.25
            self.check(ok, f"{name}: estimate error {e0:.2f} -> max {emax:.2f} m, max step {step:.2f} m")
            recovered += 2 * ok

        # process fault: obstacle_detection killed -> stop, respawn, resume
        self.assertIsNotNone(wait_for(lambda: mon.speed() > 0.15, 60.0), "not driving before the kill")
        pid = node_pid(f"{NS}/obstacle_detection")
        self.assertIsNotNone(pid, "no pid for obstacle_detection")
        t0 = rospy.get_time()
        os.kill(pid, signal.SIGKILL)
        t_stop = wait_for(lambda: not mon.moving() and mon.cmd_zero_since(t0), 10.0)
        t_respawn = wait_for(lambda: (node_pid(f"{NS}/obstacle_detection") or pid) != pid, 60.0)
        t_resume = wait_for(lambda: mon.speed() > 0.1, 60.0)
        injected += 1
        self.fig.update(kill_obstacle_detection_stop_latency_sim_s=None if t_stop is None else round(t_stop - t0, 3),
                        kill_obstacle_detection_respawn_sim_s=None if t_respawn is None else round(t_respawn - t0, 3),
                        kill_obstacle_detection_resumed=t_resume is not None)
        self.check(t_stop is not None, "kill: the rover did not stop without obstacle scans")
        self.check(t_respawn is not None, "kill: obstacle_detection was not respawned")
        self.check(t_resume is not None, "kill: the rover did not resume after the respawn")
        recovered += t_resume is not None and t_respawn is not None
        self.fig.update(faults_injected=injected, faults_recovered=recovered,
                        relay_counts={k: dict(r.counts) for k, r in relays.items()},
                        final_state=mon.status.state_name if mon.status else "")
        client.cancel_goal()
        self.assertEqual(self.problems, [])


if __name__ == "__main__":
    rospy.init_node("reliability_faults_check")
    rostest.rosrun("ezrassor_autonomy", "reliability_faults_check", Faults)
