"""Map->odom fusion against a known truth: drifting odometry plus noisy absolute fixes."""
import math

import numpy as np
import pytest

from ezrassor_autonomy.localization.global_fusion import FusionConfig, GlobalFusion, latlon_to_local


def drive(fusion, rng, n=2400, speed=0.5, dt=0.1, yaw_drift=math.radians(0.005), fix_every=50, fix_sigma=0.5,
          outlier_at=None):
    """True path: a gentle arc. Odometry: integrates with a heading bias (drift). Returns final errors."""
    x = y = yaw = 0.0          # truth (map == start)
    ox = oy = oyaw = 0.0       # odometry
    results = []
    for k in range(1, n + 1):
        t = k * dt
        w = 0.05
        x += speed * dt * math.cos(yaw)
        y += speed * dt * math.sin(yaw)
        yaw += w * dt
        oyaw += (w * dt) + yaw_drift
        ox += speed * dt * 1.01 * math.cos(oyaw)
        oy += speed * dt * 1.01 * math.sin(oyaw)
        fusion.add_odometry(t, ox, oy, oyaw)
        if k % fix_every == 0:
            z = np.array([x, y]) + rng.normal(0, fix_sigma, 2)
            if outlier_at is not None and k == outlier_at:
                z = z + np.array([80.0, -60.0])
            results.append(fusion.add_fix(t, z, np.eye(2) * fix_sigma ** 2))
    est, _ = fusion.map_pose(ox, oy, oyaw)
    odom_err = math.hypot(ox - x, oy - y)
    fused_err = math.hypot(est[0] - x, est[1] - y)
    return odom_err, fused_err, results


def test_fixes_bound_odometry_drift():
    runs = [drive(GlobalFusion(FusionConfig()), np.random.default_rng(seed)) for seed in range(10)]
    odom = np.median([r[0] for r in runs])
    fused = np.median([r[1] for r in runs])
    assert odom > 1.5                         # 120 m of 1 % scale and 0.1 deg/m heading drift
    assert fused < 0.45                       # fixes of 0.5 m sigma every 2.5 m keep it bounded
    assert all(fix.accepted for r in runs for fix in r[2])


def test_wild_fix_is_rejected_and_counted():
    f = GlobalFusion(FusionConfig())
    _, fused_err, results = drive(f, np.random.default_rng(1), outlier_at=1200)
    _, clean_err, _ = drive(GlobalFusion(FusionConfig()), np.random.default_rng(1))
    rejected = [r for r in results if not r.accepted]
    assert len(rejected) == 1 and "Mahalanobis" in rejected[0].reason
    assert f.rejected == 1
    assert fused_err == pytest.approx(clean_err, abs=0.05)   # only the one good fix it replaced is missing


def test_no_fixes_keeps_odometry_and_grows_covariance():
    f = GlobalFusion(FusionConfig(initial_transform=(10.0, -5.0, math.pi / 2)))
    P0 = f.map_to_odom()[1].copy()
    for k in range(100):
        f.add_odometry(k * 0.1, 0.05 * k, 0.0, 0.0)
    pose, cov = f.map_pose(1.0, 0.0, 0.0)
    assert pose == pytest.approx([10.0, -4.0, math.pi / 2])
    assert np.trace(f.map_to_odom()[1]) > np.trace(P0)


def test_bad_fixes_are_rejected_with_reasons():
    f = GlobalFusion()
    assert f.add_fix(0.0, [0, 0], np.eye(2)).reason == "no odometry at the fix time"
    f.add_odometry(0.0, 0, 0, 0)
    f.add_odometry(1.0, 1, 0, 0)
    assert "not finite" in f.add_fix(1.0, [np.nan, 0], np.eye(2)).reason
    assert "positive definite" in f.add_fix(1.0, [1, 0], np.zeros((2, 2))).reason
    with pytest.raises(ValueError):
        f.add_odometry(2.0, np.inf, 0, 0)


def test_time_going_backwards_resets_history():
    f = GlobalFusion()
    for k in range(10):
        f.add_odometry(100.0 + k, k, 0, 0)
    f.add_odometry(0.0, 0, 0, 0)       # bag looped
    assert f.odometry_at(105.0) is None
    assert f.odometry_at(0.0) is not None


