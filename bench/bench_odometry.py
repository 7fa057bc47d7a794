"""Benchmark `odometry`: drift on course50 per sensor combination, VO speed/accuracy ours vs cv2.Odometry, EKF rate.

Run: python bench/bench_odometry.py [--seeds 0 1 2] [--quick]
Writes build/bench/odometry.json and the figure build/bench/odometry_drift.png (error vs distance travelled).
Baseline (the original EZ-RASSOR 2.0, anchors.md): ~0.2 m error before moving, ~1 % of distance travelled.
"""
import argparse
import math
import os
import pickle
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from _common import OUT_DIR, write_result  # noqa: E402
import odometry_course as C  # noqa: E402

from ezrassor_autonomy.odometry import visual_odometry as V  # noqa: E402

BASELINE_START_M = 0.2
BASELINE_GROWTH_PCT = 1.0
BACKENDS = ("features", "cv_rgbd")
LABELS = {"raw_wheel": "wheel odometry (raw)", "raw_vo": "VO pose (raw, ours)", "raw_vo_cv": "VO pose (raw, cv2)",
          "wheel": "EKF: wheel", "vo": "EKF: VO only",
          "imu_wheel": "EKF: IMU + wheel", "fused": "EKF: wheel + IMU + VO (ours)",
          "fused_cv": "EKF: wheel + IMU + VO (cv2.Odometry)"}


