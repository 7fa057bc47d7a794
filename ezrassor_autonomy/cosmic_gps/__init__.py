"""Cosmic GPS: latitude/longitude from a zenith star image (Earth and Moon).

Pure cores (numpy in/out, no rospy): image, stars, catalog, identify, position, sky, camera, simulate, solver.
The rospy shell is node.py; the command-line tool is cli.py.
"""
