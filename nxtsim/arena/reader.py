"""Reading an arena file: the parsed TOML into checked fields, errors naming file, field, line.

:class:`FieldReader` hands out checked numbers, points and tables and makes the errors; the kinds
of things in an arena (:mod:`nxtsim.arena.obstacles`, :mod:`nxtsim.arena.floor`) read their own
tables with it. :func:`read_fields` reads a whole file into the fields of an
:class:`~nxtsim.arena.model.Arena`.
"""

from __future__ import annotations

import math
import re
from pathlib import Path
from typing import Any

from nxtsim.arena.floor import AMBIENT_SOUND_DB, FLOOR_REFLECTANCE, FloorMarking
from nxtsim.arena.geometry import Point, Pose
from nxtsim.arena.obstacles import OBSTACLE_KINDS, Obstacle, Wall
from nxtsim.errors import ArenaError, RobotConfigError

__all__ = ["FieldReader", "read_fields", "TOP_KEYS"]

#: the keys an arena file may hold at its top level
TOP_KEYS = {
    "name",
    "description",
    "enclosure",
    "walls",
    "obstacles",
    "start",
    "robot",
    "floor",
    "floor_reflectance",
    "ambient_sound_db",
}


class FieldReader:
    """Checked values out of a parsed arena file, with errors that name file, field and line."""

    def __init__(self, data: dict, source: str, text: str):
        self.data, self.source, self.lines = data, source, text.splitlines()

    def line_of(self, field_path: str) -> int | None:
        """Best-effort line number of a field such as ``obstacles[1].size`` in the TOML text."""
        parts = re.findall(r"[A-Za-z_]+|\[\d+\]", field_path)
        if not parts:
            return None
        table, index, start = parts[0], 0, 0
        names = [p for p in parts[1:] if not p.startswith("[")]
        key = names[-1] if names else None
        if len(parts) > 1 and parts[1].startswith("["):
            index = int(parts[1][1:-1])
            count = -1
            for i, line in enumerate(self.lines):
                if line.strip() == f"[[{table}]]":
                    count += 1
                    if count == index:
                        start = i
                        break
            else:
                return None
            if key is None or key == table:
                return start + 1
        elif len(parts) > 1:
            for i, line in enumerate(self.lines):
                if line.strip() == f"[{table}]":
                    start = i
                    break
        else:
            key = table
        for i in range(start, len(self.lines)):
            stripped = self.lines[i].strip()
            if i > start and stripped.startswith("[") and len(parts) > 1:
                break
            if re.match(rf"{re.escape(key)}\s*=", stripped):
                return i + 1
        return start + 1 if len(parts) > 1 else None

    def fail(self, field_path: str, message: str) -> ArenaError:
        line = self.line_of(field_path)
        where = f"{self.source}" + (f", line {line}" if line else "")
        return ArenaError(f"{where}: field '{field_path}': {message}")

    def number(self, value: Any, field_path: str, positive: bool = False) -> float:
        if (
            isinstance(value, bool)
            or not isinstance(value, (int, float))
            or not math.isfinite(value)
        ):
            raise self.fail(field_path, f"expected a number, got {value!r}")
        if positive and value <= 0:
            raise self.fail(field_path, f"must be greater than 0 cm, got {value!r}")
        return float(value)

    def point(self, value: Any, field_path: str) -> Point:
        if not isinstance(value, list) or len(value) != 2:
            raise self.fail(field_path, f"expected a point [x, y] in cm, got {value!r}")
        return (
            self.number(value[0], f"{field_path}[0]"),
            self.number(value[1], f"{field_path}[1]"),
        )

    def table(self, value: Any, field_path: str, allowed: set[str], required: set[str]) -> dict:
        if not isinstance(value, dict):
            raise self.fail(field_path, f"expected a table, got {type(value).__name__} {value!r}")
        unknown = sorted(set(value) - allowed)
        if unknown:
            raise self.fail(
                f"{field_path}.{unknown[0]}",
                f"unknown key; allowed here: {', '.join(sorted(allowed))}",
            )
        missing = sorted(required - set(value))
        if missing:
            raise self.fail(
                field_path, f"missing key '{missing[0]}' (required: {', '.join(sorted(required))})"
            )
        return value

    def array(self, key: str) -> list[tuple[Any, str]]:
        """The tables of the array ``[[key]]`` (none if absent), each with its field name."""
        raw = self.data.get(key, [])
        if not isinstance(raw, list):
            raise self.fail(key, f"expected an array of tables [[{key}]]")
        return [(t, f"{key}[{i}]") for i, t in enumerate(raw)]


