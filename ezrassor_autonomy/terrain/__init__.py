"""Terrain data shared by the simulator and Park Ranger: DEM files <-> arrays (dem.py)."""
