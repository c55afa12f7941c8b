"""The free-space fast path against Chipmunk (real pymunk): the same motion, the same encoders.

In free space the compiled replica of Chipmunk's step gives the same numbers to the bit, slip
transients included, so the two paths are compared for equality there; where the robot touches a
wall, Chipmunk's own broad-phase history (which the replica does not step) may reorder contacts
in the last bits, so there the bounds of the issue hold (0.1 mm, 0.05 degrees).
"""

import math

import numpy as np
import pymunk
import pytest

import nxtsim
from nxtsim import OUT_B, OUT_BC, OUT_C, S2, S3
from nxtsim.arena.geometry import point_in_polygon, point_segment_distance, polygon_distance
from nxtsim.arena.model import Arena, Pose
from nxtsim.sim.chipmunk_state import J_ACC, J_MAX_FORCE, joint_words, layout_ok
from nxtsim.sim.freespace import Clearance, outline_samples
from nxtsim.sim.ticks import motor_plan
from nxtsim.sim.world import ROBOT_GROUP, WALL_RADIUS_CM

POSITION_CM = 0.01  # 0.1 mm
HEADING_DEG = 0.05


def command(brick, rng):
    """A random command: brake, coast, or each wheel its own power and direction."""
    kind = rng.integers(0, 6)
    if kind == 0:
        brick.off(OUT_BC)
    elif kind == 1:
        brick.coast(OUT_BC)
    else:
        for port in (OUT_C, OUT_B):
            p = int(rng.integers(-100, 101))
            (brick.on_fwd if p >= 0 else brick.on_rev)(port, abs(p))


def trace(fast, arena, start, steps, seed=3, ms=(250, 10)):
    """(x, y, heading, encoder left, right, bumper left, right) after each step of random commands."""
    sim = nxtsim.Simulation(arena=arena, seed=seed)
    sim.world.fast_path = fast
    sim.place_robot(*start)
    rng = np.random.default_rng(seed)
    b = sim.brick
    rows = []
    for _ in range(steps):
        command(b, rng)
        for wait in ms:
            b.wait(wait)
        rows.append((*sim.robot_pose(), b.motor_rotation_count(OUT_C),
                     b.motor_rotation_count(OUT_B), b.sensor(S3), b.sensor(S2)))  # fmt: skip
    return np.array(rows), sim.world.free_ticks


def assert_same_motion(fast, ref):
    """Within the issue's bounds; encoders and bumpers exactly."""
    d = fast - ref
    heading = (d[:, 2] + 180.0) % 360.0 - 180.0
    assert np.hypot(d[:, 0], d[:, 1]).max() < POSITION_CM
    assert np.abs(heading).max() < HEADING_DEG
    assert (d[:, 3:] == 0).all()  # encoders and bumpers exactly


@pytest.mark.parametrize("ms", [(250, 10), (50,) * 5 + (10,), (20,) * 13, (130, 7, 123)])
def test_free_space_agrees_with_chipmunk(ms):
    arena = Arena.box(3000, 3000)
    fast, free = trace(True, arena, (1500, 1500, 30.0), 300, ms=ms)
    ref, none = trace(False, arena, (1500, 1500, 30.0), 300, ms=ms)
    assert none == 0 and free > 0.9 * 300 * sum(ms) / 50  # nearly every tick ran free
    assert (fast == ref).all()  # bit for bit, whatever the slip


def test_the_chipmunk_layout_is_the_one_the_fast_path_reads():
    assert layout_ok()
    sim = nxtsim.Simulation(arena=Arena.box(3000, 3000), seed=0)
    assert sim.world._solver is not None