def read_fields(r: FieldReader) -> dict[str, Any]:
    """The keyword arguments of an Arena from the file ``r`` reads (before the geometric checks)."""
    d = r.data
    unknown = sorted(set(d) - TOP_KEYS)
    if unknown:
        allowed = ", ".join(sorted(TOP_KEYS))
        raise r.fail(unknown[0], f"unknown key; allowed at the top level: {allowed}")
    name = d.get("name", Path(r.source.split(" ")[0]).stem)
    if not isinstance(name, str) or not name.strip():
        raise r.fail("name", f"expected a non-empty string, got {name!r}")
    description = d.get("description", "")
    if not isinstance(description, str):
        raise r.fail("description", f"expected a string, got {description!r}")
    enclosure = _enclosure(r)
    return {
        "name": name,
        "description": description,
        "enclosure": enclosure,
        "walls": [Wall.from_toml(w, f, r) for w, f in r.array("walls")],
        "obstacles": _obstacles(r),
        "floor": [FloorMarking.from_toml(m, f, r) for m, f in r.array("floor")],
        "floor_reflectance": r.number(
            d.get("floor_reflectance", FLOOR_REFLECTANCE), "floor_reflectance"
        ),
        "ambient_sound_db": r.number(
            d.get("ambient_sound_db", AMBIENT_SOUND_DB), "ambient_sound_db"
        ),
        "start": _start(r, enclosure),
        "robot": _robot(r),
        "source": r.source,
    }


def _enclosure(r: FieldReader) -> list[Point]:
    d = r.data
    if "enclosure" not in d:
        raise r.fail(
            "enclosure",
            "missing: give [enclosure] with rectangle = [w, h] or polygon = [[x, y], ...]",
        )
    enc = r.table(d["enclosure"], "enclosure", {"rectangle", "polygon"}, set())
    if ("rectangle" in enc) == ("polygon" in enc):
        raise r.fail(
            "enclosure", "give exactly one of rectangle = [w, h] or polygon = [[x, y], ...]"
        )
    if "rectangle" in enc:
        rect = enc["rectangle"]
        if not isinstance(rect, list) or len(rect) != 2:
            raise r.fail("enclosure.rectangle", f"expected [width, height] in cm, got {rect!r}")
        w = r.number(rect[0], "enclosure.rectangle[0]", positive=True)
        h = r.number(rect[1], "enclosure.rectangle[1]", positive=True)
        return [(0.0, 0.0), (w, 0.0), (w, h), (0.0, h)]
    pts = enc["polygon"]
    if not isinstance(pts, list):
        raise r.fail("enclosure.polygon", f"expected a list of [x, y] points, got {pts!r}")
    enclosure = [r.point(p, f"enclosure.polygon[{i}]") for i, p in enumerate(pts)]
    if len(enclosure) > 3 and enclosure[0] == enclosure[-1]:
        enclosure = enclosure[:-1]
    return enclosure


def _obstacles(r: FieldReader) -> list[Obstacle]:
    obstacles: list[Obstacle] = []
    for o, f in r.array("obstacles"):
        if not isinstance(o, dict):
            raise r.fail(f, f"expected a table, got {o!r}")
        kind_name = o.get("type", "box")
        kind = OBSTACLE_KINDS.get(kind_name) if isinstance(kind_name, str) else None
        if kind is None:
            allowed = ", ".join(f'"{k}"' for k in OBSTACLE_KINDS)
            raise r.fail(f"{f}.type", f"unknown obstacle type {o['type']!r}; allowed: {allowed}")
        obstacles.append(kind.from_toml(o, f, r))
    return obstacles


def _start(r: FieldReader, enclosure: list[Point]) -> Pose:
    if "start" not in r.data:  # the middle of the enclosure's bounding box
        xs, ys = [p[0] for p in enclosure] or [0.0], [p[1] for p in enclosure] or [0.0]
        return Pose((min(xs) + max(xs)) / 2, (min(ys) + max(ys)) / 2, 90.0)
    s = r.table(r.data["start"], "start", {"x", "y", "heading"}, {"x", "y"})
    return Pose(
        r.number(s["x"], "start.x"),
        r.number(s["y"], "start.y"),
        r.number(s.get("heading", 90.0), "start.heading"),
    )


def _robot(r: FieldReader) -> dict[str, Any]:
    robot = r.data.get("robot", {})
    if not isinstance(robot, dict):
        raise r.fail("robot", f"expected a table of robot parameters, got {robot!r}")
    if robot:
        from nxtsim.robot.spec import RobotSpec

        try:
            RobotSpec.from_dict(robot)
        except RobotConfigError as exc:
            raise r.fail("robot", str(exc)) from None
    return dict(robot)
