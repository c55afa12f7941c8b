"""Where a robot's sensors are: one :class:`SensorPlacement` per sensor port in use.

A robot file lists them as an array of tables (any modelled kind on any of S1..S4):

.. code-block:: toml

    [[sensors]]
    port = "S1"          # or 1..4, as printed on the brick
    kind = "light"       # a kind of the device table: touch, ultrasonic, light, sound
    x_cm = 8.0           # body frame: ahead of the axle
    y_cm = 2.0           # to the robot's left
    active = 1           # kind-specific fields (here: the light sensor's LED)

A file with ``[[sensors]]`` describes all its sensors; without it the robot has the course's
wiring from the flat keys (``left_bumper``, ``right_bumper``, ``ultrasonic``,
``light_sensor_port``). Which kinds exist and which fields each takes is the device table's
business (:mod:`nxtsim.sim.devices`): this module checks only what every placement has.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from nxtsim.errors import RobotConfigError

__all__ = ["SensorPlacement", "parse_sensor_tables", "PLACEMENT_X_CM", "PLACEMENT_Y_CM"]

PLACEMENT_X_CM = (-40.0, 40.0)  #: x_cm allowed (a LEGO robot is a few tens of cm across)
PLACEMENT_Y_CM = (-20.0, 20.0)  #: y_cm allowed
_COMMON = ("port", "kind", "x_cm", "y_cm")
MAX_SENSORS = 4  # S1..S4


@dataclass(frozen=True)
class SensorPlacement:
    """One sensor: its port (S1 = 0 .. S4 = 3), kind, position on the robot (body frame, cm) and
    the kind-specific fields as ``(name, value)`` pairs."""

    port: int
    kind: str
    x_cm: float = 0.0
    y_cm: float = 0.0
    options: tuple[tuple[str, Any], ...] = ()
    source: str = field(default="robot", compare=False)  # names the table in error messages

    def option(self, name: str, default: Any = None) -> Any:
        """The kind-specific field ``name``, or ``default``."""
        return dict(self.options).get(name, default)

    def table(self) -> dict[str, Any]:
        """The ``[[sensors]]`` table this placement reads from (what run.json and
        :func:`parse_sensor_tables` take back)."""
        return {"port": f"S{self.port + 1}", "kind": self.kind, "x_cm": self.x_cm,
                "y_cm": self.y_cm, **dict(self.options)}  # fmt: skip


def _port(value: Any, where: str) -> int:
    if isinstance(value, str) and value.upper() in ("S1", "S2", "S3", "S4"):
        return int(value[1]) - 1
    if isinstance(value, int) and not isinstance(value, bool) and 1 <= value <= 4:
        return value - 1
    raise RobotConfigError(
        f'{where}: port = {value!r} is not a sensor port: use "S1".."S4" or 1..4'
    )


def _number(table: dict, name: str, bounds: tuple[float, float], where: str) -> float:
    value = table.get(name, 0.0)
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise RobotConfigError(f"{where}: {name} must be a number of cm, got {value!r}")
    if not bounds[0] <= value <= bounds[1]:
        raise RobotConfigError(
            f"{where}: {name} = {value!r} is out of range: allowed {bounds[0]:g} to "
            f"{bounds[1]:g} (a LEGO robot is a few tens of cm across)"
        )
    return float(value)


def parse_sensor_tables(value: Any, source: str) -> tuple[SensorPlacement, ...]:
    """The ``[[sensors]]`` array of a robot file, checked: each a table with a port (no port
    twice), a kind (a string; the device table checks it), optional x_cm/y_cm in range."""
    if not isinstance(value, list) or not all(isinstance(t, dict) for t in value):
        raise RobotConfigError(
            f"{source}: 'sensors' must be an array of tables ([[sensors]] with port, kind, "
            f"x_cm, y_cm), got {value!r}"
        )
    if len(value) > MAX_SENSORS:
        raise RobotConfigError(f"{source}: {len(value)} [[sensors]] tables: the NXT has 4 ports")
    placements: list[SensorPlacement] = []
    seen: dict[int, str] = {}
    for n, table in enumerate(value, 1):
        where = f"{source} [[sensors]] #{n}"
        if "port" not in table or "kind" not in table:
            raise RobotConfigError(f"{where}: needs port and kind (e.g. port = \"S1\", kind = "
                                   "\"light\")")  # fmt: skip
        port = _port(table["port"], where)
        kind = table["kind"]
        if not isinstance(kind, str) or not kind:
            raise RobotConfigError(f'{where}: kind must be a name such as "light", got {kind!r}')
        if port in seen:
            raise RobotConfigError(
                f"{where}: port S{port + 1} is already the {seen[port]} sensor's: one device a port"
            )
        seen[port] = kind
        x = _number(table, "x_cm", PLACEMENT_X_CM, where)
        y = _number(table, "y_cm", PLACEMENT_Y_CM, where)
        options = tuple(sorted((k, v) for k, v in table.items() if k not in _COMMON))
        for k, v in options:
            if not isinstance(v, int | float | str):
                raise RobotConfigError(f"{where}: {k} must be a number or a name, got {v!r}")
        placements.append(SensorPlacement(port, kind, x, y, options, source=where))
    return tuple(placements)
