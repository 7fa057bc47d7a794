"""The robot model: URDF kinematic tree (urdf_tree.py) and our robot_state_publisher (node.py)."""
