"""Benchmark `navigation`: WedgeBug on seeded procedural worlds with 50 m goals.

RUNS IN THE 2-D KINEMATIC WORLD (ezrassor_autonomy/planning/world2d.py), not in PyBullet: unicycle rover with the
Mini-RASSOR outline (drums raised), boulders / craters as no-go discs plus boulder arcs (concave traps), a ray-cast
74 deg, 4 m obstacle scan, and drifting odometry (1 % scale and yaw-rate error) as the planner's pose, so it
localizes from odometry, not ground truth. Success = REACHED (in the odometry frame) with no collision; the true
distance to the goal at arrival (odometry drift, not the planner) is reported separately. Two sets: cluttered (density 1) and open terrain
(density 0.15, for the path <= 1.3 x straight line target).

    python bench/bench_navigation.py [N_CLUTTERED] [N_OPEN] [--sim N]

--sim N adds N closed-loop PyBullet runs on course50 (seeds 0..N-1, 50 m goal, wheel + IMU-yaw dead reckoning; slow:
about a minute of wall time each on this machine).
"""
import math
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from _common import write_result  # noqa: E402

from ezrassor_autonomy.planning.wedge_bug import REACHED, STATE_NAMES, NavParams, WedgeBug  # noqa: E402
from ezrassor_autonomy.planning.world2d import random_world, run_episode  # noqa: E402

GOAL_M = 50.0
ODOM_ERROR = 0.01
MAX_TIME_S = 900.0


def run_set(seeds, density):
    rows = []
    for seed in seeds:
        world, goal = random_world(seed, goal_distance=GOAL_M, density=density, odom_error=ODOM_ERROR)
        t0 = time.perf_counter()
        res = run_episode(world, WedgeBug(NavParams()), goal, max_time=MAX_TIME_S)
        wall = time.perf_counter() - t0
        ok = res["state"] == REACHED and res["collisions"] == 0
        rows.append(dict(seed=seed, ok=ok, true_error=res["true_distance"], state=res["state"], collisions=res["collisions"],
                         ratio=res["path_length"] / GOAL_M, speed=(GOAL_M - res["true_distance"]) / res["time"],
                         sim_time=res["time"], wall=wall, obstacles=len(world.circles), msg=res["message"]))
        print(f"  density {density:4.2f} seed {seed:3d}: {STATE_NAMES[res['state']]:<18} ok={ok!s:<5} "
              f"collisions={res['collisions']:<4} path/line={rows[-1]['ratio']:.2f} sim={res['time']:.0f}s "
              f"wall={wall:.1f}s  {res['message'][:70]}", flush=True)
    return rows


def summary(rows, prefix):
    ok = [r for r in rows if r["ok"]]
    out = {
        f"{prefix}_worlds": len(rows),
        f"{prefix}_success_rate": len(ok) / len(rows),
        f"{prefix}_collision_runs": sum(r["collisions"] > 0 for r in rows),
        f"{prefix}_unreachable_or_stuck_runs": sum(r["state"] != REACHED for r in rows),
        f"{prefix}_sim_time_per_run_s": float(np.mean([r["sim_time"] for r in rows])),
        f"{prefix}_wall_time_per_run_s": float(np.mean([r["wall"] for r in rows])),
    }
    if ok:
        out[f"{prefix}_path_over_line_mean"] = float(np.mean([r["ratio"] for r in ok]))
        out[f"{prefix}_path_over_line_max"] = float(np.max([r["ratio"] for r in ok]))
        out[f"{prefix}_progress_speed_mean_mps"] = float(np.mean([r["speed"] for r in ok]))
        out[f"{prefix}_true_final_error_mean_m"] = float(np.mean([r["true_error"] for r in ok]))
    return out


def run_pybullet(n):
    """The same planner closed-loop in PyBullet (render -> obstacle detection core -> planner), course50 with
    seeds 0..n-1 (seeded undulation and soil, fixed boulder and craters, 50 m goal), pose by dead reckoning from the
    simulator's wheel odometry distance along the IMU yaw (not the EKF node; position drifts with wheel slip).
    Contacts from PyBullet."""
    sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "tests", "planning"))
    from sim_loop import run_in_sim
    from ezrassor_sim_bullet.terrain_gen import make_world
    rows = []
    for seed in range(n):
        spec = make_world("course50", seed=seed)
        t0 = time.perf_counter()
        res = run_in_sim(spec, spec.goal, max_time=400.0, camera=(320, 240), detector={"max_angle": 25.0},
                         pose_source="wheel_imu")
        wall = time.perf_counter() - t0
        ok = res["state"] == REACHED and res["contacts"] == 0 and res["hole_margin"] > 0
        line = math.hypot(spec.goal[0] - spec.start[0], spec.goal[1] - spec.start[1])
        rows.append(dict(ok=ok, contacts=res["contacts"], ratio=res["path_length"] / line, sim_time=res["time"],
                         wall=wall, true_error=res["true_distance"], speed=(line - res["true_distance"]) / res["time"],
                         state=res["state"]))
        print(f"  pybullet course50 seed {seed:3d}: {STATE_NAMES[res['state']]:<18} ok={ok!s:<5} "
              f"contacts={res['contacts']} path/line={rows[-1]['ratio']:.2f} true_err={res['true_distance']:.2f}m "
              f"sim={res['time']:.0f}s wall={wall:.0f}s  {res['message'][:60]}", flush=True)
    ok = [r for r in rows if r["ok"]]
    out = {"pybullet_worlds": n, "pybullet_success_rate": len(ok) / n,
           "pybullet_contact_runs": sum(r["contacts"] > 0 for r in rows),
           "pybullet_sim_time_per_run_s": float(np.mean([r["sim_time"] for r in rows])),
           "pybullet_wall_time_per_run_s": float(np.mean([r["wall"] for r in rows]))}
    if ok:
        out["pybullet_path_over_line_mean"] = float(np.mean([r["ratio"] for r in ok]))
        out["pybullet_progress_speed_mean_mps"] = float(np.mean([r["speed"] for r in ok]))
        out["pybullet_true_final_error_mean_m"] = float(np.mean([r["true_error"] for r in ok]))
    return out


def main(argv):
    n_sim = 0
    if "--sim" in argv:
        i = argv.index("--sim")
        n_sim = int(argv[i + 1])
        argv = argv[:i] + argv[i + 2:]
    n_clutter = int(argv[0]) if argv else 20
    n_open = int(argv[1]) if len(argv) > 1 else 5
    print(f"navigation benchmark in the 2-D kinematic world (NOT PyBullet): {n_clutter} cluttered + {n_open} open "
          f"worlds, {GOAL_M:.0f} m goals, odometry error {ODOM_ERROR:.0%}")
    clutter = run_set(range(n_clutter), 1.0)
    opened = run_set(range(1000, 1000 + n_open), 0.15)
    figures = {"world": "2d_kinematic", "goal_distance_m": GOAL_M, "odom_error_fraction": ODOM_ERROR}
    figures.update(summary(clutter, "cluttered"))
    figures.update(summary(opened, "open"))
    allrows = clutter + opened
    figures["all_success_rate"] = sum(r["ok"] for r in allrows) / len(allrows)
    figures["all_collisions_total"] = int(sum(r["collisions"] for r in allrows))
    if n_sim:
        figures["world"] = "2d_kinematic+pybullet_course50"
        figures.update(run_pybullet(n_sim))
    write_result("navigation", figures)


if __name__ == "__main__":
    main(sys.argv[1:])
