"""The viewer under SDL_VIDEODRIVER=dummy: real pygame, real runs, checked by pixels."""

from __future__ import annotations

import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pygame
import pytest

from nxtsim import OUT_BC
from nxtsim.arena.model import Arena
from nxtsim.controller.registry import load_controller
from nxtsim.errors import DisplayError
from nxtsim.runner.run import RunOptions, run_controller
from nxtsim.ui.drawing import COLORS, SPEEDS, bumper_polylines
from nxtsim.ui.replay import ReplayViewer, RunLog
from nxtsim.ui.viewer import LiveViewer, Recorder, WallClock, build_simulation, open_window
from nxtsim.ui.watch import view_run

SIZE = (1200, 720)
SHOTS = Path(os.environ.get("NXTSIM_SHOTS", "")) if os.environ.get("NXTSIM_SHOTS") else None


def _world(pose, p):
    x, y, h = pose
    c, s = math.cos(math.radians(h)), math.sin(math.radians(h))
    return (x + c * p[0] - s * p[1], y + s * p[0] + c * p[1])


def _color(surf, tf, pose, p):
    return tuple(surf.get_at(tf.to_pixel(_world(pose, p))))[:3]


def _near(surf, tf, pose, p, color, r=1):
    px, py = tf.to_pixel(_world(pose, p))
    return any(
        tuple(surf.get_at((px + dx, py + dy)))[:3] == color
        for dx in range(-r, r + 1)
        for dy in range(-r, r + 1)
    )


def assert_robot_at(surf, tf, spec, pose):
    """The chassis colour sits at three body points that fix position and heading."""
    chassis = COLORS["chassis"]
    front = (spec.chassis_front_cm - 3.5, 3.0)  # clear of the brick, sonar, mark and wheels
    for p in [front, (spec.chassis_back_cm + 1.5, 2.5), (spec.chassis_back_cm + 1.5, -2.5)]:
        assert _color(surf, tf, pose, p) == chassis, (pose, p)
    assert _color(surf, tf, pose, (-3.0, 0.0)) != chassis  # the brick: the heading is right


def assert_bumpers(surf, tf, points, pose, left, right):
    lit = COLORS["bumper_lit"]
    lp, rp = bumper_polylines(points)
    for plate, pressed in ((lp, left), (rp, right)):
        (x1, y1), (x2, y2) = plate[1], plate[2]  # the half bar
        mid = ((x1 + x2) / 2, (y1 + y2) / 2)
        if pressed:
            assert _color(surf, tf, pose, mid) == lit, (pose, plate, pressed)
        else:
            assert not _near(surf, tf, pose, mid, lit, 2), (pose, plate, pressed)


def assert_q_panel(surf, layout, policy):
    greedy = COLORS["greedy"]
    for s, g in enumerate(policy, start=1):
        for a in range(1, layout.n_actions + 1):
            c = layout.cell(s, a)
            top = tuple(surf.get_at((c.centerx, c.y + 1)))[:3]
            assert (top == greedy) == (a == g), (s, a, g)


def _drive_into_wall(sim, heading):
    sim.place_robot(35.0, 45.0, heading)
    for _ in range(40):
        sim.brick.on_fwd(OUT_BC, 60)
        sim.brick.wait(100)
        if any(sim.world.bumpers()):
            sim.brick.wait(100)
            break


@pytest.mark.parametrize(
    "arena,controller", [("A", "wander-1"), ("B", "wander-2"), ("C", "wander-3")]
)
def test_screenshot_of_a_run(arena, controller, tmp_path):
    opts = RunOptions(controller=controller, arena=arena, steps=120, seed=3)
    sim = build_simulation(opts)
    surf = pygame.Surface(SIZE)
    viewer = LiveViewer(sim, load_controller(controller), surf, speed=math.inf)
    result = run_controller(opts, sim=sim, on_step=viewer.on_step, plots=False, write_files=False)
    assert result.status == "complete"
    viewer.render()
    pygame.image.save(surf, str((SHOTS or tmp_path) / f"view_{arena}.png"))
    pose = sim.robot_pose()
    assert_robot_at(surf, viewer.tf, sim.spec, pose)
    left, right = sim.world.bumpers()
    assert_bumpers(surf, viewer.tf, sim.world.bumper_points, pose, left, right)
    policy = [int(a) for a in result.learner.policy]
    assert viewer.layout is not None and viewer.layout.n_states == len(policy)
    assert_q_panel(surf, viewer.layout, policy)


