"""The geometric rules every arena obeys: a simple enclosure, solids and markings inside it that
make sense, and a start pose with room for the robot."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING

from nxtsim.arena.floor import AMBIENT_SOUND_RANGE_DB
from nxtsim.arena.geometry import (
    Point,
    Pose,
    outline_distance,
    point_in_polygon,
    polygon_area,
    polygon_self_intersects,
    polygons_overlap,
    rotate,
    segment_inside,
)
from nxtsim.arena.limits import (
    MAX_ARENA_POINTS,
    MAX_OUTLINE_POINTS,
    MIN_FEATURE_CM,
    check_angle,
    check_coordinate,
    check_length,
    check_points,
)
from nxtsim.errors import ArenaError, RobotConfigError

if TYPE_CHECKING:
    from nxtsim.arena.model import Arena

__all__ = ["validate_geometry", "is_origin_rectangle", "placement_problem", "START_MARGIN_CM"]

#: the gap (cm) the robot's outline keeps from the enclosure and every solid at its start pose:
#: the physics gives the enclosure's edges a 0.5 cm collision radius and the bumper bar 0.4 cm,
#: so a robot placed closer would start in contact and be pushed
START_MARGIN_CM = 1.0

Fail = Callable[[str, str], ArenaError]


def is_origin_rectangle(pts: list[Point]) -> bool:
    """True for a rectangle with its lower-left corner at (0, 0), as ``rectangle = [w, h]`` gives."""
    return (
        len(pts) == 4
        and pts[0] == (0.0, 0.0)
        and pts[1][1] == 0.0
        and pts[3][0] == 0.0
        and pts[2] == (pts[1][0], pts[3][1])
    )


def outline_inside(points: Sequence[Point], enclosure: Sequence[Point]) -> Point | None:
    """None if the closed outline ``points`` lies wholly inside ``enclosure``; else a point of it
    that lies outside (a corner, or the middle of an edge that leaves a concave enclosure)."""
    n = len(points)
    for p in points:
        if not segment_inside(p, p, enclosure):
            return p
    for i in range(n):
        a, b = points[i], points[(i + 1) % n]
        if not segment_inside(a, b, enclosure):
            return ((a[0] + b[0]) / 2, (a[1] + b[1]) / 2)
    return None


def placement_problem(arena: Arena, footprint: Sequence[Sequence[Point]], pose: Pose) -> str | None:
    """What is wrong with the robot's ``footprint`` (body-frame polygons, cm) at ``pose``, or None.

    The robot must lie wholly inside the enclosure (in a concave one, edges too) and keep
    :data:`START_MARGIN_CM` from the enclosure and from every obstacle and free wall, so that the
    physics never starts with the robot in a solid and pushes it out.
    """
    placed = [
        [(pose.x + q[0], pose.y + q[1]) for q in (rotate(p, pose.heading) for p in poly)]
        for poly in footprint
    ]
    margin = START_MARGIN_CM
    for poly in placed:
        out = outline_inside(poly, arena.enclosure)
        if out is not None:
            return f"its outline at ({out[0]:.1f}, {out[1]:.1f}) cm would be outside the enclosure"
        if outline_distance(poly, arena.enclosure) < margin:
            return f"it would overlap the enclosure wall (keep its outline {margin:g} cm from it)"
    solids = [("obstacles", i, o.polygon()) for i, o in enumerate(arena.obstacles)]
    solids += [("walls", i, w.polygon()) for i, w in enumerate(arena.walls)]
    hull = convex_hull([p for poly in placed for p in poly])
    for kind, i, solid in solids:
        for poly in placed:
            if polygons_overlap(poly, solid) or outline_distance(poly, solid) < margin:
                return f"it would overlap {kind}[{i}] (keep its outline {margin:g} cm from it)"
        if len(hull) >= 3 and polygons_overlap(hull, solid):  # between its parts (body, bumper)
            return (
                f"{kind}[{i}] would lie inside the robot, between its body and its bumper "
                "(the robot's outline around all its parts must stay clear of every solid)"
            )
    return None


def validate_geometry(arena: Arena, fail: Fail) -> None:
    """Check the geometric rules; ``fail(field, message)`` makes the error, naming the field as
    the file spells it. The bounds of :mod:`nxtsim.arena.limits` come first, so that no later
    check (nor the physics) sees a huge outline or an unusable number."""
    _check_sizes(arena, fail)
    enc = arena.enclosure
    enc_field = "enclosure.polygon" if not is_origin_rectangle(list(enc)) else "enclosure"
    if len(enc) < 3:
        raise fail(enc_field, f"the enclosure is open: it needs at least 3 corners, got {len(enc)}")
    crossing = polygon_self_intersects(enc)
    if crossing:
        i, j = crossing
        raise fail(
            enc_field,
            f"the enclosure intersects itself: edge {i} (corner {i} to {(i + 1) % len(enc)}) "
            f"crosses edge {j}; the corners must go round the boundary once",
        )
    if abs(polygon_area(enc)) < MIN_FEATURE_CM**2:
        raise fail(
            enc_field, "the enclosure is open: its corners enclose no area (all on one line)"
        )
    for i, w in enumerate(arena.walls):
        if not segment_inside(w.start, w.end, enc):
            for p, end in ((w.start, "from"), (w.end, "to")):
                if not segment_inside(p, p, enc):
                    raise fail(f"walls[{i}].{end}", f"point {p} lies outside the enclosure")
            raise fail(f"walls[{i}]", "the wall passes outside the enclosure between its ends")
    if not 0.0 <= arena.floor_reflectance <= 1.0:
        raise fail("floor_reflectance", f"must be in 0..1, got {arena.floor_reflectance!r}")
    low, high = AMBIENT_SOUND_RANGE_DB
    if not low <= arena.ambient_sound_db <= high:
        raise fail(
            "ambient_sound_db",
            f"must be {low:g} to {high:g} dB SPL (a quiet room is ~40), got "
            f"{arena.ambient_sound_db!r}",
        )
    for i, m in enumerate(arena.floor):
        m.check(f"floor[{i}]", fail)
        _check_marking_inside(m, f"floor[{i}]", enc, fail)
    for i, o in enumerate(arena.obstacles):
        out = outline_inside(o.polygon(), enc)
        if out is not None:
            raise fail(
                f"obstacles[{i}]",
                f"the obstacle lies (partly) outside the enclosure: its outline at "
                f"({out[0]:.1f}, {out[1]:.1f}) cm is outside",
            )
    _check_start(arena, fail)


def _check_marking_inside(marking, field: str, enclosure: Sequence[Point], fail: Fail) -> None:
    """A floor marking lies on the floor: a tape's centre line and a patch's outline wholly
    inside the enclosure (the robot could never reach one outside)."""
    pts = marking.points
    if marking.is_line:
        for k in range(len(pts) - 1):
            if not segment_inside(pts[k], pts[k + 1], enclosure):
                raise fail(
                    f"{field}.polyline",
                    f"the tape leaves the enclosure between points {k} {tuple(pts[k])} and "
                    f"{k + 1} {tuple(pts[k + 1])}: a floor marking must lie inside it",
                )
        return
    out = outline_inside(pts, enclosure)
    if out is not None:
        raise fail(
            f"{field}.polygon",
            f"the marking lies (partly) outside the enclosure: its outline at "
            f"({out[0]:.1f}, {out[1]:.1f}) cm is outside; a floor marking must lie inside it",
        )


def convex_hull(points: Sequence[Point]) -> list[Point]:
    """The convex hull of ``points``, counter-clockwise (Andrew's monotone chain)."""
    pts = sorted(set(points))
    if len(pts) < 3:
        return list(pts)

    def cross(o: Point, a: Point, b: Point) -> float:
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower: list[Point] = []
    upper: list[Point] = []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 0:
            lower.pop()
        lower.append(p)
    for p in reversed(pts):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 0:
            upper.pop()
        upper.append(p)
    return lower[:-1] + upper[:-1]


def _check_sizes(arena: Arena, fail: Fail) -> None:
    """The bounds of :mod:`nxtsim.arena.limits`, each thing's own checks, and the start's numbers.

    The count of corners comes first: every later check grows with it.
    """
    enc = arena.enclosure
    outlines = [("enclosure.polygon", enc)]
    outlines += [(f"obstacles[{i}].points", o.polygon()) for i, o in enumerate(arena.obstacles)]
    outlines += [(f"floor[{i}]", m.points) for i, m in enumerate(arena.floor)]
    for field, points in outlines:
        if len(points) > MAX_OUTLINE_POINTS:
            raise fail(
                field,
                f"{len(points)} points are too many: an outline may have at most "
                f"{MAX_OUTLINE_POINTS} (classroom arenas have tens)",
            )
    total = sum(len(p) for _, p in outlines) + 4 * len(arena.walls)
    if total > MAX_ARENA_POINTS:
        raise fail(
            "enclosure",
            f"the arena has {total} corners in all (enclosure, obstacles, walls, floor "
            f"markings): at most {MAX_ARENA_POINTS} are allowed (classroom arenas have tens)",
        )
    if is_origin_rectangle(list(enc)):
        check_length(enc[2][0], "enclosure.rectangle[0]", fail, "width")
        check_length(enc[2][1], "enclosure.rectangle[1]", fail, "height")
    else:
        check_points(enc, "enclosure.polygon", fail)
    for i, w in enumerate(arena.walls):
        w.check(f"walls[{i}]", fail)
    for i, o in enumerate(arena.obstacles):
        o.check(f"obstacles[{i}]", fail)
    for i, m in enumerate(arena.floor):
        check_points(m.points, f"floor[{i}].{'polyline' if m.is_line else 'polygon'}", fail)
    s = arena.start
    check_coordinate(s.x, "start.x", fail)
    check_coordinate(s.y, "start.y", fail)
    check_angle(s.heading, "start.heading", fail)


def _check_start(arena: Arena, fail: Fail) -> None:
    """The robot the arena describes (its ``[robot]`` table over the defaults) fits at the start."""
    from nxtsim.robot.spec import RobotSpec

    s = arena.start
    if not point_in_polygon((s.x, s.y), arena.enclosure):
        raise fail("start", f"the start pose ({s.x:g}, {s.y:g}) cm is outside the enclosure")
    try:
        spec = RobotSpec.from_dict(arena.robot)
    except RobotConfigError as exc:
        raise fail("robot", str(exc)) from None
    problem = placement_problem(arena, spec.footprint_cm(), s)
    if problem is not None:
        raise fail(
            "start",
            f"the robot at ({s.x:g}, {s.y:g}) cm, heading {s.heading:g} deg does not fit: "
            f"{problem}",
        )
