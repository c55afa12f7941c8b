"""The pygame viewer: the arena to scale, the robot and its sensors, the learner's panel; replay.

Three layers, each usable on its own (Minigrid style: the handlers take plain pygame events, so
tests drive them with synthetic ones; every drawing goes onto a Surface, on-screen or off-screen):

* drawing functions — :func:`draw_arena`, :func:`draw_robot`, :func:`draw_trail`,
  :func:`draw_panel` — that know nothing of windows;
* :class:`LiveViewer` — watches a run of :func:`nxtsim.learning.run.run_task` through its
  ``on_step`` hook, with the brick's three buttons (single step, exploit, save and stop), pause,
  speed from real time to as fast as it goes (frames are skipped; the learning never waits for the
  frame rate) and a key-help overlay;
* :class:`ReplayViewer` — plays a run folder's ``steps.csv`` back, with pause, speed and scrubbing.

:class:`Recorder` writes ``.png`` (the last frame), ``.gif`` or ``.mp4`` (the run) through imageio
(the ``record`` extra). :func:`open_window` raises :class:`~nxtsim.errors.DisplayError` with what to
do instead when there is no display.

Units: the world is in cm (y up, angles CCW in degrees), the screen in pixels (y down).
"""

from __future__ import annotations

import csv
import json
import math
import os
import time
from collections import deque
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
import pygame  # noqa: E402

from .arena import Arena
from .errors import DisplayError, NxtsimError, RunError
from .robot import RobotSpec

__all__ = [
    "render_frame",
    "Transform",
    "RobotState",
    "PanelInfo",
    "LiveViewer",
    "ReplayViewer",
    "RunLog",
    "Recorder",
    "open_window",
    "build_simulation",
    "view_run",
    "replay_run",
    "draw_arena",
    "draw_robot",
    "draw_trail",
    "draw_panel",
    "bumper_polylines",
    "SPEEDS",
    "WINDOW_SIZE",
    "PANEL_WIDTH",
    "COLORS",
]

WINDOW_SIZE = (1200, 720)  # px, default window
PANEL_WIDTH = 400  # px, the side panel
MARGIN = 18  # px around the arena
MAX_FPS = 30  # frames per second drawn at most
TRAIL_STEPS = 600  # steps kept in the fading trail
#: real-time factors the speed keys step through; math.inf = as fast as it goes
SPEEDS: tuple[float, ...] = (1, 2, 5, 10, 25, 100, math.inf)

COLORS: dict[str, tuple[int, int, int]] = {
    "background": (28, 30, 36),
    "outside": (58, 60, 68),
    "floor": (238, 234, 224),
    "grid": (222, 216, 204),
    "enclosure": (30, 30, 36),
    "wall": (40, 40, 48),
    "obstacle": (128, 100, 74),
    "obstacle_edge": (70, 52, 36),
    "chassis": (72, 122, 206),  # used by nothing else: the tests find the robot by it
    "brick": (214, 218, 226),
    "wheel": (18, 18, 18),
    "caster": (120, 120, 124),
    "bumper_off": (96, 96, 100),
    "bumper_lit": (255, 64, 32),  # a pressed bumper plate
    "sonar": (46, 160, 92),
    "sonar_far": (140, 180, 150),
    "trail": (222, 128, 36),
    "text": (232, 232, 236),
    "dim": (150, 152, 160),
    "panel": (38, 40, 48),
    "greedy": (255, 214, 0),  # the greedy action's frame in the Q heat map
    "ok": (90, 200, 110),
    "bad": (230, 90, 80),
    "explore": (255, 150, 60),
    "plot": (110, 170, 255),
}


# ---------------------------------------------------------------------------- geometry
class Transform:
    """World (cm, y up) to screen (px, y down) for an arena fitted into a screen rectangle."""

    def __init__(self, bounds: tuple[float, float, float, float], rect: pygame.Rect, margin=MARGIN):
        x0, y0, x1, y1 = bounds
        self.bounds = bounds
        self.rect = pygame.Rect(rect)
        w, h = max(x1 - x0, 1e-6), max(y1 - y0, 1e-6)
        self.scale = min((self.rect.w - 2 * margin) / w, (self.rect.h - 2 * margin) / h)  # px/cm
        self.ox = self.rect.x + (self.rect.w - w * self.scale) / 2 - x0 * self.scale
        self.oy = self.rect.y + (self.rect.h + h * self.scale) / 2 + y0 * self.scale

    def to_screen(self, p: Sequence[float]) -> tuple[float, float]:
        """A world point (cm) on the screen (px, float)."""
        return (self.ox + p[0] * self.scale, self.oy - p[1] * self.scale)

    def to_pixel(self, p: Sequence[float]) -> tuple[int, int]:
        """A world point (cm) as the integer pixel it falls in."""
        x, y = self.to_screen(p)
        return (int(math.floor(x)), int(math.floor(y)))

    def to_world(self, q: Sequence[float]) -> tuple[float, float]:
        """A screen point (px) in the world (cm)."""
        return ((q[0] - self.ox) / self.scale, (self.oy - q[1]) / self.scale)

    def px(self, cm: float) -> float:
        """A length in cm as pixels."""
        return cm * self.scale


def _body_to_world(pose: Sequence[float], p: Sequence[float]) -> tuple[float, float]:
    x, y, h = pose
    c, s = math.cos(math.radians(h)), math.sin(math.radians(h))
    return (x + c * p[0] - s * p[1], y + s * p[0] + c * p[1])


def bumper_polylines(
    points: Sequence[Sequence[float]],
) -> tuple[list[tuple[float, float]], list[tuple[float, float]]]:
    """The left and right bumper plates (body frame, cm) from the world's ``bumper_points``.

    ``points`` run [left wing tip, bar's left end, bar's right end, right wing tip]
    (:attr:`nxtsim.world.World.bumper_points`). The bar is one piece; a press left of the middle
    closes the left switch, right of it the right one, so the viewer lights the half whose switch
    reads 1.
    """
    p0, p1, p2, p3 = (tuple(map(float, p)) for p in points)
    mid = ((p1[0] + p2[0]) / 2, (p1[1] + p2[1]) / 2)
    return [p0, p1, mid], [mid, p2, p3]


@dataclass
class RobotState:
    """What the viewer draws of the robot: pose (cm, deg), bumper switches, sonar reading (cm)."""

    x: float
    y: float
    heading: float
    left: int = 0
    right: int = 0
    sonar_cm: int | None = None  # None: no reading to show

    @classmethod
    def from_sim(cls, sim) -> RobotState:
        """The robot of a live Simulation now (reads no sensor that would draw noise)."""
        x, y, h = sim.robot_pose()
        left, right = sim.world.bumpers()
        sonar = sim.world.sonar
        return cls(x, y, h, left, right, sonar.held if sonar.last_sample_ms is not None else None)

    @property
    def pose(self) -> tuple[float, float, float]:
        return (self.x, self.y, self.heading)


# ---------------------------------------------------------------------------- drawing
def render_frame(sim, size: tuple[int, int] = (480, 480)) -> np.ndarray:
    """The arena and robot of ``sim`` now, off-screen, as an RGB array (H x W x 3, uint8).

    What Gymnasium's ``render_mode="rgb_array"`` returns (:mod:`nxtsim.gym`); needs no display.
    """
    surf = pygame.Surface(size)
    surf.fill(COLORS["floor"])
    tf = Transform(sim.arena.bounds, surf.get_rect())
    draw_arena(surf, sim.arena, tf)
    draw_robot(surf, tf, sim.spec, RobotState.from_sim(sim), sim.world.bumper_points)
    return np.transpose(pygame.surfarray.array3d(surf), (1, 0, 2)).copy()


