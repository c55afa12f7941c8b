"""The virtual NXT robot against the figures of docs/design.md ("The robot") (real pymunk, no mocks)."""

import math

import numpy as np
import pytest

import nxtsim
from nxtsim import OUT_B, OUT_BC, OUT_C, S2, S3, S4
from nxtsim.arena.model import Arena, Box

WHEEL_CM_PER_DEG = math.pi * 5.6 / 360


def open_field(seed=0, **robot):
    sim = nxtsim.Simulation(arena=Arena.box(400, 400), seed=seed, robot=robot or None)
    sim.place_robot(50, 200, 0.0)
    return sim


def drive(sim, power, ms):
    b = sim.brick
    b.on_fwd(OUT_BC, power)
    b.wait(ms)
    return b.motor_rotation_count(OUT_C), b.motor_rotation_count(OUT_B)


def test_straight_run_full_power_one_second():
    sim = open_field()
    left, right = drive(sim, 100, 1000)
    assert 650 <= left <= 900 and 650 <= right <= 900, (left, right)
    x, y, _ = sim.robot_pose()
    travelled = math.hypot(x - 50, y - 200)
    by_encoders = (left + right) / 2 * WHEEL_CM_PER_DEG
    # on the open floor the wheels hardly slip: the body follows the encoders within 2 %
    assert abs(travelled - by_encoders) / by_encoders < 0.02, (travelled, by_encoders)


def test_power_scales_speed_and_deadband_stops():
    counts = {p: drive(open_field(), p, 1000)[0] for p in (100, 80, 50, 5)}
    assert counts[100] > counts[80] > counts[50] > 0
    # speed ~ power x battery - deadband: 80 % and 50 % power give a bit less than 80 % and 50 %
    assert 0.70 < counts[80] / counts[100] < 0.82
    assert 0.38 < counts[50] / counts[100] < 0.52
    assert counts[5] == 0
    sim = open_field()
    drive(sim, 5, 2000)
    x, y, _ = sim.robot_pose()
    assert math.hypot(x - 50, y - 200) < 0.05


def drift_after_one_metre(battery_v=None, seed=0):
    sim = open_field(seed=seed)
    if battery_v:
        sim.set_battery(battery_v)
    b = sim.brick
    b.on_fwd(OUT_BC, 80)
    while sim.robot_pose()[0] < 150:
        b.wait(50)
    return sim.robot_pose()[1] - 200  # positive = left of the start line


def test_default_robot_drifts_right_more_on_low_battery():
    fresh = [drift_after_one_metre(seed=s) for s in range(3)]
    low = [drift_after_one_metre(battery_v=7.0, seed=s) for s in range(3)]
    assert all(-15 < d < -0.5 for d in fresh), fresh  # a little right of the line
    assert np.mean(low) < np.mean(fresh), (low, fresh)  # more on a low battery


def test_wheels_slip_against_a_wall():
    sim = nxtsim.Simulation(arena=Arena.box(100, 100), seed=0)
    sim.place_robot(50, 70, 90)  # bumper bar ~ 21.6 cm from the top wall
    b = sim.brick
    b.on_fwd(OUT_BC, 80)
    b.wait(1500)  # reach the wall
    assert b.sensor(S2) == 1 and b.sensor(S3) == 1
    x0, y0, _ = sim.robot_pose()
    b.reset_rotation_count(OUT_BC)
    b.wait(2000)
    x1, y1, _ = sim.robot_pose()
    assert math.hypot(x1 - x0, y1 - y0) < 1.0
    assert b.motor_rotation_count(OUT_B) > 500 and b.motor_rotation_count(OUT_C) > 500
    assert b.sensor(S2) == 1 and b.sensor(S3) == 1


