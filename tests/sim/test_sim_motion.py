"""Simulator motion against ground truth: drive, turn, watchdog, slope slip, determinism, actuators."""
import math

import numpy as np
import pytest

from ezrassor_sim_bullet.terrain_gen import make_world
from ezrassor_sim_bullet.world import SimConfig, Simulation

pytestmark = pytest.mark.sim


def drive(sim, v, w, seconds, period=0.1):
    """Send cmd_vel at 10 Hz like a planner would."""
    for _ in range(int(round(seconds / period))):
        sim.set_cmd_vel(v, w)
        sim.step(period)


@pytest.fixture(scope="module")
def flat():
    return make_world("flat", seed=0, texture=False)


def test_straight_drive_matches_command(flat):
    with Simulation(flat, SimConfig(renderer="tiny")) as sim:
        sim.step(0.5)
        g0 = sim.ground_truth()
        o0 = sim.read_wheel_odometry()
        drive(sim, 0.3, 0.0, 8.0)
        v_end = sim.ground_truth().linear_velocity[0]
        drive(sim, 0.0, 0.0, 1.0)
        g1 = sim.ground_truth()
        o1 = sim.read_wheel_odometry()
    d = g1.position - g0.position
    commanded = 0.3 * 8.0                        # ramps at 1 m/s^2 up and down: same area
    assert v_end == pytest.approx(0.3, rel=0.03)
    assert d[0] == pytest.approx(commanded, rel=0.04)
    assert abs(d[1]) < 0.02 and abs(g1.yaw - g0.yaw) < math.radians(1.0)
    # on the flat the wheel odometry agrees with the truth within 3 %
    assert (o1.distance - o0.distance) == pytest.approx(d[0], rel=0.03)
    assert o1.x == pytest.approx(d[0], rel=0.03)


def test_turn_in_place_matches_command(flat):
    with Simulation(flat, SimConfig(renderer="tiny")) as sim:
        sim.step(0.5)
        g0 = sim.ground_truth()
        yaws = []
        for _ in range(70):
            sim.set_cmd_vel(0.0, 0.5)
            sim.step(0.1)
            yaws.append(sim.ground_truth().yaw)
        odom_w = sim.read_wheel_odometry().w
        g1 = sim.ground_truth()
    y = np.unwrap(yaws)
    rate = (y[-1] - y[9]) / 6.0          # after the first second
    assert rate == pytest.approx(0.5, rel=0.05)
    assert np.hypot(*(g1.position[:2] - g0.position[:2])) < 0.05
    # skid steering: wheel odometry with the nominal track over-states the yaw rate
    assert odom_w > 0.55


def test_arc_matches_command(flat):
    with Simulation(flat, SimConfig(renderer="tiny")) as sim:
        sim.step(0.5)
        drive(sim, 0.2, 0.0, 1.0)
        g0 = sim.ground_truth()
        drive(sim, 0.2, 0.25, 6.0)
        g1 = sim.ground_truth()
    dyaw = math.atan2(math.sin(g1.yaw - g0.yaw), math.cos(g1.yaw - g0.yaw))
    assert dyaw == pytest.approx(0.25 * 6.0, rel=0.06)
    chord = np.hypot(*(g1.position[:2] - g0.position[:2]))
    radius = 0.2 / 0.25
    assert chord == pytest.approx(2 * radius * math.sin(0.25 * 6.0 / 2), rel=0.06)


def test_watchdog_stops_rover(flat):
    with Simulation(flat, SimConfig(renderer="tiny", cmd_timeout=0.5)) as sim:
        sim.step(0.5)
        x0 = sim.ground_truth().position[0]
        sim.set_cmd_vel(0.4, 0.0)      # a single command, then silence
        sim.step(3.0)
        g = sim.ground_truth()
        travelled = g.position[0] - x0
        assert abs(g.linear_velocity[0]) < 0.01
        # moved for the 0.5 s the command was valid (+ ramp down), not for 3 s
        assert 0.05 < travelled < 0.4 * 0.5 + 0.1
        # a fresh command moves it again
        drive(sim, 0.4, 0.0, 1.0)
        assert sim.ground_truth().linear_velocity[0] > 0.3


def test_slope_wheel_odometry_overestimates():
    """Uphill on 15 degrees the wheels slip in regolith: odometry reads more than the rover moved."""
    spec = make_world("slope", seed=0, slope_deg=15.0, texture=False)
    with Simulation(spec, SimConfig(renderer="tiny")) as sim:
        sim.step(1.0)
        g0 = sim.ground_truth()
        o0 = sim.read_wheel_odometry()
        drive(sim, 0.3, 0.0, 10.0)
        g1 = sim.ground_truth()
        o1 = sim.read_wheel_odometry()
        slip = sim.wheel_slip()
    along = np.linalg.norm(g1.position - g0.position)            # distance along the slope surface
    odo = o1.distance - o0.distance
    over = odo / along - 1.0
    print(f"15 deg uphill: true {along:.3f} m, wheel odometry {odo:.3f} m, over-estimate {100 * over:.1f} %, "
          f"model slip {np.round(slip, 3)}")
    assert g1.position[2] - g0.position[2] == pytest.approx(along * math.sin(math.radians(15)), rel=0.03)
    assert 0.03 < over < 0.25
    assert np.all(slip > 0.02)
    # and on the flat the same drive slips far less
    with Simulation(make_world("flat", seed=0, texture=False), SimConfig(renderer="tiny")) as sim:
        sim.step(0.5)
        g0, o0 = sim.ground_truth(), sim.read_wheel_odometry()
        drive(sim, 0.3, 0.0, 10.0)
        g1, o1 = sim.ground_truth(), sim.read_wheel_odometry()
    flat_over = (o1.distance - o0.distance) / np.linalg.norm(g1.position - g0.position) - 1.0
    assert flat_over < over / 2