def vo_speed_and_accuracy(seed, n_frames, figures):
    """Same simulator frames for every backend at 640x480 and 320x240 (rendered at that size)."""
    from ezrassor_sim_bullet.terrain_gen import make_world
    from ezrassor_sim_bullet.world import Simulation, SimConfig
    for (w, h) in ((320, 240), (640, 480)):
        sim = Simulation(make_world("course50", seed=seed),
                         SimConfig(camera_width=w, camera_height=h, renderer="egl", depth_noise_std=0.002,
                                   seed=seed))
        frames = []
        try:
            sim.step(1.0)
            for i in range(n_frames):
                sim.set_cmd_vel(0.4, 0.2 * math.sin(i / 6.0))
                sim.step(0.2)
                frames.append(sim.render_rgbd())
        finally:
            sim.close()
        Tb = [f.T_world_optical @ np.linalg.inv(f.T_base_optical) for f in frames]
        for b in BACKENDS:
            # the machine is shared: three passes over the same frames, the fastest pass's median counts
            meds = []
            for _ in range(3):
                vo = V.VisualOdometry(V.VoParams(backend=b), frames[0].T_base_optical)
                res, ms = [], []
                for f in frames:
                    t0 = time.perf_counter()
                    res.append(vo.process(f.rgb, f.depth, f.K, f.stamp))
                    ms.append((time.perf_counter() - t0) * 1e3)
                meds.append(float(np.median(ms[1:])))
            log = dict(vo={b: res}, frames_truth=Tb)
            te, re, fails = C.vo_frame_errors(log, b)
            key = f"vo_{b}_{w}x{h}"
            med = min(meds)
            figures[f"{key}_ms_median"] = round(med, 2)
            figures[f"{key}_fps"] = round(1000.0 / med, 1)
            figures[f"{key}_trans_err_mean_mm"] = round(1e3 * float(te.mean()), 2)
            figures[f"{key}_trans_err_p95_mm"] = round(1e3 * float(np.percentile(te, 95)), 2)
            figures[f"{key}_rot_err_mean_deg"] = round(float(re.mean()), 4)
            figures[f"{key}_failures"] = int(fails)
            print(f"  VO {b:9s} {w}x{h}: {med:6.1f} ms/frame ({1000 / med:5.1f} fps), per-frame error "
                  f"{1e3 * te.mean():.2f} mm (p95 {1e3 * np.percentile(te, 95):.2f}), {re.mean():.3f} deg, "
                  f"{fails} failures / {len(frames) - 1}")
            sys.stdout.flush()


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    ap.add_argument("--quick", action="store_true", help="20 m per seed instead of the full course")
    ap.add_argument("--speed-only", action="store_true",
                    help="re-measure only VO and EKF speed (on a quieter machine) and update odometry.json")
    ap.add_argument("--from-logs", action="store_true",
                    help="replay the EKF on the course logs saved by the last full run (EKF tuning)")
    # under bench/run.py (runpy) sys.argv belongs to run.py: use the defaults then
    own = os.path.basename(sys.argv[0]) == os.path.basename(__file__)
    args = ap.parse_args(sys.argv[1:] if own else [])
    figures = {"seeds": len(args.seeds)}
    print("VO frames per second and per-frame error (course50 frames, 5 Hz, 0.4 m/s, depth noise 2 mm at 1 m):")
    vo_speed_and_accuracy(args.seeds[0], 40 if args.quick else 60, figures)
    if args.speed_only:
        return speed_only(args.seeds[0], figures)

    curves = {}
    per_seed = {}
    ekf_rates = []
    for seed in args.seeds:
        t0 = time.time()
        os.makedirs(OUT_DIR, exist_ok=True)
        log_path = os.path.join(OUT_DIR, f"odometry_log_seed{seed}.pkl")
        if args.from_logs:
            with open(log_path, "rb") as fh:
                log = pickle.load(fh)
        else:
            log = C.record_course(seed=seed, backends=BACKENDS, max_distance=20.0 if args.quick else None)
            with open(log_path, "wb") as fh:
                pickle.dump(log, fh)          # for offline replays (tuning without re-driving the course)
        print(f"seed {seed}: {log['truth'][-1, 7]:.1f} m in {log['truth'][-1, 0]:.0f} s sim, "
              f"recorded in {time.time() - t0:.0f} s wall")
        runs = {"raw_wheel": C.raw_wheel_curve(log), "raw_vo": C.raw_vo_curve(log, "features"),
                "raw_vo_cv": C.raw_vo_curve(log, "cv_rgbd")}
        for combo in C.COMBOS:
            t1 = time.perf_counter()
            est, f = C.replay(log, combo, backend="features")
            wall = time.perf_counter() - t1
            if combo == "fused":
                ekf_rates.append(f.updates / wall)
            runs[combo] = C.error_curve(log, est)
        est, _ = C.replay(log, "fused", backend="cv_rgbd")
        runs["fused_cv"] = C.error_curve(log, est)
        for name, (t, d, e) in runs.items():
            s = C.summarise(log, t, d, e)
            per_seed.setdefault(name, []).append(s)
            curves.setdefault(name, []).append((d, e))
            print(f"  {LABELS[name]:40s} start {s['start_m']:.3f} m, final {s['final_m']:.3f} m over "
                  f"{s['distance_m']:.1f} m, growth {s['growth_pct']:.2f} % of distance, max {s['max_m']:.3f} m")
        for b in BACKENDS:
            te, re, fails = C.vo_frame_errors(log, b)
            per_seed.setdefault(f"vo_course_{b}", []).append((te.mean(), re.mean(), fails, len(log["vo"][b])))
        sys.stdout.flush()

    print("mean over seeds:")
    for name in LABELS:
        rows = per_seed[name]
        for k in ("start_m", "final_m", "growth_pct", "max_m"):
            figures[f"{name}_{k}"] = round(float(np.mean([r[k] for r in rows])), 4)
        figures[f"{name}_growth_pct_worst"] = round(float(np.max([r["growth_pct"] for r in rows])), 4)
        print(f"  {LABELS[name]:40s} start {figures[name + '_start_m']:.3f} m, growth "
              f"{figures[name + '_growth_pct']:.2f} % (worst {figures[name + '_growth_pct_worst']:.2f} %)")
    figures["course_distance_m_mean"] = round(float(np.mean([r["distance_m"] for r in per_seed["fused"]])), 2)
    for b in BACKENDS:
        rows = per_seed[f"vo_course_{b}"]
        figures[f"vo_course_{b}_trans_err_mean_mm"] = round(1e3 * float(np.mean([r[0] for r in rows])), 2)
        figures[f"vo_course_{b}_rot_err_mean_deg"] = round(float(np.mean([r[1] for r in rows])), 4)
        figures[f"vo_course_{b}_failure_rate"] = round(float(sum(r[2] for r in rows) / sum(r[3] for r in rows)), 4)
    # replay wall time includes the 50 Hz predict ticks; best seed counts (shared machine)
    figures["ekf_updates_per_s"] = round(float(np.max(ekf_rates)), 0)
    figures["baseline_start_m"] = BASELINE_START_M
    figures["baseline_growth_pct"] = BASELINE_GROWTH_PCT
    figures["fused_start_ratio_to_baseline"] = round(figures["fused_start_m"] / BASELINE_START_M, 4)
    figures["fused_growth_ratio_to_baseline"] = round(figures["fused_growth_pct"] / BASELINE_GROWTH_PCT, 4)
    figures["goal_met_fused_start_le_0.05m"] = bool(figures["fused_start_m"] <= 0.05)
    figures["goal_met_fused_growth_le_0.5pct"] = bool(figures["fused_growth_pct"] <= 0.5)
    figures["goal_met_vo_20fps_320x240"] = bool(figures["vo_features_320x240_fps"] >= 20.0)
    figures["quick"] = bool(args.quick)
    figures["from_saved_logs"] = bool(args.from_logs)
    plot(curves, os.path.join(OUT_DIR, "odometry_drift.png"))
    write_result("odometry", figures)


