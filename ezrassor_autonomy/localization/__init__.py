"""Global localization: fuse relative odometry with absolute fixes into the map->odom transform."""