@pytest.mark.parametrize("heading", [90.0, 65.0, 115.0, 0.0])
def test_bumper_lit_exactly_when_pressed(heading):
    opts = RunOptions(controller="wander-1", arena="A", steps=1)
    sim = build_simulation(opts)
    surf = pygame.Surface(SIZE)
    viewer = LiveViewer(sim, load_controller("wander-1"), surf)
    _drive_into_wall(sim, heading)
    left, right = sim.world.bumpers()
    assert left or right  # it reached the wall
    viewer.render()
    pose = sim.robot_pose()
    assert_robot_at(surf, viewer.tf, sim.spec, pose)
    assert_bumpers(surf, viewer.tf, sim.world.bumper_points, pose, left, right)
    # and unlit after backing off
    sim.brick.on_rev(OUT_BC, 60)
    sim.brick.wait(600)
    assert sim.world.bumpers() == (0, 0)
    viewer.render()
    assert_bumpers(surf, viewer.tf, sim.world.bumper_points, sim.robot_pose(), 0, 0)


def _key(key, uni=""):
    return pygame.event.Event(pygame.KEYDOWN, key=key, mod=0, unicode=uni)


class Script:
    """An event source handing out one list of events per call, then nothing."""

    def __init__(self, *batches):
        self.batches = list(batches)
        self.calls = 0

    def __call__(self):
        self.calls += 1
        return self.batches.pop(0) if self.batches else []


def test_viewer_writes_the_headless_files(tmp_path):
    opts = dict(controller="wander-1", arena="A", steps=60, seed=5)
    run_controller(RunOptions(**opts, out=str(tmp_path / "headless")), plots=False)
    ropts = RunOptions(**opts, out=str(tmp_path / "viewed"))
    sim = build_simulation(ropts)
    script = Script([_key(pygame.K_SPACE)], [_key(pygame.K_n)], [_key(pygame.K_SPACE)])
    viewer = LiveViewer(
        sim,
        load_controller("wander-1"),
        pygame.Surface(SIZE),
        speed=math.inf,
        events=script,
        wall=WallClock(sleep=lambda s: None),
        max_fps=1e9,  # a frame after every step: the most the viewer can interfere
    )
    result = run_controller(ropts, sim=sim, on_step=viewer.on_step, plots=False)
    assert result.status == "complete" and not script.batches and not viewer.paused
    assert viewer.frames >= 60
    for name in ("steps.csv", "summary.json", "checkpoint.json"):
        assert (tmp_path / "viewed" / name).read_bytes() == (
            tmp_path / "headless" / name
        ).read_bytes(), name


def test_single_step_pauses_after_each_step(tmp_path):
    opts = RunOptions(controller="wander-1", arena="A", steps=30, seed=1)
    sim = build_simulation(opts)
    seen = []

    class Spy(LiveViewer):
        def on_step(self, info):
            seen.append((info["step"], self.paused))
            super().on_step(info)

    # pause at once, then three single steps, then save and stop
    script = Script(
        [_key(pygame.K_n)], [_key(pygame.K_n)], [_key(pygame.K_LEFT)], [], [_key(pygame.K_s)]
    )
    viewer = Spy(
        sim,
        load_controller("wander-1"),
        pygame.Surface(SIZE),
        events=script,
        wall=WallClock(sleep=lambda s: None),
        speed=math.inf,
    )
    result = run_controller(opts, sim=sim, on_step=viewer.on_step, plots=False, write_files=False)
    assert result.status == "interrupted"
    assert result.summary["steps"] <= 5 and viewer.paused


