"""Closed loop in the PyBullet simulator without ROS: render -> obstacle detection core -> WedgeBug core -> cmd_vel.

Shared by the planning simulator tests. The pose is the simulator's ground truth (or its wheel odometry); the scan
comes from ObstacleDetector on the rendered depth image, in the gravity-levelled frame at the camera, exactly as
the obstacle_detection node publishes it. Contacts between rover links and obstacle bodies are counted from
PyBullet, and the rover's base is checked against every hole / crater footprint (a drop = base_link inside 70 %
of a hole's radius)."""
import math

import numpy as np

from ezrassor_autonomy.geometry import rotation_matrix
from ezrassor_autonomy.obstacle_detection.core import ObstacleConfig, ObstacleDetector, level_pose
from ezrassor_autonomy.planning.wedge_bug import TERMINAL_STATES, Scan, WedgeBug


def run_in_sim(spec, goal, max_time=200.0, params=None, plan_dt=0.2, camera=(320, 240), on_step=None,
               sim_config=None, detector=None, pose_source="truth"):
    """pose_source: "truth" (ground truth), "wheel_odometry" (the simulator's wheel odometry, drifts with slip)
    or "wheel_imu" (dead reckoning: wheel forward speed integrated along the IMU's yaw, like an EKF fusing wheel
    odometry with a 9-axis IMU); for the last two the goal is given to the planner in the odom frame."""
    from ezrassor_sim_bullet.world import SimConfig, Simulation
    cfg = SimConfig(renderer="egl", camera_width=camera[0], camera_height=camera[1], **(sim_config or {}))
    sim = Simulation(spec, cfg)
    planner = WedgeBug(params)
    det = None
    contacts = 0
    holes = [o for o in spec.obstacles if o.kind in ("hole", "crater")]
    min_hole_margin = math.inf
    states = []
    path = []
    try:
        t0 = sim.time
        plan_goal = goal
        dr = None
        if pose_source in ("wheel_odometry", "wheel_imu"):
            ox, oy, oyaw = sim.odom_origin
            dr = [0.0, 0.0, sim.read_wheel_odometry().distance]
            dx, dy = goal[0] - ox, goal[1] - oy
            plan_goal = (math.cos(oyaw) * dx + math.sin(oyaw) * dy, -math.sin(oyaw) * dx + math.cos(oyaw) * dy)
        planner.set_goal(plan_goal, t=t0)
        cmd = None
        while sim.time - t0 < max_time:
            frame = sim.render_rgbd()
            R_world_base = frame.T_world_optical[:3, :3] @ frame.T_base_optical[:3, :3].T
            T_level, cam_h, normal, _ = level_pose(R_world_base, frame.T_base_optical)
            if det is None:
                det = ObstacleDetector(frame.K, frame.depth.shape[1], frame.depth.shape[0],
                                       ObstacleConfig.from_dict(detector or {}))
                angles = det.layout.angles()
                mount = (float(frame.T_base_optical[0, 3]), float(frame.T_base_optical[1, 3]), 0.0)
            r = det.process(frame.depth, T_level, cam_h, normal)
            scan = Scan(angles, np.asarray(r.combined, float), r.range_max, r.range_min, mount)
            gt = sim.ground_truth()
            x, y = float(gt.position[0]), float(gt.position[1])
            tilt = math.acos(max(-1.0, min(1.0, float(rotation_matrix(gt.quaternion)[2, 2]))))
            if pose_source == "wheel_odometry":
                o = sim.read_wheel_odometry()
                plan_pose = (o.x, o.y, o.yaw)
            elif pose_source == "wheel_imu":
                o = sim.read_wheel_odometry()
                from ezrassor_autonomy.geometry import yaw_from_quat
                yaw_o = math.atan2(math.sin(yaw_from_quat(sim.read_imu().orientation) - oyaw),
                                   math.cos(yaw_from_quat(sim.read_imu().orientation) - oyaw))
                step = o.distance - dr[2]
                step = math.copysign(step, o.v) if o.v < 0 else step
                dr = [dr[0] + step * math.cos(yaw_o), dr[1] + step * math.sin(yaw_o), o.distance]
                plan_pose = (dr[0], dr[1], yaw_o)
            else:
                plan_pose = (x, y, gt.yaw)
            cmd = planner.update(sim.time - t0, plan_pose, scan, tilt)
            states.append(cmd.state)
            path.append((x, y))
            for h in holes:
                min_hole_margin = min(min_hole_margin, math.hypot(x - h.x, y - h.y) - 0.7 * h.radius)
            if on_step is not None:
                on_step(sim, planner, cmd)
            if cmd.state in TERMINAL_STATES:
                break
            sim.set_cmd_vel(cmd.v, cmd.w)
            sim.step(plan_dt)
            contacts += bool(sim.body_contacts_with_obstacles())
        sim.set_cmd_vel(0.0, 0.0)
        sim.step(1.0)
        gt = sim.ground_truth()
        final = (float(gt.position[0]), float(gt.position[1]))
        return dict(state=cmd.state, message=cmd.message, time=sim.time - t0, contacts=contacts,
                    hole_margin=min_hole_margin, final=final,
                    true_distance=math.hypot(goal[0] - final[0], goal[1] - final[1]),
                    path_length=planner.path_length, states=states, path=np.array(path))
    finally:
        sim.close()
