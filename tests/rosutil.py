"""Helpers for tests that start ROS: run a rostest file in its own master and report its output."""
import os
import subprocess

HERE = os.path.dirname(os.path.abspath(__file__))
ROS_TEST_DIR = os.path.join(HERE, "ros")


def run_rostest(test_file, args=(), timeout=300):
    """Run tests/ros/<test_file> with rostest (own master, random port); assert it passed."""
    path = os.path.join(ROS_TEST_DIR, test_file)
    cmd = ["rostest", "--text", path, *args]
    env = dict(os.environ)
    env.setdefault("ROS_HOME", os.path.join(HERE, "..", "build", "ros_home"))
    proc = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, timeout=timeout,
                          env=env)
    out = proc.stdout
    ok = proc.returncode == 0 and "RESULT: SUCCESS" in out and "RESULT: FAIL" not in out
    assert ok, f"rostest {test_file} failed (exit {proc.returncode}):\n{out[-6000:]}"
    return out