def test_deterministic_per_seed():
    spec = make_world("moon", seed=5, size_m=24.0, cell_m=0.25, texture=False)

    def run(seed):
        with Simulation(spec, SimConfig(renderer="tiny", seed=seed)) as sim:
            drive(sim, 0.3, 0.2, 3.0)
            imu = sim.read_imu()
            return sim.ground_truth().position, imu.linear_acceleration, sim.read_wheel_odometry().x

    a, b, c = run(1), run(1), run(2)
    assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1]) and a[2] == b[2]
    assert not np.array_equal(a[1], c[1])          # another noise seed: other IMU noise


def test_arm_and_drum_instructions(flat):
    with Simulation(flat, SimConfig(renderer="tiny")) as sim:
        sim.step(1.0)
        js = sim.joint_states()
        idx = {n: k for k, n in enumerate(js.names)}
        assert js.positions[idx["arm_front_hinge"]] == pytest.approx(sim.cfg.arm_start, abs=0.03)
        sim.set_arm_instructions(front=-1.0)          # lower at 0.75 rad/s for 1 s
        sim.set_drum_instructions(back=1.0)           # dig at 5 rad/s
        sim.step(1.0)
        sim.set_arm_instructions(front=0.0)
        sim.step(0.5)
        js = sim.joint_states()
        assert js.positions[idx["arm_front_hinge"]] == pytest.approx(sim.cfg.arm_start - 0.75, abs=0.06)
        assert js.positions[idx["arm_back_hinge"]] == pytest.approx(sim.cfg.arm_start, abs=0.03)
        assert js.velocities[idx["drum_back_hinge"]] == pytest.approx(5.0, rel=0.05)


def test_contacts_with_obstacles_reported():
    spec = make_world("box_hole", seed=0, texture=False)
    box = spec.obstacles_of("box")[0]
    with Simulation(spec, SimConfig(renderer="tiny")) as sim:
        sim.set_pose(box.x - 1.5, box.y, 0.0)
        sim.step(0.3)
        assert sim.body_contacts_with_obstacles() == []
        hit = []
        for _ in range(40):
            drive(sim, 0.3, 0.0, 0.2)
            hit = sim.body_contacts_with_obstacles()
            if hit:
                break
        assert hit and spec.obstacles[hit[0]["obstacle"]] is box and hit[0]["kind"] == "box"
        assert sim.ground_truth().position[0] < box.x - box.size[0] / 2


def test_side_slope_holds_when_gentle_and_slides_when_steep():
    """Regolith friction: parked across 15 degrees the rover stays; across 30 degrees it slides downhill."""
    moved = {}
    for deg in (15.0, 30.0):
        spec = make_world("slope", seed=0, slope_deg=deg, texture=False)
        with Simulation(spec, SimConfig(renderer="tiny")) as sim:
            sim.set_pose(-10.0, 0.0, math.pi / 2)       # facing +y, across the slope (it falls towards -x)
            sim.step(0.5)
            x0 = sim.ground_truth().position[0]
            sim.step(4.0)
            moved[deg] = sim.ground_truth().position[0] - x0
    assert abs(moved[15.0]) < 0.02
    assert moved[30.0] < -0.3                          # downhill is -x


def test_loose_soil_slips_more():
    """A soil map with 3x looser regolith: the same drive on the flat slips (odometry over-reads) more."""
    over = {}
    for loose in (1.0, 3.0):
        spec = make_world("flat", seed=0, texture=False)
        spec.soil = np.full(spec.heights.shape, loose, np.float32)
        with Simulation(spec, SimConfig(renderer="tiny")) as sim:
            sim.step(0.5)
            g0, o0 = sim.ground_truth(), sim.read_wheel_odometry()
            drive(sim, 0.3, 0.0, 6.0)
            g1, o1 = sim.ground_truth(), sim.read_wheel_odometry()
        over[loose] = (o1.distance - o0.distance) / np.linalg.norm(g1.position - g0.position) - 1.0
    assert over[3.0] > 2.0 * over[1.0] > 0.0
    moon = make_world("moon", seed=0, texture=False)
    crater = max(moon.obstacles_of("crater"), key=lambda o: o.radius)
    assert moon.soil_at(crater.x, crater.y) > moon.soil_at(*moon.start[:2]) + 0.5
