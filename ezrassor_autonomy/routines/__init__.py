"""The original's routines on autonomous_toggles (drive, dig, dump, dock, full autonomy, stop) as a pure state
machine (machine.py) with arm limits, step timeouts and pre-emption; rospy shell: node.py.
"""