def test_save_and_stop_keeps_the_checkpoint(tmp_path):
    opts = RunOptions(controller="wander-2", arena="B", steps=200, seed=2, out=str(tmp_path / "r"))
    sim = build_simulation(opts)
    viewer = LiveViewer(
        sim,
        load_controller("wander-2"),
        pygame.Surface(SIZE),
        events=Script([], [_key(pygame.K_RIGHT)]),
        speed=math.inf,
        max_fps=1e9,
    )
    result = run_controller(opts, sim=sim, on_step=viewer.on_step, plots=False)
    assert result.status == "interrupted" and result.summary["steps"] == 2
    assert (tmp_path / "r" / "checkpoint.json").exists()


@pytest.mark.slow
def test_exploit_button_switches_off_exploration():
    opts = RunOptions(controller="wander-1", arena="A", steps=300, seed=0)
    sim = build_simulation(opts)
    strategies = []
    viewer = LiveViewer(
        sim,
        load_controller("wander-1"),
        pygame.Surface(SIZE),
        events=Script([_key(pygame.K_e)]),
        speed=math.inf,
        max_fps=1e9,
    )

    def hook(info):
        strategies.append(info["strategy"])
        viewer.on_step(info)

    run_controller(opts, sim=sim, on_step=hook, plots=False, write_files=False)
    assert viewer.exploit and set(strategies[1:]) == {"exploit"}
    viewer.handle_event(_key(pygame.K_e))
    assert not viewer.exploit and viewer.learner.exploration.epsilon == pytest.approx(0.3)


def test_keys_speed_help_and_trail():
    opts = RunOptions(controller="bumper_demo", arena="A", steps=5)
    sim = build_simulation(opts)
    surf = pygame.Surface(SIZE)
    viewer = LiveViewer(sim, load_controller("bumper_demo"), surf, speed=1)
    assert viewer.speed == 1
    viewer.handle_event(_key(pygame.K_EQUALS, "+"))
    assert viewer.speed == SPEEDS[1]
    viewer.handle_event(_key(pygame.K_0, "0"))
    assert math.isinf(viewer.speed)
    viewer.handle_event(_key(pygame.K_MINUS, "-"))
    assert viewer.speed == SPEEDS[-2]
    viewer.handle_event(_key(pygame.K_1, "1"))
    assert viewer.speed == 1
    before = pygame.image.tobytes(viewer.render(), "RGB")
    viewer.handle_event(_key(pygame.K_h, "h"))
    assert viewer.show_help
    assert pygame.image.tobytes(viewer.render(), "RGB") != before
    viewer.handle_event(_key(pygame.K_SPACE, " "))  # any key closes the help first
    assert not viewer.show_help and viewer.paused
    viewer.handle_event(pygame.event.Event(pygame.QUIT))
    assert viewer.stop_requested


def test_reflex_controller_and_real_time_pacing():
    """bumper_demo has no Q panel; at 25x the run takes ~its simulated time / 25 (fake clock)."""
    opts = RunOptions(controller="bumper_demo", arena="C", steps=40, seed=0)
    sim = build_simulation(opts)
    now = [0.0]
    viewer = LiveViewer(
        sim,
        load_controller("bumper_demo"),
        pygame.Surface(SIZE),
        speed=25,
        wall=WallClock(now=lambda: now[0], sleep=lambda s: now.__setitem__(0, now[0] + s)),
    )
    run_controller(opts, sim=sim, on_step=viewer.on_step, plots=False, write_files=False)
    assert now[0] == pytest.approx(40 * 0.25 / 25, rel=0.05)
    viewer.render()
    assert viewer.layout is None
    assert_robot_at(viewer.surface, viewer.tf, sim.spec, sim.robot_pose())


def test_record_gif_and_png_without_a_window(tmp_path):
    from PIL import Image

    opts = RunOptions(controller="wander-1", arena="B", steps=40, seed=0, out=str(tmp_path / "r"))
    result, viewer = view_run(
        opts, record=tmp_path / "run.gif", window=False, record_every=4, plots=False
    )
    assert result.status == "complete"
    gif = Image.open(tmp_path / "run.gif")
    assert gif.n_frames == 10 and gif.size[0] == 480
    opts.out = str(tmp_path / "r2")
    view_run(opts, record=tmp_path / "last.png", window=False, plots=False)
    img = pygame.image.load(str(tmp_path / "last.png"))
    assert img.get_size() == SIZE
    assert tuple(img.get_at((5, 5)))[:3] == tuple(viewer.surface.get_at((5, 5)))[:3]