def test_late_fix_uses_odometry_at_its_stamp():
    f = GlobalFusion(FusionConfig(initial_sigma=(1.0, 1.0, 0.01)))
    for k in range(21):
        f.add_odometry(k * 0.5, k * 0.5, 0.0, 0.0)    # odometry x = t
    # truth: map->odom is a shift of +2 m in x; a fix taken at t=5 (odom x = 5) says map x = 7
    r = f.add_fix(5.0, [7.0, 0.0], np.eye(2) * 0.01)
    assert r.accepted
    assert f.map_to_odom()[0][0] == pytest.approx(2.0, abs=0.05)


def test_latlon_to_local_on_the_moon():
    R = 1737400.0
    east, north = latlon_to_local(-89.5, 10.001, -89.5, 10.0, R)
    assert east == pytest.approx(R * math.cos(math.radians(-89.5)) * math.radians(0.001))
    assert north == pytest.approx(0.0)
    assert latlon_to_local(1.0, 179.9, 1.0, -179.9, R)[0] < 0   # across the antimeridian


def test_odometry_reset_keeps_the_map_pose_continuous():
    """A respawned EKF starts odom again at (0, 0, 0) where the rover stands: the map pose must not jump (it did
    by 7 m in the kill-each-node rostest); a normal drive step is not a reset."""
    f = GlobalFusion(FusionConfig(initial_transform=(2.0, -1.0, 0.3)))
    for k in range(50):                                   # drive 5 m along odom x
        f.add_odometry(0.1 * k, 0.1 * k, 0.0, 0.1)
    before, _ = f.map_pose(4.9, 0.0, 0.1)
    f.add_odometry(5.0, 0.0, 0.0, 0.0)                    # the odometry restarts at the origin
    after, _ = f.map_pose(0.0, 0.0, 0.0)
    assert f.resets == 1
    np.testing.assert_allclose(after, before, atol=1e-9)
    f.add_odometry(5.1, 0.05, 0.0, 0.0)                   # then it goes on as usual
    assert f.resets == 1


def test_fix_with_an_overflowing_covariance_is_rejected_and_the_state_stays_finite():
    # found by the property test at 200 examples: 0.5 * (cov + cov.T) overflowed to inf, eigvalsh gave NaN, the
    # "not positive definite" check passed, and the update made map->odom NaN
    g = GlobalFusion()
    g.add_odometry(0.0, 0.0, 0.0, 0.0)
    g.add_odometry(0.1, 0.01, 0.0, 0.0)
    for cov in ([1e308, 1e308, 1e308, 1e308], [1e308, -1e308, -1e308, 1e308], [1e200, 0.0, 0.0, 1e200]):
        for xy in ([0.5, 0.0], [1e300, -1e300]):
            r = g.add_fix(0.1, xy, cov)
            assert not r.accepted and r.reason
            state, P = g.map_to_odom()
            assert np.all(np.isfinite(state)) and np.all(np.isfinite(P))
    r = g.add_fix(0.1, [1e300, 0.0], [0.25, 0.0, 0.0, 0.25])     # finite cov, absurd fix: gated, not NaN
    assert not r.accepted
    assert g.add_fix(0.1, [0.05, 0.0], [0.25, 0.0, 0.0, 0.25]).accepted
    assert np.all(np.isfinite(g.map_to_odom()[0]))


def test_a_slow_odometry_restart_is_re_anchored_when_the_node_flags_it():
    # the kill rostest under load: the EKF respawned after 4-5 s, so its jump back to the origin (8 m) looked like
    # 1.6-2 m/s, under reset_speed_mps: the map estimate jumped 7.5-8 m. The node now flags the restart from the
    # odometry's sequence numbers.
    for flagged in (False, True):
        g = GlobalFusion()
        for i in range(81):
            g.add_odometry(0.1 * i, 0.1 * i, 0.0, 0.0)          # 8 m along x
        before, _ = g.map_pose(8.0, 0.0, 0.0)
        g.add_odometry(8.0 + 4.5, 0.0, 0.0, 0.0, restarted=flagged)   # back at the origin 4.5 s later
        after, _ = g.map_pose(0.0, 0.0, 0.0)
        jump = math.hypot(after[0] - before[0], after[1] - before[1])
        if flagged:
            assert jump < 1e-6 and g.resets == 1
        else:
            assert jump > 7.9 and g.resets == 0      # what happened before: the speed rule misses it
