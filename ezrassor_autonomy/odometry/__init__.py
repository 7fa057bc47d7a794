"""Odometry: an extended Kalman filter with robot_localization's parameters, and RGB-D visual odometry.

Pure cores (numpy in, numpy out): ekf.py, visual_odometry.py. rospy shells: ekf_node.py, vo_node.py.
"""
