"""park_ranger node: thin rospy shell around the Park Ranger particle filter.

Subscribes  depth/image_raw + depth/camera_info   (input: depth)   or   depth/points (input: cloud)
            odometry/filtered (nav_msgs/Odometry: displacement, heading, roll/pitch for levelling)
Publishes   park_ranger/pose      geometry_msgs/PoseWithCovarianceStamped in the map frame (x, y, covariance;
                                  yaw = odometry heading with a large variance: Park Ranger does not estimate it)
            park_ranger/ambiguous std_msgs/Bool (true when the weight mass is spread: do not trust the fix)
            park_ranger/weights   nav_msgs/OccupancyGrid (per-cell weight, 0-100 of the maximum) for rviz
Parameters: config/park_ranger.yaml (private). One filter update every period_s.
"""
import collections
import math

import numpy as np
import rospy
import tf2_ros
from geometry_msgs.msg import PoseWithCovarianceStamped
from nav_msgs.msg import OccupancyGrid, Odometry
from sensor_msgs.msg import CameraInfo, Image, PointCloud2
from std_msgs.msg import Bool

from ezrassor_autonomy import master_reconnect
from ezrassor_autonomy import ros_convert as rc
from ezrassor_autonomy.geometry import quat_from_rpy, rpy_from_quat
from ezrassor_autonomy.park_ranger.filter import ParkRanger, ParkRangerConfig
from ezrassor_autonomy.park_ranger.local_dem import (depth_to_local_dem, level_from_base, points_to_local_dem)
from ezrassor_autonomy.park_ranger.map_dem import downsample_mean, load_map_dem


def camera_mount(x, z, pitch_deg):
    """base_link <- optical frame for a camera at (x, 0, z) pitched down by pitch_deg (REP-103 optical axes)."""
    p = math.radians(pitch_deg)
    r_body = np.array([[math.cos(p), 0, math.sin(p)], [0, 1, 0], [-math.sin(p), 0, math.cos(p)]])
    r_opt = np.array([[0, 0, 1], [-1, 0, 0], [0, -1, 0]])
    t = np.eye(4)
    t[:3, :3] = r_body @ r_opt
    t[:3, 3] = [x, 0.0, z]
    return t


def simulator_world_dem(world, seed, world_args, downsample):
    """Simulation only: the ground-truth terrain of the simulator's world (the DEM an orbiter would provide).
    Imported lazily so the node has no simulator dependency otherwise."""
    from ezrassor_sim_bullet.terrain_gen import make_world
    spec = make_world(world, seed=seed, texture=False, **world_args)
    h = np.asarray(spec.heights, dtype=np.float64)
    cell, origin = float(spec.cell_m), tuple(spec.origin_xy)
    k = int(downsample)
    if k > 1:
        h = downsample_mean(h, k)
        origin = (origin[0] + (k - 1) * cell / 2.0, origin[1] + (k - 1) * cell / 2.0)
        cell *= k
    return h, cell, origin