def speed_only(seed, figures):
    import json
    path = os.path.join(OUT_DIR, "odometry.json")
    with open(path) as fh:
        old = json.load(fh)
    with open(os.path.join(OUT_DIR, f"odometry_log_seed{seed}.pkl"), "rb") as fh:
        log = pickle.load(fh)
    rates = []
    for _ in range(3):
        t1 = time.perf_counter()
        _, f = C.replay(log, "fused", backend="features")
        rates.append(f.updates / (time.perf_counter() - t1))
    figures["ekf_updates_per_s"] = round(float(max(rates)), 0)
    figures.pop("seeds", None)
    old.update(figures)
    old.pop("utc", None)
    old["goal_met_vo_20fps_320x240"] = bool(figures["vo_features_320x240_fps"] >= 20.0)
    write_result("odometry", old)


def plot(curves, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    os.makedirs(os.path.dirname(path), exist_ok=True)
    fig, axes = plt.subplots(1, 2, figsize=(13, 5))
    colours = {"raw_wheel": "0.6", "raw_vo": "tab:olive", "raw_vo_cv": "tab:pink",
               "wheel": "tab:orange", "vo": "tab:green", "imu_wheel": "tab:red",
               "fused": "tab:blue", "fused_cv": "tab:purple"}
    dmax = max(float(d[-1]) for runs in curves.values() for d, _ in runs)
    xs = np.linspace(0, dmax, 50)
    for k, ax in enumerate(axes):
        for name, runs in curves.items():
            if k == 1 and name in ("raw_wheel", "wheel"):
                continue                     # right panel: zoom on the combinations that stay near the goal
            for i, (d, e) in enumerate(runs):
                ax.plot(d, e, color=colours[name], lw=1.2, alpha=0.85, label=LABELS[name] if i == 0 else None)
        ax.plot(xs, BASELINE_START_M + 0.01 * xs, "k--", lw=1, label="original (0.2 m + 1 % of distance)")
        ax.plot(xs, 0.05 + 0.005 * xs, "k:", lw=1, label="goal (0.05 m + 0.5 %)")
        ax.set_xlabel("distance travelled (m)")
        ax.set_ylabel("horizontal position error (m)")
        ax.grid(alpha=0.3)
    axes[0].set_title("course50: accumulated error vs distance (one line per seed)")
    axes[1].set_title("zoom: without wheel-only (skid-steer yaw)")
    axes[1].set_ylim(0, 1.0)
    axes[0].legend(fontsize=8, loc="upper left")
    axes[1].legend(fontsize=8, loc="upper left")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    print(f"figure: {os.path.relpath(path)}")


if __name__ == "__main__":
    main()