@pytest.mark.parametrize("side", ["left", "right"])
def test_bumper_side(side):
    # a post touched only by one end of the bar
    y_post = 200 + 6.5 if side == "left" else 200 - 6.5
    arena = Arena.box(400, 400)
    arena.obstacles.append(Box((75.0, y_post), (4.0, 4.0), 0.0))
    sim = nxtsim.Simulation(arena=arena, seed=0)
    sim.place_robot(50, 200, 0.0)
    b = sim.brick
    b.on_fwd(OUT_BC, 40)
    for _ in range(40):
        b.wait(50)
        if b.sensor(S2) or b.sensor(S3):
            break
    left, right = b.sensor(S3), b.sensor(S2)
    assert (left, right) == ((1, 0) if side == "left" else (0, 1))


def sonar_sim(distance_cm, heading=0.0, seed=0):
    """The sonar (mounted at the front for this test) facing a wall at ``distance_cm``."""
    sim = nxtsim.Simulation(arena=Arena.box(300, 300), seed=seed, robot={"sonar_x_cm": 9.0})
    wall_x = 300.0 - 0.5  # surface of the enclosure's edge segment
    x = wall_x - distance_cm - 9.0
    sim.place_robot(x, 150, heading)
    return sim


@pytest.mark.parametrize("d", [10, 30, 60, 120])
def test_sonar_square_on(d):
    readings = []
    for seed in range(5):
        sim = sonar_sim(d, seed=seed)
        readings.append(sim.brick.sensor_us(S4))
    model = 0.976 * d + 1.9
    assert all(abs(r - model) <= 3 for r in readings if r != 255), readings
    assert sum(r == 255 for r in readings) <= 1  # a rare dropout at most


def test_sonar_at_60_degrees_incidence_hears_nothing_or_long():
    for seed in range(5):
        sim = nxtsim.Simulation(arena=Arena.box(300, 300), seed=seed, robot={"sonar_x_cm": 9.0})
        sim.place_robot(150, 150, 60.0)  # the right wall would be ~ 160 cm along the axis
        r = sim.brick.sensor_us(S4)
        straight = (300 - 150 - 9) / math.cos(math.radians(60))
        assert r == 255 or r > straight * 0.9 or r > 100, r


def test_sonar_nothing_in_range_reads_255():
    sim = nxtsim.Simulation(arena=Arena.box(600, 600), seed=0, robot={"sonar_x_cm": 9.0})
    sim.place_robot(50, 300, 0.0)  # 550 cm of free floor ahead
    assert sim.brick.sensor_us(S4) == 255


def test_sonar_updates_only_at_its_rate():
    sim = sonar_sim(60)
    b = sim.brick
    b.on_fwd(OUT_BC, 80)
    values, times = [], []
    for _ in range(60):
        b.wait(10)
        values.append(b.sensor_us(S4))
        times.append(b.current_tick())
    changes = [t for t, v0, v1 in zip(times[1:], values, values[1:], strict=False) if v1 != v0]
    assert changes, "the reading never changed while driving at the wall"
    assert all(t % 50 == 0 for t in changes), changes


@pytest.mark.parametrize(
    "robot, low, high",
    [
        (None, 9, 13),  # the course robot: sonar above the axle, bar 9 cm ahead: ~10 cm + bias
        ("legacy-sonar-back", 18, 24),  # the old geometry: sonar 19 cm behind the bar
    ],
)
def test_contact_reading_with_the_mounting(robot, low, high):
    sim = nxtsim.Simulation(arena=Arena.box(100, 100), seed=0, robot=robot)
    sim.place_robot(50, 60, 90)
    b = sim.brick
    b.on_fwd(OUT_BC, 50)
    b.wait(2000)
    assert b.sensor(S2) and b.sensor(S3)
    assert low <= b.sensor_us(S4) <= high


