"""Headless PyBullet (and ODE) simulator of the Mini-RASSOR, plus its ROS bridge node."""