def slip_trace(fast, arena, start, program):
    """Full-power starts, stops and reversals: (pose, encoders) after every 50 ms, and whether a
    wheel joint's accumulated impulse reached its limit (the wheel slipped)."""
    sim = nxtsim.Simulation(arena=arena, seed=1)
    sim.world.fast_path = fast
    sim.place_robot(*start)
    b, world = sim.brick, sim.world
    rows, slipped = [], False
    for action, port, ms in program:
        if action == "off":
            b.off(port)
        elif action == "coast":
            b.coast(port)
        else:
            (b.on_fwd if action == "fwd" else b.on_rev)(port, 100)
        for _ in range(ms // 50):
            b.wait(50)
            rows.append((*sim.robot_pose(), b.motor_rotation_count(OUT_C),
                         b.motor_rotation_count(OUT_B)))  # fmt: skip
            for joint in world.wheel_joints:
                words = joint_words(joint._constraint)
                limit = words[J_MAX_FORCE] * sim.spec.substep_ms / 1000.0
                slipped |= bool(math.hypot(*words[J_ACC : J_ACC + 2]) >= limit * (1 - 1e-12))
    return np.array(rows), world.free_ticks, slipped


PROGRAM = [("fwd", OUT_BC, 500), ("rev", OUT_BC, 500), ("off", OUT_BC, 300),
           ("fwd", OUT_B, 400), ("rev", OUT_C, 400), ("fwd", OUT_BC, 300), ("coast", OUT_BC, 400),
           ("rev", OUT_BC, 250), ("fwd", OUT_BC, 250)] * 3  # fmt: skip


def test_slip_transients_at_full_power_agree_bit_for_bit():
    arena = Arena.box(3000, 3000)
    fast, free, slipped = slip_trace(True, arena, (1500, 1500, 10.0), PROGRAM)
    ref, none, ref_slipped = slip_trace(False, arena, (1500, 1500, 10.0), PROGRAM)
    assert slipped and ref_slipped  # the reversals made the wheels slip
    assert none == 0 and free == len(fast)  # every tick ran free
    assert (fast == ref).all()


def test_spinning_in_a_corner_near_the_walls_runs_free_and_agrees():
    """Turning on the spot with the axle 2 cm farther from two walls than the robot's farthest
    corner: the circle about the axle always reaches the walls, the robot's outline never does."""
    arena = Arena.box(400, 400)
    world = nxtsim.Simulation(arena=arena, seed=0).world
    corner, _ = outline_samples(world.robot_shapes)
    farthest = float(np.max(np.hypot(corner[:, 0], corner[:, 1]) + corner[:, 2]))
    start = (0.5 + farthest + 2.0, 0.5 + farthest + 2.0, 45.0)  # the walls' faces at 0.5 cm
    program = [("fwd", OUT_B, 0), ("rev", OUT_C, 1500), ("off", OUT_BC, 300),
               ("rev", OUT_B, 0), ("fwd", OUT_C, 1500), ("coast", OUT_BC, 500)] * 2  # fmt: skip
    fast, free, _ = slip_trace(True, arena, start, program)
    ref, _, _ = slip_trace(False, arena, start, program)
    assert free > 0.9 * len(fast)
    assert (fast == ref).all()
    assert np.hypot(fast[:, 0] - start[0], fast[:, 1] - start[1]).max() < 2.0  # it stayed put


def exact_clearance(p, arena):
    """The distance (cm) from p to the nearest solid surface, 0 off the floor."""
    enc, solids = arena.enclosure, arena.solid_polygons()
    if not point_in_polygon(p, enc) or any(point_in_polygon(p, s) for s in solids):
        return 0.0
    walls = min(point_segment_distance(p, enc[i], enc[(i + 1) % len(enc)])
                for i in range(len(enc))) - WALL_RADIUS_CM  # fmt: skip
    return min([walls] + [polygon_distance(p, s) for s in solids])


def dense_edges(shapes, step=0.02):
    """(x, y, radius): points every 0.2 mm along every robot shape's edges."""
    rows = []
    for shape in shapes:
        ends = ([(tuple(shape.a), tuple(shape.b))] if hasattr(shape, "a") else
                [(tuple(v), tuple(w)) for v, w in zip(shape.get_vertices(),
                 shape.get_vertices()[1:] + shape.get_vertices()[:1], strict=True)])  # fmt: skip
        for a, b in ends:
            k = max(1, math.ceil(math.dist(a, b) / step))
            rows += [(a[0] + (b[0] - a[0]) * i / k, a[1] + (b[1] - a[1]) * i / k, shape.radius)
                     for i in range(k + 1)]  # fmt: skip
    return np.array(rows)


def test_waits_shorter_than_a_substep_keep_the_bumpers_pressed():
    """Pressed against a wall and polled every few ms (as the emulated brick does): a tick with
    no substep moves nothing, so it leaves the contacts, and the bumpers, as they were."""

    def run(fast):
        sim = nxtsim.Simulation(arena=Arena.box(300, 300), seed=0)
        sim.world.fast_path = fast
        sim.place_robot(150, 260, 90.0)
        b = sim.brick
        b.on_fwd(OUT_BC, 80)
        b.wait(2000)
        rows = []
        for k in range(300):
            b.wait(1 + k % 4)
            rows.append((b.sensor(S3), b.sensor(S2), *sim.robot_pose()))
        return np.array(rows)

    fast, ref = run(True), run(False)
    assert fast[:, :2].mean() > 0.9  # pressed all along
    assert (fast[:, :2] == ref[:, :2]).all()
    assert np.hypot(*(fast[:, 2:4] - ref[:, 2:4]).T).max() < POSITION_CM


@pytest.mark.parametrize("name", ["A", "C"])
def test_the_outline_samples_bound_the_shapes_distance_to_any_solid(name):
    """Where the samples (each less its keep) are clear by d, every point of every edge (with its
    radius) is at least d from any solid, corners of the enclosure included."""
    sim = nxtsim.Simulation(arena=name, seed=0)
    world, arena = sim.world, sim.arena
    samples, _ = outline_samples(world.robot_shapes)
    dense = dense_edges(world.robot_shapes)
    rng = np.random.default_rng(4)
    x0, y0, x1, y1 = arena.bounds
    checked = 0
    while checked < 20:
        x, y, h = rng.uniform(x0, x1), rng.uniform(y0, y1), rng.uniform(0, 2 * math.pi)
        c, s = math.cos(h), math.sin(h)

        def world_of(rows, x=x, y=y, c=c, s=s):
            return x + c * rows[:, 0] - s * rows[:, 1], y + s * rows[:, 0] + c * rows[:, 1]

        sx, sy = world_of(samples)
        grid = [world.clearance.at(px, py) for px, py in zip(sx, sy, strict=True)]
        if not 0.0 < min(grid - samples[:, 2]) < 3.0:  # near a solid, clear of it: what matters
            continue
        said = min(exact_clearance((px, py), arena) - keep
                   for px, py, keep in zip(sx, sy, samples[:, 2], strict=True))  # fmt: skip
        dx, dy = world_of(dense)
        grid = np.array([world.clearance.at(px, py) for px, py in zip(dx, dy, strict=True)])
        grid -= dense[:, 2]
        for i in np.flatnonzero(grid < said):  # elsewhere exact >= grid (the test below)
            exact = exact_clearance((dx[i], dy[i]), arena) - dense[i, 2]
            assert exact >= said - 1e-9, (x, y, h, said, exact)
        checked += 1


@pytest.mark.parametrize("name", ["A", "B", "C"])
def test_clearance_is_a_lower_bound_of_the_distance_to_any_solid(name):
    arena = Arena.load(name)
    grid = Clearance(arena, WALL_RADIUS_CM)
    x0, y0, x1, y1 = arena.bounds
    rng = np.random.default_rng(0)
    free_points = 0
    for x, y in zip(rng.uniform(x0 - 5, x1 + 5, 3000), rng.uniform(y0 - 5, y1 + 5, 3000),
                    strict=True):  # fmt: skip
        p = (float(x), float(y))
        exact = exact_clearance(p, arena)
        got = grid.at(*p)
        assert 0.0 <= got <= max(exact, 0.0) + 1e-9, (p, got, exact)
        assert got >= exact - math.sqrt(2) * 1.0 - 1e-9  # within one grid diagonal
        free_points += got > 0
    assert free_points > 1000


def test_the_compiled_tick_loop_steps_chipmunk_as_python_does(tmp_path):
    """With the replica off, the compiled loop (drive laid in Chipmunk's structs, cpSpaceStep
    called from compiled code) gives the reference's steps.csv byte for byte, contacts and all."""
    from nxtsim.runner.run import RunOptions, run_task

    logs = []
    for name, free_space, fast_path in (("compiled", False, True), ("python", True, False)):
        sim = nxtsim.Simulation(arena="A", seed=2)
        sim.world.fast_path, sim.world.free_space = fast_path, free_space
        opts = RunOptions(controller="wander-1", arena="A", steps=300, seed=2,
                          out=str(tmp_path / name), checkpoint_every=0)  # fmt: skip
        run_task(opts, plots=False, sim=sim)
        assert sim.world.free_ticks == 0
        logs.append((tmp_path / name / "steps.csv").read_bytes())
    assert logs[0] == logs[1] and b",1," in logs[0]  # the same, bumpers pressed on the way


def test_the_same_seed_gives_the_same_steps_csv_on_the_fast_path(tmp_path):
    from nxtsim.runner.run import RunOptions, run_task

    logs = []
    for name in ("one", "two"):
        opts = RunOptions(controller="wander-3", arena="C", steps=400, seed=5,
                          out=str(tmp_path / name), checkpoint_every=0)  # fmt: skip
        run_task(opts, plots=False)
        logs.append((tmp_path / name / "steps.csv").read_bytes())
    assert logs[0] == logs[1] and logs[0].count(b"\n") == 401
    sim = nxtsim.Simulation(arena="C", seed=5)
    sim.place_robot(100, 60, 0.0)  # the middle of arena C's floor
    sim.brick.on_fwd(OUT_BC, 60)
    sim.brick.wait(500)
    assert sim.world.free_ticks > 0  # the arena has room for the fast path


def test_the_compiled_motor_ticks_are_pythons_bit_for_bit():
    """Lags, speeds, times and spans as the world meets them, exp included: the compiled motor
    ticks against the same function run by the Python interpreter on Python floats."""
    sim = nxtsim.Simulation(arena="A", seed=0)
    spec, motor = sim.spec, sim.world.left_motor
    rng = np.random.default_rng(7)
    plan = np.empty((400, 3))
    for _ in range(3000):
        sides = []
        for _ in range(2):
            motor.command(int(rng.integers(-100, 101)), str(rng.choice(["on", "brake", "coast"])))
            target, tau = motor.lag(float(rng.uniform(6.5, 9.0)))
            sides.append((target, tau, float(rng.uniform(-800, 800)), float(rng.uniform(-1e5, 1e5))))
        t = float(rng.choice([0.0, rng.integers(0, 10**6) * 10.0, rng.uniform(0, 1e6)]))
        physics = t - float(rng.uniform(0, spec.substep_ms))
        ms = float(rng.choice([7.0, 10.0, 20.0, 130.0, 250.0, 1000.0, rng.uniform(0.5, 2000)]))
        args = (t, t + ms, spec.motor_tick_ms, spec.substep_ms, physics, *sides,
                spec.wheel_circumference_cm / 360.0, 1.0 / spec.track_cm)  # fmt: skip
        count, *after = motor_plan(*args, plan)
        python_plan = np.empty_like(plan)
        python_count, *expected = motor_plan.py_func(*args, python_plan)  # its source, in CPython
        assert count == python_count and count > 0
        got = np.array([*plan[:count].ravel(), *after], dtype=np.float64)
        want = np.array([*python_plan[:count].ravel(), *expected], dtype=np.float64)
        assert (got.view(np.int64) == want.view(np.int64)).all()


def pymunk_pushes(world):
    """The push on the two buttons from pymunk's own arbiter API (the lever of World.bumpers)."""
    body, d = world.body, world.spec.bumper_overlap_cm
    origin, angle = body.position, body.angle
    cos_a, sin_a = math.cos(angle), math.sin(angle)
    push = [0.0, 0.0]

    def visit(arbiter):
        mine = arbiter.shapes[0]
        points = arbiter.contact_point_set.points
        if mine not in world.bumper_shapes or not points:
            return
        imp = arbiter.total_impulse
        along_axis = abs(imp.x * cos_a + imp.y * sin_a) / len(points)
        for p in points:
            y = (p.point_a.y - origin.y) * cos_a - (p.point_a.x - origin.x) * sin_a
            push[0] += along_axis * (d + y) / (2 * d)
            push[1] += along_axis * (d - y) / (2 * d)

    body.each_arbiter(visit)
    return push


def test_the_compiled_bar_reading_is_pymunks_bit_for_bit():
    """Random commands in arena A: at every step the push on each button read from Chipmunk's
    structs equals the one from pymunk's arbiters, and so do the bumpers."""
    from nxtsim.sim.sensing import bar_pushes

    sim = nxtsim.Simulation(arena="A", seed=5)
    world, b = sim.world, sim.brick
    rng = np.random.default_rng(5)
    pushed = pressed = 0
    out = np.zeros(2)
    for _ in range(1500):
        if rng.random() < 0.6:  # mostly ahead, into the walls
            b.on_fwd(OUT_BC, int(rng.integers(30, 101)))
        else:
            command(b, rng)
        b.wait(int(rng.choice([10, 50, 250])))
        bar_pushes(*world._c_bar, float(sim.spec.bumper_overlap_cm), out)
        want = pymunk_pushes(world)
        assert np.array(want).view(np.int64).tolist() == out.view(np.int64).tolist()
        pushed += bool(out.any())
        pressed += sum(b.sensor(s) for s in (S2, S3)) > 0
    assert pushed > 300 and pressed > 100  # the bar did meet the walls


@pytest.mark.parametrize("name, reach", [("A", 30.0), ("B", 20.0), ("C", 260.0)])
def test_the_compiled_ray_fan_is_pymunks_bit_for_bit(name, reach):
    """Random poses: the sonar's fan cast in compiled code (World.cast_rays) meets what
    pymunk's own segment queries meet, at the same distances and incidences to the bit, rays
    that miss left out."""
    sim = nxtsim.Simulation(arena=name, seed=0)
    world, sonar = sim.world, sim.world.sonar
    assert world._fan is not None  # the compiled fan is the one under test
    xs, ys = zip(*world.arena.enclosure, strict=True)
    rng = np.random.default_rng(11)
    hits = 0
    for _ in range(800):
        pose = (rng.uniform(min(xs), max(xs)), rng.uniform(min(ys), max(ys)), rng.uniform(0, 360))
        world.place_robot(Pose(*pose))
        body, want = world.body, []
        for a in sonar.ray_angles.tolist():
            start, ang = body.local_to_world(sonar.origin), body.angle + a
            dx, dy = math.cos(ang), math.sin(ang)
            end = (start.x + dx * reach, start.y + dy * reach)
            hit = world.space.segment_query_first(start, end, 0.0, pymunk.ShapeFilter(group=ROBOT_GROUP))
            if hit is not None:
                want.append((hit.alpha * reach, -(hit.normal.x * dx + hit.normal.y * dy)))
        got = world.cast_rays(sonar.origin, sonar.ray_angles, reach)
        assert np.array(got).view(np.int64).tolist() == np.array(want).view(np.int64).tolist()
        hits += len(want)
    assert 0 < hits < 800 * len(sonar.ray_angles)  # hits and misses among them
