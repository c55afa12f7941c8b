"""Drawing nxtsim's world with pygame: the arena to scale, the robot and its sensors, the panel.

Functions that know nothing of windows — :func:`draw_arena`, :func:`draw_robot`,
:func:`draw_trail`, :func:`draw_panel` — drawing onto any Surface, on-screen or off-screen, and
:func:`render_frame` for a single picture of a Simulation (Gymnasium's ``rgb_array``). The live
viewer (:mod:`nxtsim.ui.viewer`), the replay (:mod:`nxtsim.ui.replay`) and the editor
(:mod:`nxtsim.ui.editor`) all draw with them.

Units: the world is in cm (y up, angles CCW in degrees), the screen in pixels (y down).
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np

os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
import pygame  # noqa: E402

from nxtsim.arena.floor import FloorMarking
from nxtsim.arena.geometry import ray_distance
from nxtsim.arena.model import Arena
from nxtsim.robot.spec import RobotSpec
from nxtsim.sim.devices import US_NO_ECHO, device_marks
from nxtsim.ui.panel import PanelInfo, PanelLayout, draw_panel
from nxtsim.ui.style import (
    COLORS,
    MARGIN,
    MAX_FPS,
    PANEL_WIDTH,
    SPEEDS,
    TRAIL_STEPS,
    WINDOW_SIZE,
    draw_help,
    draw_text,
)

__all__ = [
    "render_frame",
    "Transform",
    "RobotState",
    "PanelInfo",
    "PanelLayout",
    "draw_arena",
    "draw_robot",
    "draw_trail",
    "draw_markings",
    "draw_text",
    "draw_help",
    "marking_color",
    "draw_panel",
    "bumper_polylines",
    "SPEEDS",
    "WINDOW_SIZE",
    "PANEL_WIDTH",
    "MAX_FPS",
    "TRAIL_STEPS",
    "COLORS",
]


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
    (:attr:`nxtsim.sim.world.World.bumper_points`). The bar is one piece; a press left of the middle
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
        held = sonar.held if sonar is not None and sonar.last_sample_ms is not None else None
        return cls(x, y, h, left, right, held)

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
    draw_robot(
        surf, tf, sim.spec, RobotState.from_sim(sim), sim.world.bumper_points, arena=sim.arena
    )
    return np.transpose(pygame.surfarray.array3d(surf), (1, 0, 2)).copy()


def _grid(lo: float, hi: float, step: float) -> list[float]:
    """The multiples of ``step`` from just below ``lo`` up to ``hi`` (cm): grid line positions."""
    first = math.floor(lo / step)
    return [k * step for k in range(first, math.floor(hi / step + 1e-9) + 1)]


def draw_arena(
    surf: pygame.Surface, arena: Arena, tf: Transform, grid_cm: float = 10.0
) -> pygame.Rect:
    """The enclosure, its free walls and obstacles, to scale, with a ``grid_cm`` grid and a 10 cm bar."""
    rect = tf.rect
    floor = pygame.Surface(rect.size)
    floor.fill(COLORS["floor"])
    x0, y0, x1, y1 = arena.bounds
    if grid_cm > 0 and tf.px(grid_cm) >= 4:
        lines = [((g, y0), (g, y1)) for g in _grid(x0, x1, grid_cm)]
        lines += [((x0, g), (x1, g)) for g in _grid(y0, y1, grid_cm)]
        for p, q in lines:
            a, b = tf.to_screen(p), tf.to_screen(q)
            pygame.draw.line(
                floor,
                COLORS["grid"],
                (a[0] - rect.x, a[1] - rect.y),
                (b[0] - rect.x, b[1] - rect.y),
            )
    draw_markings(floor, arena.floor, tf, (rect.x, rect.y))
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
    draw_text(surf, "10 cm", (bx + bar + 5, by + 2), COLORS["dim"], 16, "bottomleft")
    return rect


def marking_color(reflectance: float) -> tuple[int, int, int]:
    """The colour a floor marking of ``reflectance`` (0 black tape .. 1 white) is drawn in."""
    k = max(0.0, min(1.0, reflectance))
    dark = COLORS["tape"]
    return tuple(int(round(c + (255 - c) * k)) for c in dark)  # type: ignore[return-value]


def draw_markings(
    surf: pygame.Surface,
    markings: Sequence[FloorMarking],
    tf: Transform,
    offset: tuple[int, int] = (0, 0),
) -> None:
    """The floor markings to scale, in order: areas filled, tape as lines ``width_cm`` wide.

    ``offset`` is the screen position of ``surf``'s top-left corner (for a surface that holds
    only the arena's rectangle).
    """
    ox, oy = offset
    for m in markings:
        pts = [(x - ox, y - oy) for x, y in map(tf.to_screen, m.points)]
        color = marking_color(m.reflectance)
        if not m.is_line:
            pygame.draw.polygon(surf, color, pts)
            continue
        width = max(1, int(round(tf.px(m.width_cm))))
        pygame.draw.lines(surf, color, False, pts, width)
        for q in pts:  # round joins: pygame leaves gaps at the corners of wide lines
            pygame.draw.circle(surf, color, q, max(0.5, (width - 1) / 2))


def draw_robot(
    surf: pygame.Surface,
    tf: Transform,
    spec: RobotSpec,
    state: RobotState,
    bumper_points: Sequence[Sequence[float]],
    show_sonar: bool = True,
    arena: Arena | None = None,
) -> None:
    """The robot to scale: sonar cone with its reading, chassis, wheels, caster, bumper plates.

    ``bumper_points`` is the world's bar-and-wings outline (body frame). A bumper plate is drawn
    in ``COLORS["bumper_lit"]`` exactly when its switch reads 1. With ``arena`` the sonar cone
    stops at the first wall, obstacle or enclosure edge along each of its rays.
    """
    pose = state.pose

    def poly(points: Iterable[Sequence[float]]) -> list[tuple[float, float]]:
        return [tf.to_screen(_body_to_world(pose, p)) for p in points]

    if show_sonar and state.sonar_cm is not None:
        _draw_sonar(surf, tf, spec, state, arena)

    def fill(parts: Iterable[tuple[str, Sequence[Sequence[float]]]]) -> None:
        for color, polygon in parts:
            if polygon:
                pygame.draw.polygon(surf, COLORS[color], poly(polygon))

    body = _body_polygons(spec)
    fill(body[:3])  # the arm, the chassis, the brick
    fill((m.color, m.polygon) for m in device_marks(spec))  # each sensor says how it looks
    fill(body[3:5])  # the two wheels
    cx = tf.to_screen(_body_to_world(pose, (spec.caster_x_cm, 0.0)))
    pygame.draw.circle(surf, COLORS["caster"], cx, max(2.0, tf.px(1.2)))
    fill(body[5:])  # the heading mark
    width = max(3, int(round(tf.px(0.9))))
    left, right = bumper_polylines(bumper_points)
    for points, pressed in ((left, state.left), (right, state.right)):
        color = COLORS["bumper_lit"] if pressed else COLORS["bumper_off"]
        pygame.draw.lines(surf, color, False, poly(points), width)
        for p in poly(points):
            pygame.draw.circle(surf, color, p, width / 2)


def _body_polygons(spec: RobotSpec) -> list[tuple[str, list[tuple[float, float]]]]:
    """The robot's drawn parts in its body frame (cm), in drawing order, each with its colour
    name: the front arm carrying the bumper bar, the chassis, the NXT brick on top (when the
    chassis is long enough to show it), the left and right wheels, the heading mark."""
    hw = spec.chassis_half_width_cm
    tyre = min(2.6, hw * 0.4)  # cm, tyre width
    body_hw = max(spec.track_cm / 2 - tyre / 2 - 0.3, 1.0)
    back, front = spec.chassis_back_cm, spec.chassis_front_cm
    bar_x = spec.bumper_x_cm
    parts = [
        ("bumper_off", [(front, -1.2), (bar_x, -1.2), (bar_x, 1.2), (front, 1.2)]),
        ("chassis", [(back, -body_hw), (front, -body_hw), (front, body_hw), (back, body_hw)]),
    ]
    bb, bf = back + 3.0, min(0.0, front - 3.0)  # the brick, over the axle and the caster end
    brick = [(bb, -body_hw + 1), (bf, -body_hw + 1), (bf, body_hw - 1), (bb, body_hw - 1)]
    parts.append(("brick", brick if bf > bb + 2 else []))
    r = spec.wheel_diameter_cm / 2
    for yc in (spec.track_cm / 2, -spec.track_cm / 2):
        parts.append(
            (
                "wheel",
                [(-r, yc - tyre / 2), (r, yc - tyre / 2), (r, yc + tyre / 2), (-r, yc + tyre / 2)],
            )
        )
    tip = front - 0.5  # a small triangle on the chassis' front
    parts.append(("brick", [(tip, 0.0), (tip - 2.5, 1.5), (tip - 2.5, -1.5)]))
    return parts


SONAR_RAYS = 25  # rays the drawn cone is cast with (its outline's resolution)


def _draw_sonar(
    surf: pygame.Surface, tf: Transform, spec: RobotSpec, state: RobotState, arena: Arena | None
) -> None:
    pose = state.pose
    no_echo = state.sonar_cm is None or state.sonar_cm >= US_NO_ECHO
    reach = spec.sonar_range_cm if no_echo else float(state.sonar_cm)
    reach = min(reach, 400.0)
    half = spec.sonar_cone_deg / 2
    origin = (spec.sonar_x_cm, spec.sonar_y_cm)
    start = _body_to_world(pose, origin)
    edges = arena.edges() if arena is not None else []
    arc = []
    for a in np.linspace(-half, half, SONAR_RAYS):
        world_deg = pose[2] + float(a)
        r = min(reach, ray_distance(start, world_deg, edges))
        arc.append(
            (origin[0] + r * math.cos(math.radians(a)), origin[1] + r * math.sin(math.radians(a)))
        )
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
        draw_text(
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
