# park_ranger: DEM-based discrete particle filter for absolute position (issue 4). Private params of the node.
# --- map DEM ---
dem_path: ""                   # DEM file: .npz (heights, cell_m[, origin_xy]) / .npy, or any format terrain/dem.py reads
dem_cell_m: 0.0                # metres per DEM cell when the file does not say (0 = take it from the file)
dem_origin_xy: []              # map-frame (x, y) of heights[0, 0]; empty = from the file, else the DEM is centred on 0,0
dem_centred: false             # true: put the DEM centre on the map origin (what the simulator's "dem" world does)
# (without dem_path the node takes the launch's `dem` (the simulator's DEM file, centred) or `world` + `seed`
#  (+ world_args): the simulator's ground-truth terrain, rebuilt with ezrassor_sim_bullet.terrain_gen)
dem_downsample: 2              # average k x k DEM cells into one: the moon world's 0.25 m -> 0.5 m (faster)
# --- inputs / outputs ---
input: depth                   # depth: depth/image_raw + depth/camera_info | cloud: depth/points (any frame, via tf)
map_frame: map                 # frame of park_ranger/pose and park_ranger/weights
base_frame: base_link          # rover frame the camera transform is looked up from
use_tf: true                   # look up base_link <- camera from tf; false = use the camera_* values below
camera_x_m: 0.40               # fallback camera mount: forward of base_link (URDF)
camera_z_m: 0.35               # fallback: above base_link (0.53 m above flat ground)
camera_pitch_deg: 15.5         # fallback: pitched down
depth_stride: 2                # use every Nth depth pixel in both axes (cells are >= 0.25 m; 4x fewer points)
reduce: mean                   # several points in a cell: mean | max (the seed) | min
period_s: 5.0                  # one filter update per period (the seed's period)
max_input_age_s: 2.0           # skip an update if the newest cloud/odometry is older than this
publish_when_ambiguous: true   # publish an ambiguous fix anyway, with its (large) covariance inflated as below
ambiguous_variance_m2: 10000.0 # covariance floor (x, y) of an ambiguous fix: consumers gate it out
publish_weights: true          # park_ranger/weights nav_msgs/OccupancyGrid (0-100 = weight / max weight)
# --- the filter (ezrassor_autonomy/park_ranger/filter.py ParkRangerConfig) ---
filter:
  likelihood: residual         # residual (bench_park_ranger: best under noise + outliers) | zncc | hist (the seed)
  hist_method: correl          # for hist: correl (the seed) | chisqr | intersect | bhattacharyya
  hist_bins: 10                # for hist: bins per histogram, each over its own min..max (the seed)
  hist_power: 1.0              # for hist: weight *= similarity ** power (1 = the seed)
  noise_m: 0.05                # local DEM height noise, m: regularises ZNCC so flat terrain scores ~0
  zncc_temperature: 0.1        # ZNCC log-likelihood = (rho - 1) / temperature
  residual_sigma_m: 0.1        # residual: height noise per cell, m (after removing the unknown offset)
  residual_effective_cells: 20.0  # residual: independent cells per view (tempers correlated errors)
  min_overlap: 0.6             # share of the local DEM that must lie on the map for a score
  min_local_cells: 15          # fewer known local cells -> prediction only (rate-limited warning)
  heading_offsets_deg: [0.0]   # headings tried around the odometry heading (best kept per particle)
  motion_noise_frac: 0.05      # prediction noise std per metre travelled (each axis)
  motion_noise_min_m: 0.05     # prediction noise std added at every update, m
  map_yaw_offset_rad: 0.0      # map heading = odometry heading + this (odom and map share the heading)
  resample_threshold: 0.5      # residual resampling when neff = 1/sum(w^2) < threshold * N
  min_match_quality: 0.45      # posterior-weighted ZNCC of a view below this = the view does not fit (flagged)
  reset_after_inconsistent: 2  # that many misfit views in a row -> restart from the uniform prior (0 = never)
  ambiguity_radius_m: 2.0      # weight mass within this radius of the estimate ...
  ambiguity_min_mass: 0.6      # ... below this means ambiguous (multi-modal / flat)
  ambiguity_max_std_m: 3.0     # or a position std above this means ambiguous
  min_range_m: 0.5             # local DEM view wedge: nearest ground seen ahead of base_link
  max_range_m: 10.4            # farthest (10 m camera range + 0.4 m camera offset)
  hfov_deg: 74.0               # camera horizontal field of view
  seed: 0                      # random seed of the motion noise and resampling