def _font(size: int) -> pygame.font.Font:
    if not pygame.font.get_init():
        pygame.font.init()
    key = size
    cached = _FONTS.get(key)
    if cached is None:
        cached = _FONTS[key] = pygame.font.Font(None, size)
    return cached


_FONTS: dict[int, pygame.font.Font] = {}


def _text(surf, text: str, pos, color=None, size: int = 20, anchor: str = "topleft") -> pygame.Rect:
    img = _font(size).render(text, True, color or COLORS["text"])
    r = img.get_rect(**{anchor: pos})
    surf.blit(img, r)
    return r


def draw_arena(
    surf: pygame.Surface, arena: Arena, tf: Transform, grid_cm: float = 10.0
) -> pygame.Rect:
    """The enclosure, its free walls and obstacles, to scale, with a ``grid_cm`` grid and a 10 cm bar."""
    rect = tf.rect
    floor = pygame.Surface(rect.size)
    floor.fill(COLORS["floor"])
    x0, y0, x1, y1 = arena.bounds
    if grid_cm > 0 and tf.px(grid_cm) >= 4:
        gx = math.floor(x0 / grid_cm) * grid_cm
        while gx <= x1 + 1e-9:
            a, b = tf.to_screen((gx, y0)), tf.to_screen((gx, y1))
            pygame.draw.line(
                floor,
                COLORS["grid"],
                (a[0] - rect.x, a[1] - rect.y),
                (b[0] - rect.x, b[1] - rect.y),
            )
            gx += grid_cm
        gy = math.floor(y0 / grid_cm) * grid_cm
        while gy <= y1 + 1e-9:
            a, b = tf.to_screen((x0, gy)), tf.to_screen((x1, gy))
            pygame.draw.line(
                floor,
                COLORS["grid"],
                (a[0] - rect.x, a[1] - rect.y),
                (b[0] - rect.x, b[1] - rect.y),
            )
            gy += grid_cm
    cut = pygame.Surface(rect.size)
    cut.fill(COLORS["outside"])
    key = (255, 0, 255)
    enc = [(p[0] - rect.x, p[1] - rect.y) for p in map(tf.to_screen, arena.enclosure)]
    pygame.draw.polygon(cut, key, enc)
    cut.set_colorkey(key)
    floor.blit(cut, (0, 0))
    surf.blit(floor, rect.topleft)
    outline = [tf.to_screen(p) for p in arena.enclosure]
    pygame.draw.polygon(surf, COLORS["enclosure"], outline, 3)
    for q in outline:  # fill the joins pygame leaves open at the corners
        pygame.draw.circle(surf, COLORS["enclosure"], q, 2)
    for w in arena.walls:
        pygame.draw.polygon(surf, COLORS["wall"], [tf.to_screen(p) for p in w.polygon()])
    for o in arena.obstacles:
        pts = [tf.to_screen(p) for p in o.polygon()]
        pygame.draw.polygon(surf, COLORS["obstacle"], pts)
        pygame.draw.polygon(surf, COLORS["obstacle_edge"], pts, 2)
    # scale bar: 10 cm
    bar = tf.px(10.0)
    bx, by = rect.x + 8, rect.bottom - 8
    pygame.draw.line(surf, COLORS["text"], (bx, by), (bx + bar, by), 2)
    _text(surf, "10 cm", (bx + bar + 5, by + 2), COLORS["dim"], 16, "bottomleft")
    return rect


def draw_robot(
    surf: pygame.Surface,
    tf: Transform,
    spec: RobotSpec,
    state: RobotState,
    bumper_points: Sequence[Sequence[float]],
    show_sonar: bool = True,
) -> None:
    """The robot to scale: sonar cone with its reading, chassis, wheels, caster, bumper plates.

    ``bumper_points`` is the world's bar-and-wings outline (body frame). A bumper plate is drawn
    in ``COLORS["bumper_lit"]`` exactly when its switch reads 1.
    """
    pose = state.pose

    def poly(points: Iterable[Sequence[float]]) -> list[tuple[float, float]]:
        return [tf.to_screen(_body_to_world(pose, p)) for p in points]

    if show_sonar and state.sonar_cm is not None:
        _draw_sonar(surf, tf, spec, state)
    hw = spec.chassis_half_width_cm
    tyre = min(2.6, hw * 0.4)  # cm, tyre width
    body_hw = max(spec.track_cm / 2 - tyre / 2 - 0.3, 1.0)
    back, front = spec.chassis_back_cm, spec.chassis_front_cm
    # the front arm carrying the bumper bar
    pygame.draw.polygon(
        surf,
        COLORS["bumper_off"],
        poly([(front, -1.2), (spec.bumper_x_cm, -1.2), (spec.bumper_x_cm, 1.2), (front, 1.2)]),
    )
    pygame.draw.polygon(
        surf,
        COLORS["chassis"],
        poly([(back, -body_hw), (front, -body_hw), (front, body_hw), (back, body_hw)]),
    )
    # the NXT brick on top, over the axle and the caster end, with its screen
    bb, bf = back + 3.0, min(0.0, front - 3.0)
    if bf > bb + 2:
        pygame.draw.polygon(
            surf,
            COLORS["brick"],
            poly([(bb, -body_hw + 1), (bf, -body_hw + 1), (bf, body_hw - 1), (bb, body_hw - 1)]),
        )
    # sonar "eyes"
    sx = spec.sonar_x_cm
    pygame.draw.polygon(
        surf,
        COLORS["sonar"],
        poly([(sx - 0.8, -2.5), (sx + 0.8, -2.5), (sx + 0.8, 2.5), (sx - 0.8, 2.5)]),
    )
    r = spec.wheel_diameter_cm / 2
    for yc in (spec.track_cm / 2, -spec.track_cm / 2):
        pygame.draw.polygon(
            surf,
            COLORS["wheel"],
            poly(
                [(-r, yc - tyre / 2), (r, yc - tyre / 2), (r, yc + tyre / 2), (-r, yc + tyre / 2)]
            ),
        )
    cx = tf.to_screen(_body_to_world(pose, (spec.caster_x_cm, 0.0)))
    pygame.draw.circle(surf, COLORS["caster"], cx, max(2.0, tf.px(1.2)))
    # heading mark: a small triangle on the chassis' front
    tip = front - 0.5
    pygame.draw.polygon(
        surf, COLORS["brick"], poly([(tip, 0.0), (tip - 2.5, 1.5), (tip - 2.5, -1.5)])
    )
    width = max(3, int(round(tf.px(0.9))))
    left, right = bumper_polylines(bumper_points)
    for points, pressed in ((left, state.left), (right, state.right)):
        color = COLORS["bumper_lit"] if pressed else COLORS["bumper_off"]
        pygame.draw.lines(surf, color, False, poly(points), width)
        for p in poly(points):
            pygame.draw.circle(surf, color, p, width / 2)