def test_record_refuses_unknown_file_types(tmp_path):
    with pytest.raises(DisplayError, match=".png"):
        Recorder(tmp_path / "run.avi")


def test_no_display_is_a_clear_message(monkeypatch):
    for var in ("DISPLAY", "WAYLAND_DISPLAY", "SDL_VIDEODRIVER"):
        monkeypatch.delenv(var, raising=False)
    with pytest.raises(DisplayError, match="--record"):
        open_window()


def test_no_display_from_the_command_line(tmp_path):
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    env.pop("SDL_VIDEODRIVER", None)
    proc = subprocess.run(
        [sys.executable, "-m", "nxtsim", "view", "--steps", "3", "--out", str(tmp_path / "r")],
        capture_output=True,
        text=True,
        env=env,
        timeout=60,
    )
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.startswith("error: no display") and "Traceback" not in proc.stderr


def test_replay_shows_the_logged_poses_frame_by_frame(tmp_path):
    out = tmp_path / "run"
    result = run_controller(
        RunOptions(controller="wander-1", arena="A", steps=80, seed=4, out=str(out)), plots=False
    )
    log = RunLog.load(out)
    assert len(log) == 80
    # Q rebuilt from the log ends where the learner ended
    assert np.allclose(log.q[-1], np.array(result.summary["q"]), atol=1e-6)
    surf = pygame.Surface(SIZE)
    rv = ReplayViewer(log, surf)
    pressed_seen = False
    for i, row in enumerate(log.rows):
        rv.seek(i)
        rv.render()
        pose = (row["x"], row["y"], row["h"])
        assert_robot_at(surf, rv.tf, log.spec, pose)
        left, right = int(row["sensor_S3"]), int(row["sensor_S2"])
        pressed_seen |= bool(left or right)
        assert_bumpers(surf, rv.tf, log.bumper_points, pose, left, right)
        assert_q_panel(surf, rv.layout, row["policy_i"])
    assert pressed_seen
    if SHOTS:
        pygame.image.save(surf, str(SHOTS / "replay_A.png"))


