"""rviz_helpers node: trajectories as nav_msgs/Path and the planner's chosen heading as a PoseStamped arrow.

Subscribes  ground_truth/odom, odometry/filtered (nav_msgs/Odometry), navigation/status (NavigationStatus)
Publishes   ground_truth/path, odometry/path (nav_msgs/Path), navigation/heading (geometry_msgs/PoseStamped)
"""
import math

import rospy
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry, Path

from ezrassor_autonomy import master_reconnect
from ezrassor_autonomy import ros_convert as rc
from ezrassor_autonomy.geometry import quat_from_rpy, quat_multiply
from ezrassor_autonomy.visualization.trail import Trail


class PathRecorder:
    """Odometry -> Path decimated by distance, in a preallocated ring (visualization/trail.py): flat memory."""

    def __init__(self, in_topic, out_topic, min_step_m, max_poses, max_published):
        self.trail = Trail(max_poses, min_step_m)
        self.max_published = max_published
        self.pub = rospy.Publisher(out_topic, Path, queue_size=1, latch=True)
        self.last_odom = None
        rospy.Subscriber(in_topic, Odometry, self.on_odom, queue_size=10)

    def on_odom(self, msg):
        self.last_odom = msg
        p, o = msg.pose.pose.position, msg.pose.pose.orientation
        if self.trail.add(msg.header.stamp.to_sec(), (p.x, p.y, p.z), (o.x, o.y, o.z, o.w)):
            self.pub.publish(rc.make_path(self.trail.poses(self.max_published), msg.header.frame_id,
                                          msg.header.stamp))


class HeadingArrow:
    def __init__(self, pose_source):
        self.pose_source = pose_source
        self.pub = rospy.Publisher("navigation/heading", PoseStamped, queue_size=1)
        from ezrassor_autonomy.msg import NavigationStatus
        rospy.Subscriber("navigation/status", NavigationStatus, self.on_status, queue_size=1)

    def on_status(self, status):
        odom = self.pose_source.last_odom
        if odom is None or not math.isfinite(status.chosen_heading):
            return
        ps = PoseStamped(header=odom.header, pose=odom.pose.pose)
        o = odom.pose.pose.orientation
        q = quat_multiply([o.x, o.y, o.z, o.w], quat_from_rpy(0, 0, status.chosen_heading))
        ps.pose.orientation.x, ps.pose.orientation.y, ps.pose.orientation.z, ps.pose.orientation.w = q
        self.pub.publish(ps)


def main():
    master_reconnect.init_node("rviz_helpers")
    step = float(rospy.get_param("~min_step_m", 0.1))
    n = int(rospy.get_param("~max_poses", 20000))
    # the published Path is thinned to at most this many poses: its message (and rospy's buffers for it) stop
    # growing after ~200 m instead of at 2 km (the soak measured +6.5 % RSS with the whole ring published)
    m = int(rospy.get_param("~max_published_poses", 2000))
    PathRecorder("ground_truth/odom", "ground_truth/path", step, n, m)
    est = PathRecorder("odometry/filtered", "odometry/path", step, n, m)
    HeadingArrow(est)
    rospy.spin()
