"""Floor markings: tape and painted areas with their reflectance, what a light sensor sees.

An arena file lists them as ``[[floor]]`` tables, drawn in order (a later one covers an earlier)::

    floor_reflectance = 0.6           # the bare floor (optional; a light table, see below)

    [[floor]]                         # a strip of tape along a path
    polyline = [[20, 50], [130, 50]]
    width_cm = 2.0
    reflectance = 0.05                # 0 (black) .. 1 (white)

    [[floor]]                         # a painted area
    polygon = [[0, 0], [20, 0], [20, 20], [0, 20]]
    reflectance = 0.9

Reflectances are diffuse reflectance factors in red light, 0..1: a light-coloured table about
0.6, white paper about 0.85, black vinyl tape about 0.05 (sources in docs/physics.md).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from typing import Any

from nxtsim.arena.geometry import (
    Point,
    point_in_polygon,
    point_segment_distance,
    polygon_area,
    polygon_self_intersects,
    rotate,
)
from nxtsim.arena.limits import MIN_FEATURE_CM, check_length, check_points
from nxtsim.errors import ArenaError

__all__ = [
    "FloorMarking",
    "FLOOR_REFLECTANCE",
    "TAPE_REFLECTANCE",
    "TAPE_WIDTH_CM",
    "FLOOR_KEYS",
    "markings_reflectance",
    "distance_to_markings",
    "near_markings_fraction",
    "LINE_NEAR_CM",
]

FLOOR_REFLECTANCE = 0.6  # a light-coloured table top (0..1)
#: a classroom's background sound level, dB SPL (quiet room 35-45, busy classroom 55-65;
#: docs/physics.md, "Sound sensor"); an arena file's ambient_sound_db sets its own
AMBIENT_SOUND_DB = 45.0
AMBIENT_SOUND_RANGE_DB = (20.0, 100.0)
TAPE_REFLECTANCE = 0.05  # black vinyl electrical tape (0..1)
TAPE_WIDTH_CM = 2.0  # the usual line-following tape (19 mm electrical tape)
LINE_NEAR_CM = 5.0  # a run's summary counts the steps the axle is this close to a marking
#: the keys a [[floor]] table may hold
FLOOR_KEYS = ("polygon", "polyline", "width_cm", "reflectance")

Fail = Callable[[str, str], ArenaError]


@dataclass
class FloorMarking:
    """A polygon area, or a polyline of tape ``width_cm`` wide, of one ``reflectance``."""

    points: list[Point]
    reflectance: float = TAPE_REFLECTANCE
    width_cm: float | None = None  # None: ``points`` is a closed polygon; else a polyline

    @property
    def is_line(self) -> bool:
        """True for a strip of tape along a polyline."""
        return self.width_cm is not None

    def covers(self, p: Point) -> bool:
        """True if the marking lies under point ``p`` (cm)."""
        if self.is_line:
            half = self.width_cm / 2  # type: ignore[operator]
            pts = self.points
            return any(
                point_segment_distance(p, pts[i], pts[i + 1]) <= half for i in range(len(pts) - 1)
            )
        return point_in_polygon(p, self.points)

    def distance(self, p: Point) -> float:
        """Distance (cm) from ``p`` to the marking's middle line (a polyline) or area (0 inside)."""
        pts = self.points
        if self.is_line:
            return min(point_segment_distance(p, pts[i], pts[i + 1]) for i in range(len(pts) - 1))
        if point_in_polygon(p, pts):
            return 0.0
        n = len(pts)
        return min(point_segment_distance(p, pts[i], pts[(i + 1) % n]) for i in range(n))

    # the editor's handles on a marking, as on an obstacle (nxtsim.arena.obstacles)
    def near(self, p: Point, tol: float) -> bool:
        return self.distance(p) <= (self.width_cm or 0.0) / 2 + tol

    def outline(self) -> tuple[list[Point], bool]:
        return list(self.points), not self.is_line

    def handles(self) -> list[Point]:
        return []

    def with_corner(self, k: int, p: Point) -> FloorMarking | None:
        return None

    def moved(self, dx: float, dy: float) -> FloorMarking:
        """The same marking shifted by (dx, dy) cm."""
        return replace(self, points=[(x + dx, y + dy) for x, y in self.points])

    def rotated(self, deg: float) -> FloorMarking:
        """The marking turned ``deg`` degrees counter-clockwise about its points' centroid."""
        cx = sum(p[0] for p in self.points) / len(self.points)
        cy = sum(p[1] for p in self.points) / len(self.points)
        turned = (rotate((x - cx, y - cy), deg) for x, y in self.points)
        return replace(self, points=[(cx + x, cy + y) for x, y in turned])

    def resized(self, dw: float, dh: float) -> FloorMarking | None:
        """A polyline's tape ``dw`` cm wider (None for an area, or if nothing is left)."""
        if not self.is_line or self.width_cm + dw <= 0:  # type: ignore[operator]
            return None
        return replace(self, width_cm=self.width_cm + dw)  # type: ignore[operator]

    def rounded(self, ndigits: int) -> FloorMarking:
        pts = [(round(x, ndigits) + 0.0, round(y, ndigits) + 0.0) for x, y in self.points]
        return replace(self, points=pts)

    def describe(self) -> list[str]:
        shape = f"tape {self.width_cm:g} cm wide" if self.is_line else "area"
        return [f"  {shape}, {len(self.points)} points", f"  reflectance {self.reflectance:g}"]

    def to_toml(self) -> dict[str, Any]:
        """The ``[[floor]]`` table of this marking."""
        d: dict[str, Any] = {}
        if self.is_line:
            d["polyline"] = [list(p) for p in self.points]
            d["width_cm"] = self.width_cm
        else:
            d["polygon"] = [list(p) for p in self.points]
        d["reflectance"] = self.reflectance
        return d

    @classmethod
    def from_toml(cls, table: Any, field: str, reader: Any) -> FloorMarking:
        """A marking from its ``[[floor]]`` table; ``reader`` gives checked numbers and points
        and makes the errors (naming the file, ``field`` = ``floor[i]`` and the key)."""
        t = reader.table(table, field, set(FLOOR_KEYS), {"reflectance"})
        if ("polygon" in t) == ("polyline" in t):
            raise reader.fail(
                field, "give exactly one of polygon = [[x, y], ...] or polyline = [[x, y], ...]"
            )
        key = "polygon" if "polygon" in t else "polyline"
        raw = t[key]
        if not isinstance(raw, list):
            raise reader.fail(
                f"{field}.{key}", f"expected a list of [x, y] points in cm, got {raw!r}"
            )
        points = [reader.point(p, f"{field}.{key}[{j}]") for j, p in enumerate(raw)]
        width = None
        if key == "polyline":
            if "width_cm" not in t:
                raise reader.fail(field, "a polyline needs width_cm = ... (the tape's width, cm)")
            width = reader.number(t["width_cm"], f"{field}.width_cm", positive=True)
        elif "width_cm" in t:
            raise reader.fail(
                f"{field}.width_cm", "only a polyline has a width; a polygon has none"
            )
        refl = reader.number(t["reflectance"], f"{field}.reflectance")
        return cls(points, refl, width)

    def check(self, field: str, fail: Fail) -> None:
        """Raise (through ``fail(field, message)``) for a marking that makes no sense."""
        key = "polyline" if self.is_line else "polygon"
        check_points(self.points, f"{field}.{key}", fail)
        if self.is_line:
            check_length(self.width_cm, f"{field}.width_cm", fail, "tape width")
        if not 0.0 <= self.reflectance <= 1.0 or not math.isfinite(self.reflectance):
            raise fail(
                f"{field}.reflectance",
                f"must be in 0..1 (0 black, 1 white), got {self.reflectance!r}",
            )
        if self.is_line:
            if len(self.points) < 2:
                raise fail(
                    f"{field}.{key}", f"a polyline needs at least 2 points, got {len(self.points)}"
                )
            return
        if len(self.points) < 3 or abs(polygon_area(self.points)) < MIN_FEATURE_CM**2:
            raise fail(f"{field}.{key}", "a polygon needs at least 3 corners enclosing an area")
        if polygon_self_intersects(self.points):
            raise fail(f"{field}.{key}", "the polygon's outline intersects itself")


def markings_reflectance(markings: Sequence[FloorMarking], floor: float, p: Point) -> float:
    """The reflectance at ``p``: the last marking that covers it, else the bare ``floor``."""
    for m in reversed(markings):
        if m.covers(p):
            return m.reflectance
    return floor


def distance_to_markings(markings: Sequence[FloorMarking], p: Point) -> float:
    """Distance (cm) from ``p`` to the nearest marking (math.inf when there is none)."""
    return min((m.distance(p) for m in markings), default=math.inf)


def near_markings_fraction(
    markings: Sequence[FloorMarking], points: Sequence[Point], within_cm: float
) -> float | None:
    """The share of ``points`` (e.g. the robot's axle centre per step) within ``within_cm`` of a
    marking; None when there are no points or no markings."""
    if not points or not markings:
        return None
    near = sum(1 for p in points if distance_to_markings(markings, p) <= within_cm)
    return near / len(points)
