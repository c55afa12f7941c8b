"""Classroom arenas: the data model, TOML files in centimetres, and the built-ins A, B, C, D.

An arena file (``arenas/A.toml``)::

    name = "A"
    description = "70 x 70 cm square enclosure (paper 5.2.3, scenario A)"
    floor_reflectance = 0.6           # the bare floor, 0..1 (optional: a light table)
    ambient_sound_db = 45.0           # the room's sound level, dB SPL (optional: the sound sensor)

    [enclosure]
    rectangle = [70.0, 70.0]         # width, height (cm), lower-left corner at (0, 0)
    # or: polygon = [[0, 0], [200, 0], ...]   any simple polygon (cm)

    [[walls]]                         # free wall segments (optional)
    from = [10.0, 10.0]
    to = [30.0, 10.0]
    thickness = 1.0                   # cm

    [[obstacles]]                     # boxes or polygons (optional)
    type = "box"
    center = [52.5, 35.0]
    size = [35.0, 8.0]
    angle = 0.0                       # degrees, counter-clockwise

    [[floor]]                         # floor markings a light sensor sees (optional)
    polyline = [[10, 50], [60, 50]]   # tape along a path (or polygon = [...] for an area)
    width_cm = 2.0                    # the tape's width (a polyline only)
    reflectance = 0.05                # 0 black .. 1 white

    [start]                           # the robot's start pose
    x = 35.0                          # cm from the lower-left corner
    y = 35.0
    heading = 90.0                    # degrees, 0 = +x, counter-clockwise

    [robot]                           # optional overrides of nxtsim.robot.RobotSpec
    battery_v = 8.0

Every mistake gets one :class:`~nxtsim.errors.ArenaError` naming the file, the field (and the line
where it can be found) and what is allowed. The parts: the obstacle kinds and walls in
:mod:`nxtsim.arena.obstacles`, the floor markings in :mod:`nxtsim.arena.floor`, reading in
:mod:`nxtsim.arena.reader`, the geometric rules in :mod:`nxtsim.arena.validate`, the bounds
checked before the physics sees an arena in :mod:`nxtsim.arena.limits` (coordinates within 100 m,
sizes of at least 1 mm, angles within 360 degrees, at most 500 corners an outline), the text
written in :mod:`nxtsim.arena.toml_text`. The start pose must leave room for the robot the arena
describes (its ``[robot]`` table over the defaults): its whole outline inside the enclosure and
1 cm clear of the enclosure, every obstacle and wall.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

from nxtsim.arena.floor import (
    AMBIENT_SOUND_DB,
    FLOOR_REFLECTANCE,
    FloorMarking,
    distance_to_markings,
    markings_reflectance,
)
from nxtsim.arena.geometry import Point, Pose, ensure_ccw, point_in_polygon, polygon_distance
from nxtsim.arena.obstacles import Box, Obstacle, PolygonObstacle, Wall
from nxtsim.arena.reader import FieldReader, read_fields
from nxtsim.arena.toml_text import arena_toml
from nxtsim.arena.validate import is_origin_rectangle, validate_geometry
from nxtsim.errors import ArenaError
from nxtsim.files import looks_like_path, parse_toml, path_exists, read_text_file, short_path

__all__ = [
    "Arena",
    "Box",
    "PolygonObstacle",
    "Wall",
    "FloorMarking",
    "Pose",
    "builtin_arena_names",
    "shipped_arena_folder",
    "is_shipped_arena_file",
]


BUILTIN_SOURCE_SUFFIX = " (built-in)"  # how the source of a shipped arena ends


def shipped_arena_folder() -> Path:
    """The folder that holds the arenas shipped with nxtsim (``A.toml``, ``B.toml``, ...)."""
    return Path(str(resources.files("nxtsim.arenas")))


def is_shipped_arena_file(path: str | Path) -> bool:
    """True if ``path`` is (or would be) a file in the folder of the shipped arenas."""
    try:
        return Path(path).resolve().parent == shipped_arena_folder().resolve()
    except OSError:
        return False


def builtin_arena_names() -> list[str]:
    """The names of the arenas shipped with nxtsim (``A``, ``B``, ``C``, ...)."""
    return sorted(
        p.name[:-5] for p in resources.files("nxtsim.arenas").iterdir() if p.name.endswith(".toml")
    )


@dataclass
class Arena:
    """An enclosure (a simple polygon), free walls, obstacles and the robot's start pose, in cm."""

    name: str
    enclosure: list[Point]
    walls: list[Wall] = field(default_factory=list)
    obstacles: list[Obstacle] = field(default_factory=list)
    start: Pose = field(default_factory=lambda: Pose(10.0, 10.0, 90.0))
    description: str = ""
    robot: dict[str, Any] = field(default_factory=dict)
    source: str | None = None
    floor: list[FloorMarking] = field(default_factory=list)  # tape and painted areas, in order
    floor_reflectance: float = FLOOR_REFLECTANCE  # the bare floor, 0..1
    ambient_sound_db: float = AMBIENT_SOUND_DB  # the room's sound level (dB SPL): the sound sensor

    # ------------------------------------------------------------------ construction
    @classmethod
    def box(cls, width: float, height: float, name: str | None = None) -> Arena:
        """An empty rectangular enclosure of ``width`` x ``height`` cm, robot in the middle."""
        for label, v in (("width", width), ("height", height)):
            if not isinstance(v, (int, float)) or v <= 0:
                raise ArenaError(f"Arena.box: {label} must be a positive number of cm, got {v!r}")
        arena = cls(
            name=name or f"box {width:g}x{height:g}",
            enclosure=[
                (0.0, 0.0),
                (float(width), 0.0),
                (float(width), float(height)),
                (0.0, float(height)),
            ],
            start=Pose(width / 2, height / 2, 90.0),
            description=f"empty {width:g} x {height:g} cm enclosure",
        )
        arena.validate()
        return arena

    @classmethod
    def load(cls, name_or_path: str | Path) -> Arena:
        """A built-in arena by name (``"A"``, case-insensitive) or an arena file by path.

        A built-in name always means the built-in arena; a file is meant when the argument has a
        folder separator or ends in ``.toml`` (``./A`` or ``A.toml``).
        """
        if isinstance(name_or_path, Arena):
            return name_or_path
        text_name = str(name_or_path)
        builtin = {n.lower(): n for n in builtin_arena_names()}
        if text_name.lower() in builtin and not looks_like_path(text_name, ".toml"):
            res = resources.files("nxtsim.arenas").joinpath(f"{builtin[text_name.lower()]}.toml")
            return cls.from_toml(
                res.read_text(encoding="utf-8"),
                source=f"{builtin[text_name.lower()]}.toml{BUILTIN_SOURCE_SUFFIX}",
            )
        path = Path(text_name)
        if not path_exists(path, "arena file", ArenaError):
            raise ArenaError(
                f"arena {short_path(text_name)!r} not found: give a built-in name "
                f"({', '.join(builtin_arena_names())}) or the path of an arena .toml file"
            )
        text = read_text_file(path, "arena file", ArenaError)
        return cls.from_toml(text, source=short_path(path))

    @classmethod
    def from_toml(cls, text: str, source: str = "<string>") -> Arena:
        """Parse and validate an arena from TOML text; ``source`` names it in error messages."""
        data = parse_toml(text, source, ArenaError)
        reader = FieldReader(data, source, text)
        arena = cls(**read_fields(reader))
        validate_geometry(arena, reader.fail)
        arena.enclosure = ensure_ccw(arena.enclosure)
        return arena

    @property
    def is_builtin(self) -> bool:
        """True for an arena shipped with nxtsim, loaded by its name."""
        return bool(self.source) and self.source.endswith(BUILTIN_SOURCE_SUFFIX)  # type: ignore[union-attr]

    @property
    def ref(self) -> str:
        """What names this arena so that :meth:`load` finds it again and a reader sees which it
        is: a built-in's name (``C``), a file's path (``C.toml``, ``./C``), else its name."""
        if self.is_builtin or not self.source or self.source.startswith("<"):
            return self.name
        return self.source if looks_like_path(self.source, ".toml") else f"./{self.source}"

    # ------------------------------------------------------------------ saving
    def to_dict(self) -> dict[str, Any]:
        """The arena as the plain dict that is written to TOML."""
        d: dict[str, Any] = {"name": self.name, "description": self.description}
        if is_origin_rectangle(self.enclosure):
            d["enclosure"] = {"rectangle": [self.enclosure[2][0], self.enclosure[2][1]]}
        else:
            d["enclosure"] = {"polygon": [[x, y] for x, y in self.enclosure]}
        if self.walls:
            d["walls"] = [w.to_toml() for w in self.walls]
        if self.obstacles:
            d["obstacles"] = [o.to_toml() for o in self.obstacles]
        if self.floor_reflectance != FLOOR_REFLECTANCE:
            d["floor_reflectance"] = self.floor_reflectance
        if self.ambient_sound_db != AMBIENT_SOUND_DB:
            d["ambient_sound_db"] = self.ambient_sound_db
        if self.floor:
            d["floor"] = [m.to_toml() for m in self.floor]
        d["start"] = {"x": self.start.x, "y": self.start.y, "heading": self.start.heading}
        if self.robot:
            d["robot"] = dict(self.robot)
        return d

    def to_toml(self) -> str:
        """The arena as TOML text (the format :meth:`load` reads), points inline as [x, y]."""
        return arena_toml(self.to_dict())

    def save(self, path: str | Path) -> Path:
        """Validate, then write the arena to ``path`` as TOML; returns the path."""
        self.validate()
        from nxtsim.atomic import write_atomic

        return write_atomic(path, self.to_toml())  # an edited arena never half-written

    # ------------------------------------------------------------------ geometry
    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """(min_x, min_y, max_x, max_y) of the enclosure, cm."""
        xs = [p[0] for p in self.enclosure]
        ys = [p[1] for p in self.enclosure]
        return min(xs), min(ys), max(xs), max(ys)

    @property
    def size(self) -> tuple[float, float]:
        """Width and height (cm) of the enclosure's bounding box."""
        x0, y0, x1, y1 = self.bounds
        return x1 - x0, y1 - y0

    def solid_polygons(self) -> list[list[Point]]:
        """Every obstacle and free wall as a polygon."""
        return [o.polygon() for o in self.obstacles] + [w.polygon() for w in self.walls]

    def edges(self) -> list[tuple[Point, Point]]:
        """Every edge (cm) of the enclosure, the obstacles and the free walls: what a ray meets."""
        out: list[tuple[Point, Point]] = []
        for poly in [self.enclosure, *self.solid_polygons()]:
            out += [(poly[i], poly[(i + 1) % len(poly)]) for i in range(len(poly))]
        return out

    def reflectance_at(self, p: Point) -> float:
        """The floor's reflectance (0..1) at p: the topmost marking there, else the bare floor."""
        return markings_reflectance(self.floor, self.floor_reflectance, p)

    def distance_to_markings(self, p: Point) -> float:
        """Distance (cm) from p to the nearest floor marking (inf without markings)."""
        return distance_to_markings(self.floor, p)

    def contains(self, p: Point) -> bool:
        """True if p lies inside the enclosure."""
        return point_in_polygon(p, self.enclosure)

    def free_at(self, p: Point, clearance: float = 0.0) -> bool:
        """True if a circle of ``clearance`` cm around p is inside the enclosure and off solids."""
        if not self.contains(p) or polygon_distance(p, self.enclosure) < clearance:
            return False
        for poly in self.solid_polygons():
            if point_in_polygon(p, poly) or polygon_distance(p, poly) < clearance:
                return False
        return True

    def validate(self) -> None:
        """Raise :class:`ArenaError` for the first thing wrong with this arena."""
        source = self.source or self.name

        def fail(field_path: str, message: str) -> ArenaError:
            return ArenaError(f"{source}: field '{field_path}': {message}")

        validate_geometry(self, fail)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Arena):
            return NotImplemented
        return self.to_dict() == other.to_dict()