class ParkRangerNode:
    def __init__(self):
        p = lambda name, default: rospy.get_param("~" + name, default)  # noqa: E731
        self.dem_path = p("dem_path", "")
        self.dem_cell = float(p("dem_cell_m", 0.0))
        origin = p("dem_origin_xy", [])
        self.dem_origin = tuple(origin) if origin else None
        self.dem_down = int(p("dem_downsample", 1))
        self.dem_centred = bool(p("dem_centred", False))
        # launch/autonomy.launch passes the simulator's choice: `dem` (the file the simulator drives on, centred
        # on the origin like its "dem" world) or `world` + `seed` (+ `world_args`) to rebuild its terrain
        self.sim_dem = p("dem", "")
        self.sim_world = p("world", "")
        self.sim_seed = int(p("seed", 0))
        self.sim_world_args = dict(p("world_args", {}) or {})
        self.input = p("input", "depth")
        if self.input not in ("depth", "cloud"):
            raise ValueError(f"~input must be 'depth' or 'cloud', got {self.input!r}")
        self.map_frame = p("map_frame", "map")
        self.base_frame = p("base_frame", "base_link")
        self.use_tf = bool(p("use_tf", True))
        self.T_base_cam_fallback = camera_mount(float(p("camera_x_m", 0.40)), float(p("camera_z_m", 0.35)),
                                                float(p("camera_pitch_deg", 15.5)))
        self.stride = int(p("depth_stride", 2))
        self.reduce = p("reduce", "mean")
        self.max_age = float(p("max_input_age_s", 2.0))
        self.publish_ambiguous = bool(p("publish_when_ambiguous", True))
        self.ambiguous_var = float(p("ambiguous_variance_m2", 1e4))
        self.publish_weights = bool(p("publish_weights", True))
        self.cfg = ParkRangerConfig.from_dict(dict(p("filter", {})))
        self.filter = None
        self.K = None
        self.sensor_msg = None
        self.odom = collections.deque(maxlen=400)
        self.tf_buf = tf2_ros.Buffer(rospy.Duration(30.0))
        self.tf_listener = tf2_ros.TransformListener(self.tf_buf) if self.use_tf else None
        self.pose_pub = rospy.Publisher("park_ranger/pose", PoseWithCovarianceStamped, queue_size=2)
        self.amb_pub = rospy.Publisher("park_ranger/ambiguous", Bool, queue_size=2, latch=True)
        self.weights_pub = rospy.Publisher("park_ranger/weights", OccupancyGrid, queue_size=1, latch=True)
        rospy.Subscriber("odometry/filtered", Odometry, self.on_odom, queue_size=50)
        if self.input == "depth":
            rospy.Subscriber("depth/camera_info", CameraInfo, self.on_info, queue_size=1)
            rospy.Subscriber("depth/image_raw", Image, self.on_sensor, queue_size=1, buff_size=2 ** 24)
        else:
            rospy.Subscriber("depth/points", PointCloud2, self.on_sensor, queue_size=1, buff_size=2 ** 25)
        self._try_load_dem()
        rospy.Timer(rospy.Duration(float(p("period_s", 5.0))), self.on_timer, reset=True)  # survives a time jump back

    # ----- inputs ------------------------------------------------------------------------------------------
    def _try_load_dem(self):
        if self.filter is not None:
            return True
        try:
            if self.dem_path:
                h, cell, origin = load_map_dem(self.dem_path, self.dem_cell, self.dem_origin, self.dem_down,
                                                self.dem_centred)
            elif self.sim_dem:
                h, cell, origin = load_map_dem(self.sim_dem, self.dem_cell, None, self.dem_down, centred=True)
            elif self.sim_world:
                h, cell, origin = simulator_world_dem(self.sim_world, self.sim_seed, self.sim_world_args,
                                                      self.dem_down)
            else:
                raise ValueError("set ~dem_path (a map DEM), ~dem or ~world (the simulator's terrain)")
            self.filter = ParkRanger(h, cell, origin, self.cfg)
        except (OSError, ValueError, ImportError, TypeError) as exc:
            rospy.logwarn_throttle(10.0, f"park_ranger: no map DEM yet ({exc}); waiting")
            return False
        rospy.loginfo(f"park_ranger: DEM {h.shape[1]}x{h.shape[0]} cells of {cell:.3g} m, origin {origin}, "
                      f"{self.filter.n} particles, likelihood {self.cfg.likelihood}")
        return True

    def on_odom(self, msg):
        try:
            d = rc.odometry_to_numpy(msg)
        except rc.ConversionError as exc:
            rospy.logwarn_throttle(5.0, f"park_ranger: dropping odometry: {exc}")
            return
        roll, pitch, yaw = rpy_from_quat(d["quaternion"])
        self.odom.append((msg.header.stamp.to_sec(), d["position"][:2].copy(), yaw, roll, pitch))

    def on_info(self, msg):
        try:
            self.K = rc.camera_info_to_K(msg)[0]
        except rc.ConversionError as exc:
            rospy.logwarn_throttle(5.0, f"park_ranger: bad camera_info: {exc}")

    def on_sensor(self, msg):
        self.sensor_msg = msg

    def _odom_at(self, t):
        if not self.odom:
            return None
        stamps = np.array([o[0] for o in self.odom])
        k = int(np.argmin(np.abs(stamps - t)))
        return self.odom[k] if abs(stamps[k] - t) <= self.max_age else None

    def _T_base_sensor(self, frame, stamp):
        if frame.lstrip("/") == self.base_frame or not self.use_tf:
            if frame.lstrip("/") == self.base_frame:
                return np.eye(4)
            return self.T_base_cam_fallback
        try:
            tr = self.tf_buf.lookup_transform(self.base_frame, frame, stamp, rospy.Duration(0.2))
        except (tf2_ros.LookupException, tf2_ros.ExtrapolationException, tf2_ros.ConnectivityException) as exc:
            try:
                tr = self.tf_buf.lookup_transform(self.base_frame, frame, rospy.Time(0))
            except (tf2_ros.LookupException, tf2_ros.ExtrapolationException, tf2_ros.ConnectivityException):
                rospy.logwarn_throttle(10.0, f"park_ranger: no tf {self.base_frame} <- {frame} ({exc}); "
                                             "using the configured camera mount")
                return self.T_base_cam_fallback
        return rc.transform_to_matrix(tr.transform)

    def _local_dem(self, msg, T_level_sensor):
        grid = self.filter.grid
        if self.input == "depth":
            if self.K is None:
                raise rc.ConversionError("no depth/camera_info received yet")
            depth = rc.depth_to_metres(msg)
            return depth_to_local_dem(depth, self.K, T_level_sensor, grid, reduce=self.reduce,
                                      stride=self.stride)
        xyz = rc.pointcloud2_to_xyz(msg).astype(np.float64)
        pts = xyz @ T_level_sensor[:3, :3].T + T_level_sensor[:3, 3]
        return points_to_local_dem(pts, grid, reduce=self.reduce)

    # ----- the loop ----------------------------------------------------------------------------------------
    def on_timer(self, _event):
        if not self._try_load_dem():
            return
        msg = self.sensor_msg
        if msg is None or not self.odom:
            rospy.logwarn_throttle(10.0, "park_ranger: waiting for depth and odometry/filtered")
            return
        t = msg.header.stamp.to_sec()
        age = rospy.Time.now().to_sec() - t
        if age > self.max_age:
            rospy.logwarn_throttle(10.0, f"park_ranger: newest {self.input} is {age:.1f} s old; skipping this update")
            return
        od = self._odom_at(t)
        if od is None:
            rospy.logwarn_throttle(10.0, "park_ranger: no odometry near the sensor stamp; skipping this update")
            return
        _, xy, yaw, roll, pitch = od
        try:
            T = level_from_base(roll, pitch) @ self._T_base_sensor(msg.header.frame_id, msg.header.stamp)
            local, mask = self._local_dem(msg, T)
            est = self.filter.update(xy, yaw, local, mask)
        except (rc.ConversionError, ValueError) as exc:
            rospy.logwarn_throttle(5.0, f"park_ranger: skipping update: {exc}")
            return
        if not est.measured:
            rospy.logwarn_throttle(10.0, f"park_ranger: only {int(mask.sum())} local DEM cells known; "
                                         "prediction only")
        self.amb_pub.publish(Bool(data=est.ambiguous))
        if not est.ambiguous or self.publish_ambiguous:
            self.pose_pub.publish(self._pose_msg(est, yaw, msg.header.stamp))
        if self.publish_weights:
            self.weights_pub.publish(self._weights_msg(msg.header.stamp))
        rospy.loginfo_throttle(
            10.0, f"park_ranger: #{est.iteration} ({est.x:.1f}, {est.y:.1f}) std {est.std_m:.2f} m "
                  f"mass {est.mass_near:.2f} neff {est.neff:.0f} match {est.quality:.2f}"
                  f"{' AMBIGUOUS' if est.ambiguous else ''}{' RESTARTED' if est.reset else ''}")

    def _pose_msg(self, est, yaw, stamp):
        out = PoseWithCovarianceStamped()
        out.header.stamp = stamp
        out.header.frame_id = self.map_frame
        out.pose.pose = rc.numpy_to_pose([est.x, est.y, 0.0],
                                         quat_from_rpy(0.0, 0.0, yaw + self.cfg.map_yaw_offset_rad))
        c = np.diag([0.0, 0.0, 1e6, 1e6, 1e6, 1e6])
        c[:2, :2] = est.reported_cov(self.ambiguous_var)
        out.pose.covariance = c.ravel().tolist()
        return out

    def _weights_msg(self, stamp):
        g = self.filter.weights_grid()
        top = g.max()
        grid = OccupancyGrid()
        grid.header.stamp = stamp
        grid.header.frame_id = self.map_frame
        grid.info.map_load_time = stamp
        grid.info.resolution = float(self.filter.cell_m)
        grid.info.height, grid.info.width = g.shape
        grid.info.origin.position.x = float(self.filter.origin[0] - self.filter.cell_m / 2)
        grid.info.origin.position.y = float(self.filter.origin[1] - self.filter.cell_m / 2)
        grid.info.origin.orientation.w = 1.0
        scaled = np.round(100.0 * g / top) if top > 0 else np.zeros_like(g)
        grid.data = scaled.astype(np.int8).ravel().tolist()
        return grid


def main():
    master_reconnect.init_node("park_ranger")
    try:
        ParkRangerNode()
    except ValueError as exc:
        rospy.logfatal(f"park_ranger: bad configuration: {exc}")
        raise SystemExit(1)
    rospy.spin()