@pytest.mark.slow
@pytest.mark.parametrize("arena_name", ["A", "B", "C"])
def test_containment_random_commands(arena_name):
    sim = nxtsim.Simulation(arena=arena_name, seed=7)
    arena = sim.arena
    rng = np.random.default_rng(1)
    b = sim.brick
    n = 100_000
    powers = rng.integers(-100, 101, size=(n, 2))
    modes = rng.integers(0, 10, size=n)
    deepest = 0.0
    for i in range(n):
        if modes[i] == 0:
            b.off(OUT_BC)
        elif modes[i] == 1:
            b.coast(OUT_BC)
        else:
            for port, p in ((OUT_C, powers[i, 0]), (OUT_B, powers[i, 1])):
                (b.on_fwd if p >= 0 else b.on_rev)(port, int(abs(p)))
        b.wait(20)
        if i % 10 == 0:
            x, y, _ = sim.robot_pose()
            assert arena.contains((x, y)), (i, x, y)
            deepest = max(deepest, sim.world.penetration_cm())
    assert deepest < 0.5, deepest


def test_unattached_ports_are_clear_errors():
    from nxtsim.errors import PortError

    b = nxtsim.Simulation().brick
    with pytest.raises(PortError, match="nothing is attached to OUT_A"):
        b.on_fwd(nxtsim.OUT_A, 50)
    with pytest.raises(PortError, match="nothing is attached to sensor port S1"):
        b.sensor(nxtsim.S1)
    with pytest.raises(PortError, match="sensor_us"):
        b.sensor(S4)
    with pytest.raises(PortError, match="-100..100"):
        b.on_fwd(OUT_B, 150)
    with pytest.raises(PortError, match="does not exist"):
        b.off(42)


def test_motor_noise_is_one_draw_per_command_in_order():
    """Each motor command takes the next standard normal of the seed's motor-noise stream (the
    brick draws them in blocks: the numbers and their order are those of one draw per command)."""
    from nxtsim.sim.simulation import child_rng

    sim = nxtsim.Simulation(seed=3)
    b, sigma = sim.brick, sim.spec.motor_noise
    expected = child_rng(3, "motor-noise")
    for k in range(150):  # past more than one block
        port, motor = ((OUT_C, sim.world.left_motor), (OUT_B, sim.world.right_motor))[k % 2]
        (b.on_fwd if k % 3 else b.on_rev)(port, 20 + k % 80)
        assert motor.noise_factor == 1.0 + sigma * expected.standard_normal(), k
        if k % 7 == 0:
            b.off(port)  # draws nothing
            assert b.sensor(S3) == sim.world.sensors.get(S3).read()  # the port table's device
            assert 0 <= b.sensor_us(S4) <= 255


def test_battery_reads_millivolts_and_drains():
    sim = nxtsim.Simulation(seed=0)
    b = sim.brick
    start = b.battery_level()
    assert 9000 <= start <= 9400
    b.on_fwd(OUT_BC, 100)
    loaded = b.battery_level()
    b.wait(10)
    assert b.battery_level() < start  # sag under load
    b.wait(600_000)
    b.off(OUT_BC)
    b.wait(10)
    assert b.battery_level() < start  # drained after 10 minutes at full power
    assert loaded <= start


def test_command_latency_delays_the_motors():
    """With the link's latency modelled, a motor command takes effect that much later."""
    now = nxtsim.Simulation(seed=0)
    late = nxtsim.Simulation(seed=0, robot={"command_latency_ms": 60.0})
    for sim in (now, late):
        sim.brick.on_fwd(OUT_BC, 80)
    now.brick.wait(50)
    late.brick.wait(50)
    assert now.brick.motor_rotation_count(OUT_B) >= 5  # the wheel has started (50 ms lag)
    assert late.brick.motor_rotation_count(OUT_B) == 0  # still the old (unpowered) setting
    late.brick.wait(100)
    assert late.brick.motor_rotation_count(OUT_B) > 10
    # the same motion, shifted by the latency
    ref = nxtsim.Simulation(seed=0)
    ref.brick.on_fwd(OUT_BC, 80)
    ref.brick.wait(90)
    assert abs(late.brick.motor_rotation_count(OUT_B) - ref.brick.motor_rotation_count(OUT_B)) <= 2