def _draw_sonar(surf: pygame.Surface, tf: Transform, spec: RobotSpec, state: RobotState) -> None:
    pose = state.pose
    no_echo = state.sonar_cm is None or state.sonar_cm >= 255
    reach = spec.sonar_range_cm if no_echo else float(state.sonar_cm)
    reach = min(reach, 400.0)
    half = spec.sonar_cone_deg / 2
    origin = (spec.sonar_x_cm, spec.sonar_y_cm)
    arc = [
        (
            origin[0] + reach * math.cos(math.radians(a)),
            origin[1] + reach * math.sin(math.radians(a)),
        )
        for a in np.linspace(-half, half, 9)
    ]
    pts = [tf.to_screen(_body_to_world(pose, p)) for p in [origin, *arc]]
    xs, ys = [p[0] for p in pts], [p[1] for p in pts]
    box = pygame.Rect(
        int(min(xs)) - 2, int(min(ys)) - 2, int(max(xs) - min(xs)) + 5, int(max(ys) - min(ys)) + 5
    )
    box = box.clip(tf.rect)
    if box.w <= 0 or box.h <= 0:
        return
    layer = pygame.Surface(box.size, pygame.SRCALPHA)
    local = [(p[0] - box.x, p[1] - box.y) for p in pts]
    color = COLORS["sonar_far"] if no_echo else COLORS["sonar"]
    pygame.draw.polygon(layer, (*color, 40 if no_echo else 70), local)
    if not no_echo:
        pygame.draw.lines(layer, (*color, 230), False, local[1:], 2)
    surf.blit(layer, box.topleft)
    if not no_echo:
        end = tf.to_screen(_body_to_world(pose, arc[len(arc) // 2]))
        _text(
            surf,
            f"{state.sonar_cm} cm",
            (end[0] + 4, end[1] - 4),
            COLORS["sonar"],
            16,
            "bottomleft",
        )


def draw_trail(surf: pygame.Surface, tf: Transform, points: Sequence[Sequence[float]]) -> None:
    """The robot's recent path, fading from the floor colour (oldest) to the trail colour."""
    n = len(points)
    if n < 2:
        return
    f, t = COLORS["floor"], COLORS["trail"]
    step = max(1, n // 300)  # at most ~300 segments
    pts = [tf.to_screen(points[i]) for i in range(0, n, step)]
    if (n - 1) % step:
        pts.append(tf.to_screen(points[-1]))
    m = len(pts)
    for i in range(1, m):
        k = i / (m - 1)
        color = tuple(int(f[j] + (t[j] - f[j]) * k) for j in range(3))
        pygame.draw.line(surf, color, pts[i - 1], pts[i], 2)


# ---------------------------------------------------------------------------- the panel
@dataclass
class PanelInfo:
    """What the side panel shows (any field may be missing: a reflex controller has no Q)."""

    title: str = ""
    step: int = 0
    n_steps: int | None = None
    time_ms: float = 0.0
    s: int | None = None
    a: int | None = None
    sp: int | None = None  # the state the step ended in
    r: float | None = None
    alpha: float | None = None
    strategy: str | None = None
    q: np.ndarray | None = None
    policy: Sequence[int] | None = None  # greedy action per state, 1-based
    expected: Sequence[frozenset[int]] | None = None
    state_names: Sequence[str] = ()
    action_names: Sequence[str] = ()
    reward_blocks: Sequence[float] = ()  # reward summed per 100 steps
    sensors: str = ""
    status: list[tuple[str, tuple[int, int, int]]] = field(default_factory=list)


class PanelLayout:
    """Where the panel puts things (so that tests can look at the right pixels)."""

    def __init__(self, rect: pygame.Rect, n_states: int, n_actions: int):
        self.rect = pygame.Rect(rect)
        self.n_states, self.n_actions = n_states, n_actions
        self.q_top = self.rect.y + 288
        self.label_w = 34
        exp_w = 64
        avail_w = self.rect.w - 24 - self.label_w - exp_w
        self.cell_w = int(max(12, min(46, avail_w // max(n_actions, 1))))
        self.cell_h = int(max(10, min(26, 250 // max(n_states, 1))))
        self.q_left = self.rect.x + 12 + self.label_w
        self.exp_x = self.q_left + self.cell_w * n_actions + 8
        self.q_bottom = self.q_top + self.cell_h * n_states

    def cell(self, s: int, a: int) -> pygame.Rect:
        """The heat-map cell of state ``s`` and action ``a`` (1-based)."""
        return pygame.Rect(
            self.q_left + (a - 1) * self.cell_w,
            self.q_top + (s - 1) * self.cell_h,
            self.cell_w,
            self.cell_h,
        )


def _heat(v: float) -> tuple[int, int, int]:
    """-1..1 to blue-white-red."""
    v = max(-1.0, min(1.0, v))
    if v >= 0:
        return (255, int(255 - 170 * v), int(255 - 200 * v))
    return (int(255 + 200 * v), int(255 + 120 * v), 255)


def draw_panel(surf: pygame.Surface, rect: pygame.Rect, info: PanelInfo) -> PanelLayout | None:
    """The side panel: step, time, s, a, reward, alpha, exploration choice, Q heat map, reward plot.

    Returns the layout of the Q heat map (None for a controller without one).
    """
    from .learning.policy import action_label, state_label

    rect = pygame.Rect(rect)
    pygame.draw.rect(surf, COLORS["panel"], rect)
    x, y = rect.x + 12, rect.y + 10
    _text(surf, info.title, (x, y), size=24)
    y += 26
    for text, color in info.status:
        _text(surf, text, (x, y), color, 20)
        x += _font(20).size(text)[0] + 12
    x = rect.x + 12
    y += 22
    t = info.time_ms / 1000.0
    steps = f"{info.step}" + (f" / {info.n_steps}" if info.n_steps else "")
    rows: list[tuple[str, str, tuple[int, int, int] | None]] = [
        ("step", steps, None),
        ("time", f"{int(t // 60):02d}:{t % 60:05.2f}  (simulated)", None),
    ]
    if info.s is not None:
        name = info.state_names[info.s - 1] if info.state_names else ""
        rows.append(("s", f"{state_label(info.s)}  {name}", None))
    if info.a is not None:
        name = info.action_names[info.a - 1] if info.action_names else ""
        rows.append(("a", f"{action_label(info.a)}  {name}", None))
    if info.sp is not None:
        name = info.state_names[info.sp - 1] if info.state_names else ""
        rows.append(("s'", f"{state_label(info.sp)}  {name}", None))
    if info.r is not None:
        color = COLORS["ok"] if info.r > 0 else COLORS["bad"] if info.r < 0 else None
        rows.append(("reward", f"{info.r:g}", color))
    if info.alpha is not None:
        rows.append(("alpha", f"{info.alpha:g}", None))
    if info.strategy is not None:
        rows.append(
            ("choice", info.strategy, COLORS["explore"] if info.strategy != "exploit" else None)
        )
    rows.append(("sensors", info.sensors, None))
    for label, value, color in rows:
        _text(surf, label, (x, y), COLORS["dim"], 19)
        _text(surf, value, (x + 70, y), color, 19)
        y += 20
    layout = None
    if info.q is not None:
        layout = _draw_q(surf, rect, info)
        y = layout.q_bottom + 10
    else:
        y = rect.y + 288
    _draw_rewards(
        surf,
        pygame.Rect(rect.x + 12, max(y, rect.bottom - 190), rect.w - 24, 110),
        info.reward_blocks,
    )
    return layout


def _draw_q(surf: pygame.Surface, rect: pygame.Rect, info: PanelInfo) -> PanelLayout:
    from .learning.policy import action_label, state_label

    q = np.asarray(info.q, dtype=float)
    n_s, n_a = q.shape
    lay = PanelLayout(rect, n_s, n_a)
    small = 15 if lay.cell_h < 16 else 17
    _text(surf, "Q(s, a)   greedy framed", (rect.x + 12, lay.q_top - 36), COLORS["dim"], 18)
    for a in range(1, n_a + 1):
        c = lay.cell(1, a)
        _text(surf, action_label(a), (c.centerx, lay.q_top - 3), COLORS["dim"], small, "midbottom")
    _text(surf, "expected", (lay.exp_x, lay.q_top - 3), COLORS["dim"], small, "bottomleft")
    scale = float(np.max(np.abs(q))) or 1.0
    for s in range(1, n_s + 1):
        c0 = lay.cell(s, 1)
        _text(surf, state_label(s), (rect.x + 12, c0.centery), COLORS["dim"], small, "midleft")
        for a in range(1, n_a + 1):
            pygame.draw.rect(surf, _heat(q[s - 1, a - 1] / scale), lay.cell(s, a))
        if info.policy is not None:
            g = int(info.policy[s - 1])
            pygame.draw.rect(surf, COLORS["greedy"], lay.cell(s, g), 3)
            if info.expected is not None:
                ok = info.expected[s - 1]
                color = COLORS["ok"] if g in ok else COLORS["bad"]
                text = "|".join(action_label(v) for v in sorted(ok))
                _text(surf, text, (lay.exp_x, c0.centery), color, small, "midleft")
        if info.s == s:
            pygame.draw.polygon(
                surf,
                COLORS["text"],
                [(c0.x - 3, c0.centery), (c0.x - 8, c0.y + 2), (c0.x - 8, c0.bottom - 2)],
            )
    _text(
        surf,
        f"blue {-scale:.3g} .. red {scale:.3g}",
        (rect.x + 12, lay.q_bottom + 2),
        COLORS["dim"],
        15,
    )
    lay.q_bottom += 14
    return lay


def _draw_rewards(surf: pygame.Surface, box: pygame.Rect, blocks: Sequence[float]) -> None:
    _text(surf, "reward per 100 steps", (box.x, box.y), COLORS["dim"], 18)
    plot = pygame.Rect(box.x, box.y + 18, box.w, box.h - 18)
    pygame.draw.rect(surf, (30, 32, 38), plot)
    pygame.draw.rect(surf, COLORS["dim"], plot, 1)
    if not blocks:
        return
    lo, hi = min(0.0, min(blocks)), max(1.0, max(blocks))
    n = len(blocks)

    def y_of(v: float) -> float:
        return plot.bottom - 3 - (v - lo) / (hi - lo) * (plot.h - 6)

    zero = y_of(0.0)
    pygame.draw.line(surf, COLORS["dim"], (plot.x, zero), (plot.right - 1, zero))
    w = plot.w / max(n, 10)
    pts = []
    for i, v in enumerate(blocks):
        pts += [(plot.x + i * w, y_of(v)), (plot.x + (i + 1) * w, y_of(v))]
    pygame.draw.lines(surf, COLORS["plot"], False, pts, 2)
    _text(surf, f"{hi:g}", (plot.x + 3, plot.y + 2), COLORS["dim"], 14)
    _text(surf, f"{blocks[-1]:g}", (plot.right - 3, plot.y + 2), COLORS["plot"], 16, "topright")


def _draw_help(surf: pygame.Surface, lines: Sequence[tuple[str, str]]) -> None:
    w, h = 520, 32 + 22 * len(lines)
    box = pygame.Rect(0, 0, w, h)
    box.center = surf.get_rect().center
    layer = pygame.Surface(box.size, pygame.SRCALPHA)
    layer.fill((10, 10, 14, 225))
    surf.blit(layer, box.topleft)
    pygame.draw.rect(surf, COLORS["dim"], box, 1)
    y = box.y + 14
    for key, what in lines:
        _text(surf, key, (box.x + 18, y), COLORS["greedy"], 20)
        _text(surf, what, (box.x + 170, y), COLORS["text"], 20)
        y += 22


def _speed_index(speed: float) -> int:
    """The index in SPEEDS nearest to a real-time factor (inf or <= 0: the fastest)."""
    if not math.isfinite(speed) or speed <= 0:
        return len(SPEEDS) - 1
    finite = [i for i, v in enumerate(SPEEDS) if math.isfinite(v)]
    return min(finite, key=lambda i: abs(math.log(SPEEDS[i]) - math.log(speed)))


def _no_events() -> list:
    return []


# ---------------------------------------------------------------------------- windows
def open_window(
    size: tuple[int, int] = WINDOW_SIZE, title: str = "nxtsim", advice: str | None = None
) -> pygame.Surface:
    """Open the pygame window; without a display raise DisplayError saying what to do instead.

    ``advice`` replaces the default suggestion (run headless, or record without a window).
    """
    message = advice or _NO_DISPLAY
    if (
        os.name == "posix"
        and not any(os.environ.get(v) for v in ("DISPLAY", "WAYLAND_DISPLAY", "SDL_VIDEODRIVER"))
        and not _is_macos()
    ):
        raise DisplayError(message)
    try:
        pygame.display.init()
        surface = pygame.display.set_mode(size)
    except pygame.error as exc:
        raise DisplayError(f"{message} (SDL says: {exc})") from None
    pygame.display.set_caption(title)
    pygame.font.init()
    return surface


def _is_macos() -> bool:
    import sys

    return sys.platform == "darwin"


_NO_DISPLAY = (
    "no display to open a window on: run headless with 'nxtsim run ...', or record the run "
    "without a window with '--record run.gif' (or .mp4/.png), or start an X server "
    "(e.g. xvfb-run nxtsim view ...)"
)


class Recorder:
    """Frames of a run to a file: ``.png`` keeps the last frame, ``.gif``/``.mp4`` the run.

    ``.gif`` and ``.mp4`` are written through imageio (``pip install nxtsim[record]``); ``.mp4``
    also needs imageio's ffmpeg backend (``pip install imageio-ffmpeg``). ``fps`` is the playback
    rate of the file; ``max_width`` scales the frames down (px).
    """

    def __init__(self, path: str | Path, fps: float = 10.0, max_width: int = 960):
        self.path = Path(path)
        self.kind = self.path.suffix.lower()
        self.fps = float(fps)
        self.max_width = int(max_width)
        self.frames = 0
        self._last: pygame.Surface | None = None
        self._writer = None
        if self.kind not in (".png", ".gif", ".mp4"):
            raise DisplayError(
                f"--record {path}: unknown file type {self.kind or '(none)'!r}; use .png (last "
                "frame), .gif or .mp4 (the whole run)"
            )
        if not self.path.parent.exists():
            raise DisplayError(f"--record {path}: the folder {self.path.parent} does not exist")
        if self.kind == ".png":
            return
        try:
            import imageio.v3 as iio
        except ImportError:
            raise DisplayError(
                f"--record {path}: recording a {self.kind} needs imageio: pip install 'nxtsim[record]' "
                "(or record the last frame as .png, which needs nothing more)"
            ) from None
        if self.kind == ".mp4":
            try:
                import imageio_ffmpeg  # noqa: F401
            except ImportError:
                raise DisplayError(
                    f"--record {path}: recording an .mp4 needs imageio's ffmpeg backend: "
                    "pip install imageio-ffmpeg (or record a .gif, which needs only "
                    "'nxtsim[record]')"
                ) from None
            self._writer = iio.imopen(self.path, "w", plugin="FFMPEG")
            self._writer_kwargs = {"fps": self.fps}
        else:
            self._writer = iio.imopen(self.path, "w", plugin="pillow", extension=".gif")
            self._writer_kwargs = {"duration": 1000.0 / self.fps, "loop": 0, "bits": 8}

    def add(self, surface: pygame.Surface) -> None:
        """Take one frame."""
        self.frames += 1
        if self.kind == ".png":
            self._last = surface.copy()
            return
        frame = surface
        if surface.get_width() > self.max_width:
            k = self.max_width / surface.get_width()
            frame = pygame.transform.smoothscale(
                surface, (self.max_width, int(surface.get_height() * k) // 2 * 2)
            )
        w, h = frame.get_size()
        arr = np.frombuffer(pygame.image.tobytes(frame, "RGB"), dtype=np.uint8).reshape(h, w, 3)
        if self.kind == ".mp4":
            self._writer.write(arr, **self._writer_kwargs)
        else:
            self._writer.write(arr, **self._writer_kwargs)

    def close(self, surface: pygame.Surface | None = None) -> Path:
        """Finish the file; ``surface`` is the last frame (taken if no frame was yet)."""
        if surface is not None and (self.kind == ".png" or self.frames == 0):
            self.add(surface)
        if self.kind == ".png":
            if self._last is not None:
                pygame.image.save(self._last, str(self.path))
        elif self._writer is not None:
            self._writer.close()
            self._writer = None
        return self.path


# ---------------------------------------------------------------------------- live viewing
_LIVE_HELP = [
    ("space", "pause / continue"),
    ("n  or  left", "single step (the brick's left button)"),
    ("e  or  enter", "exploit the current policy on/off (orange)"),
    ("s  or  right", "save and stop (the brick's right button)"),
    ("+ / -", "faster / slower"),
    ("1  /  0", "real time  /  as fast as it goes"),
    ("t", "trail on/off"),
    ("h  or  ?", "this help"),
    ("esc, close", "save and stop"),
]


def build_simulation(opts) -> Any:
    """The Simulation :func:`~nxtsim.learning.run.run_task` would build for ``opts``."""
    from .simulation import Simulation

    sim = Simulation(arena=opts.arena, seed=opts.seed, robot=opts.robot or None)
    if opts.battery_v is not None:
        sim.set_battery(opts.battery_v)
    if opts.start is not None:
        sim.place_robot(*opts.start)
    return sim


class LiveViewer:
    """Watches a run of ``run_task`` through its ``on_step`` hook and draws it on ``surface``.

    ``window`` True flips the display after each frame; False renders off-screen (recording, tests).
    ``events`` returns the pending pygame events (default ``pygame.event.get``), so tests feed it
    synthetic ones; ``clock`` is the wall clock in seconds. Rendering is skipped between frames
    (at most ``max_fps`` a second) and paced to the chosen real-time factor, never the other way
    round: at the top speed the learning runs at nearly its headless rate.
    """

    def __init__(
        self,
        sim,
        controller_cls: type,
        surface: pygame.Surface,
        *,
        speed: float = 10.0,
        window: bool = False,
        recorder: Recorder | None = None,
        record_every: int = 1,
        events: Callable[[], list] | None = None,
        clock: Callable[[], float] = time.perf_counter,
        sleep: Callable[[float], None] = time.sleep,
        max_fps: float = MAX_FPS,
        n_steps: int | None = None,
    ):
        pygame.font.init()
        self.sim = sim
        self.cls = controller_cls
        self.surface = surface
        self.window = window
        self.recorder = recorder
        self.record_every = max(1, int(record_every))
        self.events = events or (pygame.event.get if window else _no_events)
        self.clock, self.sleep = clock, sleep
        self.frame_period = 1.0 / max_fps
        self.n_steps = n_steps or getattr(controller_cls, "N_STEPS", None)
        self.speed_index = _speed_index(speed)
        self.paused = False
        self.step_once = False
        self.exploit = False
        self.stop_requested = False
        self.show_help = False
        self.show_trail = True
        self.frames = 0
        self.info: dict[str, Any] = {"step": 0}
        self.learner = None
        self._saved_exploration = None
        self.trail: deque[tuple[float, float]] = deque(maxlen=TRAIL_STEPS)
        self.reward_blocks: list[float] = []
        self._block = 0.0
        self._body = sim.world.body
        w, h = surface.get_size()
        self.arena_rect = pygame.Rect(0, 0, w - PANEL_WIDTH, h)
        self.panel_rect = pygame.Rect(w - PANEL_WIDTH, 0, PANEL_WIDTH, h)
        self.tf = Transform(sim.arena.bounds, self.arena_rect)
        self._background = pygame.Surface(surface.get_size())
        self._background.fill(COLORS["background"])
        draw_arena(self._background, sim.arena, self.tf)
        self.layout: PanelLayout | None = None
        self._next_frame = 0.0
        self._rt_reset()
        x, y = self._body.position
        self.trail.append((x, y))

    # -------------------------------------------------------------- state
    @property
    def speed(self) -> float:
        """The real-time factor now (math.inf: as fast as it goes)."""
        return SPEEDS[self.speed_index]

    def _rt_reset(self) -> None:
        self._rt_wall = self.clock()
        self._rt_sim_ms = self.sim.time_ms

    def set_exploit(self, on: bool) -> None:
        """Exploit the current policy (no exploration) or go back to the task's strategy."""
        self.exploit = bool(on)
        learner = self.learner
        if learner is None:
            return
        from .learning.qlearning import Greedy

        if on and self._saved_exploration is None:
            self._saved_exploration = learner.exploration
            learner.exploration = Greedy()
        elif not on and self._saved_exploration is not None:
            learner.exploration = self._saved_exploration
            self._saved_exploration = None

    def handle_event(self, event) -> None:
        """React to one pygame event (keys, window close, clicks on the brick's buttons)."""
        if event.type == pygame.QUIT:
            self.stop_requested = True
        elif event.type == pygame.KEYDOWN:
            key, uni = event.key, getattr(event, "unicode", "")
            if self.show_help and key not in (pygame.K_h, pygame.K_F1) and uni != "?":
                self.show_help = False
                if key == pygame.K_ESCAPE:
                    return
            if key == pygame.K_SPACE:
                self.paused = not self.paused
                self._rt_reset()
            elif key in (pygame.K_n, pygame.K_LEFT):
                self.paused = True
                self.step_once = True
            elif key in (pygame.K_e, pygame.K_RETURN, pygame.K_KP_ENTER):
                self.set_exploit(not self.exploit)
            elif key in (pygame.K_s, pygame.K_q, pygame.K_RIGHT, pygame.K_ESCAPE):
                self.stop_requested = True
            elif uni == "+" or key in (
                pygame.K_PLUS,
                pygame.K_EQUALS,
                pygame.K_KP_PLUS,
                pygame.K_UP,
            ):
                self.speed_index = min(self.speed_index + 1, len(SPEEDS) - 1)
                self._rt_reset()
            elif uni == "-" or key in (pygame.K_MINUS, pygame.K_KP_MINUS, pygame.K_DOWN):
                self.speed_index = max(self.speed_index - 1, 0)
                self._rt_reset()
            elif key == pygame.K_1:
                self.speed_index = 0
                self._rt_reset()
            elif key == pygame.K_0:
                self.speed_index = len(SPEEDS) - 1
            elif key == pygame.K_t:
                self.show_trail = not self.show_trail
            elif key in (pygame.K_h, pygame.K_F1) or uni == "?":
                self.show_help = not self.show_help

    def pump(self) -> None:
        """Handle every pending event."""
        for event in self.events():
            self.handle_event(event)

    # -------------------------------------------------------------- the run's hook
    def on_step(self, info: dict) -> None:
        """``run_task``'s ``on_step``: take the step in, draw when a frame is due, obey the keys."""
        from .learning.run import _Stop

        self.info = info
        learner = info.get("learner")
        if learner is not None and learner is not self.learner:
            self.learner = learner
            if self.exploit:
                self.set_exploit(True)
        r = info.get("r")
        if r is not None:
            self._block += r
            if info["step"] % 100 == 0:
                self.reward_blocks.append(self._block)
                self._block = 0.0
        x, y = self._body.position
        self.trail.append((x, y))
        if self.recorder is not None and info["step"] % self.record_every == 0:
            self.render()
            self.recorder.add(self.surface)
        now = self.clock()
        speed = self.speed
        if now >= self._next_frame:
            self._frame(now)
        if math.isfinite(speed):  # pace to the real-time factor, drawing while waiting
            target = self._rt_wall + (self.sim.time_ms - self._rt_sim_ms) / 1000.0 / speed
            while not self.stop_requested and not self.paused:
                now = self.clock()
                if now >= target or not math.isfinite(self.speed):
                    break
                self.sleep(min(target - now, self.frame_period))
                if self.clock() >= self._next_frame:
                    self._frame(self.clock())
                if self.speed != speed:
                    break
        if self.step_once:
            self.step_once = False
            self._frame(self.clock())
        while self.paused and not self.step_once and not self.stop_requested:
            self.sleep(self.frame_period)
            self._frame(self.clock())
            if not self.window and not self._has_scripted_events():
                break  # off-screen with nothing left to tell it to continue
        if self.stop_requested:
            self._frame(self.clock())
            raise _Stop("save and stop")

    def _has_scripted_events(self) -> bool:
        return self.events is not _no_events

    def _frame(self, now: float) -> None:
        self.pump()
        self.render()
        if self.window:
            pygame.display.flip()
        self.frames += 1
        self._next_frame = now + self.frame_period

    # -------------------------------------------------------------- drawing
    def panel_info(self) -> PanelInfo:
        """The panel's contents now."""
        cls, info, sim = self.cls, self.info, self.sim
        left, right = sim.world.bumpers()
        sonar = sim.world.sonar
        reading = f"{sonar.held} cm" if sonar.last_sample_ms is not None else "-"
        status: list[tuple[str, tuple[int, int, int]]] = []
        speed = self.speed
        status.append(
            ("max speed" if not math.isfinite(speed) else f"{speed:g}x real time", COLORS["dim"])
        )
        if self.paused:
            status.append(("PAUSED", COLORS["greedy"]))
        if self.exploit:
            status.append(("EXPLOIT", COLORS["explore"]))
        learner = info.get("learner") or self.learner
        return PanelInfo(
            title=f"{cls.NAME or cls.__name__}  in  {sim.arena.name}",
            step=info.get("step", 0),
            n_steps=self.n_steps,
            time_ms=sim.time_ms,
            s=info.get("s"),
            a=info.get("a"),
            sp=info.get("sp"),
            r=info.get("r"),
            alpha=info.get("alpha"),
            strategy=info.get("strategy"),
            q=learner.q if learner is not None else None,
            policy=[int(v) for v in learner.policy] if learner is not None else None,
            expected=getattr(cls, "EXPECTED_POLICY", None),
            state_names=getattr(cls, "STATE_NAMES", ()),
            action_names=getattr(cls, "ACTION_NAMES", ()),
            reward_blocks=self.reward_blocks,
            sensors=f"bumper L {left} R {right}   sonar {reading}",
            status=status,
        )

    def render(self) -> pygame.Surface:
        """Draw the whole view on ``self.surface`` and return it."""
        surf = self.surface
        surf.blit(self._background, (0, 0))
        surf.set_clip(self.arena_rect)
        if self.show_trail:
            draw_trail(surf, self.tf, self.trail)
        draw_robot(
            surf,
            self.tf,
            self.sim.spec,
            RobotState.from_sim(self.sim),
            self.sim.world.bumper_points,
        )
        surf.set_clip(None)
        self.layout = draw_panel(surf, self.panel_rect, self.panel_info())
        _text(
            surf,
            "h: help",
            (self.panel_rect.x + 12, self.panel_rect.bottom - 26),
            COLORS["dim"],
            18,
        )
        _draw_buttons(
            surf, pygame.Rect(self.panel_rect.x + 90, self.panel_rect.bottom - 62, 300, 50)
        )
        if self.show_help:
            _draw_help(surf, _LIVE_HELP)
        return surf

    def hold(self) -> None:
        """After the run: keep showing the last frame until the window is closed or Esc/q."""
        if not self.window:
            return
        while True:
            for event in self.events():
                if event.type == pygame.QUIT or (
                    event.type == pygame.KEYDOWN and event.key in (pygame.K_ESCAPE, pygame.K_q)
                ):
                    return
                if event.type == pygame.KEYDOWN and event.key in (pygame.K_h, pygame.K_t):
                    self.handle_event(event)
            self.render()
            _text(
                self.surface,
                "run finished: esc to close",
                (self.arena_rect.x + 10, 8),
                COLORS["greedy"],
                22,
            )
            pygame.display.flip()
            self.sleep(0.05)


def _draw_buttons(surf: pygame.Surface, box: pygame.Rect) -> None:
    """The brick's three buttons as a legend: left = step, orange = exploit, right = save+stop."""
    y = box.y + 16
    x = box.x
    pygame.draw.polygon(surf, COLORS["dim"], [(x, y), (x + 14, y - 9), (x + 14, y + 9)])
    _text(surf, "n step", (x + 18, y), COLORS["dim"], 17, "midleft")
    x += 88
    pygame.draw.rect(surf, COLORS["explore"], (x, y - 9, 18, 18), border_radius=3)
    _text(surf, "e exploit", (x + 22, y), COLORS["dim"], 17, "midleft")
    x += 104
    pygame.draw.polygon(surf, COLORS["dim"], [(x + 14, y), (x, y - 9), (x, y + 9)])
    _text(surf, "s save+stop", (x + 18, y), COLORS["dim"], 17, "midleft")


def view_run(
    opts,
    *,
    speed: float = 10.0,
    record: str | Path | None = None,
    record_every: int | None = None,
    window: bool | None = None,
    size: tuple[int, int] = WINDOW_SIZE,
    hold: bool = True,
    plots: bool = True,
    resume: str | Path | None = None,
):
    """Run ``opts`` as ``nxtsim run`` does, watched; returns ``(RunResult, LiveViewer)``.

    ``window`` None opens a window unless only recording was asked for without a display; with
    ``window=False`` everything is drawn off-screen (``record`` then keeps the pictures).
    """
    from .learning.controller import load_controller
    from .learning.run import resume_options, run_task

    if resume is not None:
        opts = resume_options(resume)
    if opts.brick != "sim":
        raise RunError(
            "nxtsim view draws the simulation: --brick must be sim; watch a real brick's run "
            "afterwards with nxtsim replay RUN_DIR"
        )
    cls = load_controller(opts.controller)
    recorder = Recorder(record) if record else None
    if window is None:
        window = not (recorder is not None and not _display_available())
    if not window:
        speed = math.inf  # nobody is watching: no pacing
    pygame.font.init()
    surface = open_window(size, f"nxtsim view: {cls.NAME}") if window else pygame.Surface(size)
    n_steps = opts.steps if opts.steps is not None else cls.N_STEPS
    if record_every is None:
        record_every = (
            max(1, n_steps // 300) if recorder is not None and recorder.kind != ".png" else n_steps
        )
    sim = build_simulation(opts)
    viewer = LiveViewer(
        sim,
        cls,
        surface,
        speed=speed,
        window=window,
        recorder=recorder,
        record_every=record_every,
        n_steps=n_steps,
    )
    try:
        result = run_task(
            None if resume is not None else opts,
            resume=resume,
            sim=sim,
            on_step=viewer.on_step,
            plots=plots,
        )
        viewer.render()
        if recorder is not None:
            recorder.close(viewer.surface)
        if hold and result.status == "complete":
            viewer.hold()
    finally:
        if window:
            pygame.display.quit()
    return result, viewer


def _display_available() -> bool:
    if os.name != "posix" or _is_macos():
        return True
    return any(os.environ.get(v) for v in ("DISPLAY", "WAYLAND_DISPLAY", "SDL_VIDEODRIVER"))


# ---------------------------------------------------------------------------- replay
@dataclass
class RunLog:
    """A run folder read back: the arena, the controller class and one dict per logged step."""

    path: Path
    arena: Arena
    spec: RobotSpec
    controller_cls: type | None
    rows: list[dict[str, Any]]
    q: list[np.ndarray] | None = None  # Q after each step, rebuilt from the log (None: unknown)
    title: str = ""
    bumper_points: list[tuple[float, float]] = field(default_factory=list)

    @classmethod
    def load(cls, run_dir: str | Path, arena: str | Path | None = None) -> RunLog:
        """Read ``run_dir``'s ``steps.csv`` (and ``run.json``/``summary.json`` when present)."""
        run_dir = Path(run_dir)
        csv_path = run_dir / "steps.csv"
        if not csv_path.exists():
            raise RunError(
                f"{run_dir}: not a run folder (no steps.csv): give the folder a run wrote"
            )
        meta: dict[str, Any] = {}
        for name in ("run.json", "summary.json"):
            p = run_dir / name
            if p.exists():
                try:
                    meta = {**json.loads(p.read_text(encoding="utf-8")), **meta}
                except (OSError, json.JSONDecodeError) as exc:
                    raise RunError(f"{p}: cannot read: {exc}") from None
        arena_ref = arena or meta.get("arena") or "A"
        try:
            the_arena = Arena.load(arena_ref)
        except NxtsimError as exc:
            raise RunError(
                f"{run_dir}: the run's arena cannot be loaded ({exc}); give it with --arena"
            ) from None
        robot = meta.get("robot") or {}
        spec = RobotSpec.from_dict({**the_arena.robot, **robot}, source=f"{run_dir} robot")
        controller_cls = None
        ctrl = meta.get("controller")
        if ctrl:
            from .learning.controller import load_controller

            try:
                controller_cls = load_controller(ctrl)
            except NxtsimError:
                controller_cls = None
        rows = _read_rows(csv_path)
        if not rows:
            raise RunError(f"{csv_path}: the log has no steps")
        if rows[0]["x"] is None:
            raise RunError(
                f"{csv_path}: the log holds no poses (a run on a real brick): nothing to draw"
            )
        from .simulation import Simulation

        points = Simulation(the_arena, robot=spec).world.bumper_points
        log = cls(
            run_dir,
            the_arena,
            spec,
            controller_cls,
            rows,
            title=f"replay {run_dir.name}",
            bumper_points=[tuple(p) for p in points],
        )
        log.q = _rebuild_q(log, meta)
        return log

    def __len__(self) -> int:
        return len(self.rows)


def _num(v: str) -> float | None:
    try:
        return float(v)
    except (TypeError, ValueError):
        return None


def _read_rows(path: Path) -> list[dict[str, Any]]:
    rows = []
    with open(path, encoding="utf-8", newline="") as f:
        for raw in csv.DictReader(f):
            row: dict[str, Any] = dict(raw)
            row["step"] = int(raw["step"])
            row["time_ms"] = _num(raw.get("time_ms")) or 0.0
            row["x"], row["y"], row["h"] = (
                _num(raw.get(k)) for k in ("x_cm", "y_cm", "heading_deg")
            )
            for k in ("s", "a", "sp"):
                v = raw.get(k)
                row[k + "_i"] = int(v[1:]) if v else None
            row["r"] = _num(raw.get("reward"))
            row["alpha_v"] = _num(raw.get("alpha"))
            pol = raw.get("policy")
            row["policy_i"] = [int(t[1:]) for t in pol.split()] if pol else None
            rows.append(row)
    return rows


def _rebuild_q(log: RunLog, meta: dict) -> list[np.ndarray] | None:
    """Q after every step, by feeding the logged (s, a, r, s') to a fresh learner of the run."""
    cls = log.controller_cls
    from .learning.controller import QLearningController

    if cls is None or not issubclass(cls, QLearningController) or log.rows[0]["s_i"] is None:
        return None
    from .learning.run import RunOptions, make_learner

    known = set(RunOptions.__dataclass_fields__)
    opts = RunOptions(**{k: v for k, v in meta.items() if k in known and k not in ("start",)})
    if opts.exploit:
        return None
    try:
        learner = make_learner(cls, opts, np.random.default_rng(0))
    except NxtsimError:
        return None
    out = []
    rows = log.rows
    sarsa = opts.algorithm == "sarsa"
    for i, row in enumerate(rows):
        a_next = rows[i + 1]["a_i"] if sarsa and i + 1 < len(rows) else None
        if sarsa and a_next is None:
            a_next = row["a_i"]
        learner.update(row["s_i"], row["a_i"], row["r"], row["sp_i"], a_next)
        out.append(learner.q)
    return out


_REPLAY_HELP = [
    ("space", "pause / play"),
    ("left / right", "one step back / forward"),
    ("pgup / pgdn", "100 steps back / forward"),
    ("home / end", "first / last step"),
    ("+ / -", "faster / slower"),
    ("click, drag", "scrub along the bar under the arena"),
    ("t", "trail on/off"),
    ("h  or  ?", "this help"),
    ("esc, q, close", "quit"),
]

SCRUB_HEIGHT = 34  # px, the scrub bar under the arena in replay


class ReplayViewer:
    """Plays a :class:`RunLog` back on ``surface``: ``index`` is the row shown (0-based)."""

    def __init__(self, log: RunLog, surface: pygame.Surface, speed: float = 10.0):
        pygame.font.init()
        self.log = log
        self.surface = surface
        self.index = 0
        self.playing = True
        self.quit = False
        self.show_help = False
        self.show_trail = True
        self.speed_index = min(_speed_index(speed), len(SPEEDS) - 2)
        self._pos = 0.0  # fractional row
        self._dragging = False
        w, h = surface.get_size()
        self.arena_rect = pygame.Rect(0, 0, w - PANEL_WIDTH, h - SCRUB_HEIGHT)
        self.panel_rect = pygame.Rect(w - PANEL_WIDTH, 0, PANEL_WIDTH, h)
        self.scrub_rect = pygame.Rect(
            14, h - SCRUB_HEIGHT + 8, w - PANEL_WIDTH - 28, SCRUB_HEIGHT - 16
        )
        self.tf = Transform(log.arena.bounds, self.arena_rect)
        self._background = pygame.Surface(surface.get_size())
        self._background.fill(COLORS["background"])
        draw_arena(self._background, log.arena, self.tf)
        self._blocks = _reward_blocks([r["r"] for r in log.rows])
        self.layout: PanelLayout | None = None

    @property
    def speed(self) -> float:
        """Playback rate as a real-time factor (the fastest setting plays 400 steps a second)."""
        s = SPEEDS[self.speed_index]
        return s if math.isfinite(s) else 100.0

    def seek(self, index: int) -> None:
        """Show row ``index`` (clamped)."""
        self.index = max(0, min(len(self.log) - 1, int(index)))
        self._pos = float(self.index)

    def advance(self, dt_s: float) -> None:
        """Move on by ``dt_s`` seconds of wall time at the playback speed (when playing)."""
        if not self.playing or len(self.log) < 2:
            return
        step_ms = max(
            1.0, (self.log.rows[-1]["time_ms"] - self.log.rows[0]["time_ms"]) / (len(self.log) - 1)
        )
        self._pos += dt_s * self.speed * 1000.0 / step_ms
        if self._pos >= len(self.log) - 1:
            self._pos = len(self.log) - 1
            self.playing = False
        self.index = int(self._pos)

    def _scrub_to(self, x: float) -> None:
        r = self.scrub_rect
        k = (x - r.x) / max(r.w, 1)
        self.seek(round(max(0.0, min(1.0, k)) * (len(self.log) - 1)))

    def handle_event(self, event) -> None:
        """React to one pygame event."""
        if event.type == pygame.QUIT:
            self.quit = True
        elif event.type == pygame.KEYDOWN:
            key, uni = event.key, getattr(event, "unicode", "")
            if self.show_help and key not in (pygame.K_h, pygame.K_F1) and uni != "?":
                self.show_help = False
                if key == pygame.K_ESCAPE:
                    return
            if key == pygame.K_SPACE:
                if not self.playing and self.index >= len(self.log) - 1:
                    self.seek(0)
                self.playing = not self.playing
            elif key == pygame.K_RIGHT:
                self.playing = False
                self.seek(self.index + 1)
            elif key == pygame.K_LEFT:
                self.playing = False
                self.seek(self.index - 1)
            elif key == pygame.K_PAGEDOWN:
                self.seek(self.index + 100)
            elif key == pygame.K_PAGEUP:
                self.seek(self.index - 100)
            elif key == pygame.K_HOME:
                self.seek(0)
            elif key == pygame.K_END:
                self.seek(len(self.log) - 1)
            elif uni == "+" or key in (
                pygame.K_PLUS,
                pygame.K_EQUALS,
                pygame.K_KP_PLUS,
                pygame.K_UP,
            ):
                self.speed_index = min(self.speed_index + 1, len(SPEEDS) - 1)
            elif uni == "-" or key in (pygame.K_MINUS, pygame.K_KP_MINUS, pygame.K_DOWN):
                self.speed_index = max(self.speed_index - 1, 0)
            elif key == pygame.K_t:
                self.show_trail = not self.show_trail
            elif key in (pygame.K_h, pygame.K_F1) or uni == "?":
                self.show_help = not self.show_help
            elif key in (pygame.K_ESCAPE, pygame.K_q):
                self.quit = True
        elif event.type == pygame.MOUSEBUTTONDOWN and event.button == 1:
            if self.scrub_rect.inflate(0, 12).collidepoint(event.pos):
                self._dragging = True
                self.playing = False
                self._scrub_to(event.pos[0])
        elif event.type == pygame.MOUSEMOTION and self._dragging:
            self._scrub_to(event.pos[0])
        elif event.type == pygame.MOUSEBUTTONUP and event.button == 1:
            self._dragging = False

    def robot_state(self, index: int | None = None) -> RobotState:
        """The robot as logged at row ``index`` (default: the one shown)."""
        row = self.log.rows[self.index if index is None else index]
        spec = self.log.spec
        sensors = [row.get(f"sensor_S{i}") for i in range(1, 5)]

        def sensor(port: int) -> int | None:
            v = sensors[port] if 0 <= port < 4 else None
            return int(v) if v not in (None, "") else None

        return RobotState(
            row["x"],
            row["y"],
            row["h"],
            sensor(spec.left_bumper) or 0,
            sensor(spec.right_bumper) or 0,
            sensor(spec.ultrasonic),
        )

    def panel_info(self) -> PanelInfo:
        """The panel's contents at the row shown."""
        log, i = self.log, self.index
        row = log.rows[i]
        cls = log.controller_cls
        st = self.robot_state()
        status = [
            (
                "PLAYING" if self.playing else "PAUSED",
                COLORS["greedy"] if not self.playing else COLORS["dim"],
            ),
            (f"{self.speed:g}x", COLORS["dim"]),
        ]
        policy = row["policy_i"]
        q = log.q[i] if log.q is not None else None
        if q is None and policy is not None and cls is not None:
            q = None
        return PanelInfo(
            title=log.title,
            step=row["step"],
            n_steps=log.rows[-1]["step"],
            time_ms=row["time_ms"],
            s=row["s_i"],
            a=row["a_i"],
            sp=row["sp_i"],
            r=row["r"],
            alpha=row["alpha_v"],
            strategy=row.get("strategy") or None,
            q=q if q is not None else (_policy_matrix(policy, cls) if policy else None),
            policy=policy,
            expected=getattr(cls, "EXPECTED_POLICY", None) if cls is not None else None,
            state_names=getattr(cls, "STATE_NAMES", ()) if cls is not None else (),
            action_names=getattr(cls, "ACTION_NAMES", ()) if cls is not None else (),
            reward_blocks=self._blocks[: (i + 1) // 100],
            sensors=f"bumper L {st.left} R {st.right}   sonar {f'{st.sonar_cm} cm' if st.sonar_cm is not None else '-'}",
            status=status,
        )

    def render(self) -> pygame.Surface:
        """Draw the row shown on ``self.surface`` and return it."""
        surf = self.surface
        surf.blit(self._background, (0, 0))
        surf.set_clip(self.arena_rect)
        rows = self.log.rows
        if self.show_trail:
            lo = max(0, self.index - TRAIL_STEPS)
            draw_trail(surf, self.tf, [(r["x"], r["y"]) for r in rows[lo : self.index + 1]])
        draw_robot(surf, self.tf, self.log.spec, self.robot_state(), self.log.bumper_points)
        surf.set_clip(None)
        self.layout = draw_panel(surf, self.panel_rect, self.panel_info())
        _text(
            surf,
            "h: help",
            (self.panel_rect.x + 12, self.panel_rect.bottom - 26),
            COLORS["dim"],
            18,
        )
        r = self.scrub_rect
        pygame.draw.rect(surf, COLORS["panel"], r, border_radius=4)
        k = self.index / max(len(rows) - 1, 1)
        pygame.draw.rect(surf, COLORS["plot"], (r.x, r.y, int(r.w * k), r.h), border_radius=4)
        pygame.draw.circle(surf, COLORS["text"], (r.x + int(r.w * k), r.centery), r.h // 2 + 2)
        if self.show_help:
            _draw_help(surf, _REPLAY_HELP)
        return surf

    def run(
        self, window: bool = True, recorder: Recorder | None = None, record_every: int = 1
    ) -> None:
        """Play in the window until quit; off-screen (``window`` False) render each row once."""
        if not window:
            for i in range(len(self.log)):
                self.seek(i)
                if recorder is not None and (i % record_every == 0 or i == len(self.log) - 1):
                    recorder.add(self.render())
            self.render()
            return
        last = time.perf_counter()
        while not self.quit:
            for event in pygame.event.get():
                self.handle_event(event)
            now = time.perf_counter()
            self.advance(now - last)
            last = now
            self.render()
            if recorder is not None:
                recorder.add(self.surface)
            pygame.display.flip()
            time.sleep(1.0 / MAX_FPS)


def _reward_blocks(rewards: Sequence[float | None]) -> list[float]:
    blocks, acc = [], 0.0
    for i, r in enumerate(rewards, start=1):
        acc += r or 0.0
        if i % 100 == 0:
            blocks.append(acc)
            acc = 0.0
    return blocks


def _policy_matrix(policy: Sequence[int], cls) -> np.ndarray:
    n_a = getattr(cls, "N_ACTIONS", 0) or max(policy)
    m = np.zeros((len(policy), n_a))
    for s, a in enumerate(policy):
        m[s, a - 1] = 1.0
    return m


def replay_run(
    run_dir: str | Path,
    *,
    speed: float = 10.0,
    record: str | Path | None = None,
    window: bool | None = None,
    size: tuple[int, int] = WINDOW_SIZE,
    arena: str | Path | None = None,
) -> ReplayViewer:
    """``nxtsim replay``: play a run folder back in a window (or off-screen into ``record``)."""
    log = RunLog.load(run_dir, arena=arena)
    recorder = Recorder(record) if record else None
    if window is None:
        window = not (recorder is not None and not _display_available())
    pygame.font.init()
    surface = open_window(size, f"nxtsim replay: {log.path}") if window else pygame.Surface(size)
    viewer = ReplayViewer(log, surface, speed=speed)
    every = (
        max(1, len(log) // 300) if recorder is not None and recorder.kind != ".png" else len(log)
    )
    try:
        viewer.run(window=window, recorder=recorder if not window else None, record_every=every)
        if recorder is not None:
            if window:  # a window plays interactively: record the whole log off-screen after
                off = ReplayViewer(log, pygame.Surface(size), speed=speed)
                off.run(window=False, recorder=recorder, record_every=every)
                recorder.close(off.surface)
            else:
                recorder.close(viewer.surface)
    finally:
        if window:
            pygame.display.quit()
    return viewer