def test_replay_controls_scrub_and_play(tmp_path):
    out = tmp_path / "run"
    run_controller(
        RunOptions(controller="wander-2", arena="C", steps=50, seed=0, out=str(out)), plots=False
    )
    rv = ReplayViewer(RunLog.load(out), pygame.Surface(SIZE), speed=10)
    r = rv.scrub_rect
    rv.handle_event(
        pygame.event.Event(pygame.MOUSEBUTTONDOWN, button=1, pos=(r.x + r.w // 2, r.centery))
    )
    assert not rv.playing and rv.index == round(0.5 * 49)
    rv.handle_event(
        pygame.event.Event(pygame.MOUSEMOTION, pos=(r.right, r.centery), buttons=(1, 0, 0))
    )
    assert rv.index == 49
    rv.handle_event(pygame.event.Event(pygame.MOUSEBUTTONUP, button=1, pos=(r.right, r.centery)))
    rv.handle_event(_key(pygame.K_HOME))
    rv.handle_event(_key(pygame.K_RIGHT))
    assert rv.index == 1
    rv.handle_event(_key(pygame.K_SPACE, " "))
    assert rv.playing
    rows = rv.log.rows  # a step lasts STEP_TIME plus the task's PROGRAM_TIME_MS (282 ms)
    step_ms = (rows[-1]["time_ms"] - rows[0]["time_ms"]) / (len(rows) - 1)
    assert step_ms > 250
    rv.advance(1.0)  # 1 s at 10x real time = 10 s of the log
    assert rv.index == int(1 + 10_000 / step_ms)
    rv.advance(10.0)
    assert rv.index == 49 and not rv.playing
    rv.handle_event(_key(pygame.K_q, "q"))
    assert rv.quit


def test_window_path_under_the_dummy_driver():
    """A real display surface (dummy driver): frames are flipped; hold() ends on esc."""
    surface = open_window(SIZE, "test")
    try:
        opts = RunOptions(controller="wander-1", arena="A", steps=20, seed=0)
        sim = build_simulation(opts)
        viewer = LiveViewer(
            sim, load_controller("wander-1"), surface, speed=math.inf, window=True, max_fps=1e9
        )
        run_controller(opts, sim=sim, on_step=viewer.on_step, plots=False, write_files=False)
        assert viewer.frames >= 20
        viewer.events = Script([_key(pygame.K_t)], [_key(pygame.K_ESCAPE)])
        viewer.sleep = lambda s: None
        viewer.hold()
        assert not viewer.show_trail
    finally:
        pygame.display.quit()


def _cone_pixels(arena, pose, sonar_cm, clip_to):
    """The pixels the sonar cone changes, as world points (cm), drawn with or without the arena."""
    from nxtsim.robot.spec import RobotSpec
    from nxtsim.ui.drawing import RobotState, Transform, draw_robot

    x0, y0, x1, y1 = arena.bounds
    surf = pygame.Surface((500, 500))
    tf = Transform((x0 - 60, y0 - 60, x1 + 60, y1 + 60), surf.get_rect())
    spec = RobotSpec()
    plain = pygame.Surface((500, 500))
    plain.fill((0, 0, 0))
    surf.fill((0, 0, 0))
    state = RobotState(*pose, sonar_cm=sonar_cm)
    bumper = [(7.5, 11.0), (10.0, 8.5), (10.0, -8.5), (7.5, -11.0)]
    draw_robot(plain, tf, spec, state, bumper, show_sonar=False)
    draw_robot(surf, tf, spec, state, bumper, arena=clip_to)
    a, b = pygame.surfarray.array3d(surf), pygame.surfarray.array3d(plain)
    changed = np.argwhere((a != b).any(axis=2))
    return [tf.to_world((int(px), int(py))) for px, py in changed]


def test_the_sonar_cone_stops_at_the_first_wall():
    """It used to be drawn through walls and obstacles, past the arena, out to 255 cm."""
    a = Arena.load("A")
    pose = (35.0, 45.0, 90.0)  # the north wall 25 cm ahead
    unclipped = _cone_pixels(a, pose, 255, None)
    assert max(y for _, y in unclipped) > 100  # the old drawing: far past the wall at y = 70
    clipped = _cone_pixels(a, pose, 255, a)
    assert clipped and max(y for _, y in clipped) <= 70.0 + 1.0  # a pixel's rounding
    b = Arena.load("B")  # B's box spans y 31..39 in the middle
    behind = [p for p in _cone_pixels(b, (52.5, 12.0, 90.0), 255, b) if abs(p[0] - 52.5) < 10]
    assert behind and max(y for _, y in behind) <= 31.0 + 1.0
    echo = _cone_pixels(b, (52.5, 12.0, 90.0), 10, b)  # an echo nearer than the box: its reach
    assert max(y for x, y in echo if abs(x - 52.5) < 3) < 31.0


def test_after_the_run_s_closes_and_a_step_key_says_the_run_is_over():
    """``s`` (save and stop, as the help says) did nothing once the run had finished."""
    surface = open_window(SIZE, "test")
    try:
        opts = RunOptions(controller="wander-1", arena="A", steps=5, seed=0)
        sim = build_simulation(opts)
        viewer = LiveViewer(
            sim, load_controller("wander-1"), surface, speed=math.inf, window=True, max_fps=1e9
        )
        run_controller(opts, sim=sim, on_step=viewer.on_step, plots=False, write_files=False)
        texts = []
        viewer.sleep = lambda s: texts.append(viewer.hold_text)
        viewer.events = Script(
            [_key(pygame.K_n, "n")], [_key(pygame.K_s, "s")], [_key(pygame.K_ESCAPE)]
        )
        viewer.hold()
        assert viewer.events.calls == 2  # s closed it; esc was not needed
        assert texts[0] == "the run is over (5 steps): no more steps; esc or s to close"
    finally:
        pygame.display.quit()
