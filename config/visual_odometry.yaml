# visual_odometry (ezrassor_autonomy/odometry/vo_node.py): private parameters.

# Motion estimator: "features" (ours: corners + LK + 3-D RANSAC + PnP refinement) or OpenCV 5's RGB-D
# odometry cv2.Odometry: "cv_rgbd" (photometric + ICP), "cv_depth" (ICP only), "cv_rgb" (photometric only).
# Default "features": in bench_odometry on course50 frames it is ~2x faster and ~5x more accurate per frame
# than cv_rgbd (44 vs 19 fps at 320x240; 1.7 vs 8.2 mm mean per-frame error, cv_rgbd has 5-12 cm outliers).
backend: features
# Process at 1/downscale of the camera resolution (640x480 -> 320x240 at 2): ~2x the rate, per-frame error
# 1.7 mm instead of 1.0 mm; leaves CPU for the rest of the stack on a 2-core machine.
downscale: 2
# Depth range used (m); the simulated camera's clip range is 0.105-10 m and depth noise grows with z^2.
min_depth: 0.2
max_depth: 8.0
# goodFeaturesToTrack: at most this many corners per keyframe, quality level, min spacing (px at 640 wide).
max_features: 300
feature_quality: 0.005
feature_min_distance: 10.0
# Pyramidal Lucas-Kanade window (px at 640 wide) and pyramid levels.
lk_window: 15
lk_levels: 3
# Forward-backward check: a track whose backward flow misses its start by more than this (px) is dropped.
fb_threshold: 1.0
# RANSAC over 3-point samples (3-D to 3-D, Kabsch): iterations, inlier distance 0.02 m + 0.01 m per m of depth.
ransac_iterations: 120
inlier_threshold: 0.02
inlier_threshold_per_m: 0.01
# After PnP refinement: inliers must reproject within this many px (at 640 wide).
reprojection_threshold: 2.0
# Failure (status + covariance 1e6) below this many inliers, or below this fraction of the tracked features.
min_inliers: 25
min_inlier_ratio: 0.3
# New keyframe when fewer than this many features are still tracked, or the camera moved this far / turned
# this much since the keyframe. Between keyframes motion is measured against the keyframe: no drift at rest.
keyframe_min_tracked: 120
keyframe_distance: 0.15
keyframe_angle_deg: 10.0
# Covariance model: pixel noise (px), and floors of the per-frame translation (m) / rotation (rad) sigma.
# Calibrated on course50 frames (bench_odometry: mean per-frame error 0.8 mm, 0.025 deg at 320x240): the
# floors are about twice the measured per-axis error, so the EKF weighs VO above slipping wheels.
pixel_sigma: 0.35
min_translation_sigma: 0.0015
min_rotation_sigma: 0.001
# A frame-to-frame jump beyond these is refused as a failure (m, deg).
max_translation_per_frame: 0.5
max_rotation_per_frame_deg: 30.0
# cv2.Odometry backends only: median filter on depth (0, 3 or 5 px); without it cv2.Odometry reports
# success with zero motion on noisy depth.
cv_depth_median: 5
# cv2.Odometry backends only: fixed per-frame sigma of translation (m) and rotation (rad) for the covariance
# (it reports no inliers); its measured mean error on course50 frames.
cv_translation_sigma: 0.008
cv_rotation_sigma: 0.0015

# Frames of the published odometry: pose of base_frame_id in odom_frame_id (the base pose at the first frame).
odom_frame_id: visual_odom
base_frame_id: base_link
# Colour and depth images are paired when their stamps differ by at most this (s).
max_sync_dt: 0.02
# On failure publish a zero twist with covariance 1e6 (true) or nothing (false).
publish_on_failure: true
# Broadcast odom_frame_id -> base_frame_id on tf. Keep false when the EKF publishes odom -> base_link
# (base_link cannot have two parents).
publish_tf: false
# Node: use at most this many frames per second (0 = every frame). The covariance model above was calibrated on 10 Hz
# frame pairs; a faster camera (mission.launch's 20 Hz, for the obstacle scan's sake) would otherwise double the
# VO updates the EKF fuses as independent, and the CPU VO takes.
max_rate: 10.0
