"""What every sensor of the device table is: a port, a reading, its brick encoding, its drawing.

A sensor is one module under :mod:`nxtsim.sim.devices`: a subclass of :class:`Sensor` that says

- which ports the robot's wiring gives it (:meth:`Sensor.ports`, from the RobotSpec),
- what it reads from the world and returns through the Brick API (:meth:`Sensor.read`, called by
  ``brick.sensor(port)`` or ``brick.sensor_us(port)`` as :attr:`Sensor.READ_WITH` says),
- its encoding on a real brick: the LCP sensor type and mode SerialBrick configures
  (SETINPUTMODE) and the GETINPUTVALUES fields the emulator answers (:meth:`Sensor.input_values`),
- how the viewer draws it on the robot (:meth:`Sensor.marks`, body-frame polygons).

Registering it is one line in :data:`nxtsim.sim.devices.SENSOR_KINDS`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np

from nxtsim.errors import RobotConfigError
from nxtsim.robot.firmware import AD_MAX, AnalogSpan, SensorMode, normalize, scale
from nxtsim.robot.placement import SensorPlacement
from nxtsim.robot.spec import RobotSpec

if TYPE_CHECKING:  # the world imports the device table, not the other way round
    from nxtsim.sim.world import World

__all__ = [
    "Sensor",
    "InputValues",
    "Mark",
    "RngFor",
    "open_port_values",
    "firmware_values",
    "raw_of_percent",
    "SENSOR_MODE_RAW",
    "SENSOR_MODE_BOOLEAN",
    "MAX_RAW",
]

#: an independent random stream per purpose ("light-sensor", ...), see ``child_rng``
RngFor = Callable[[str], np.random.Generator]

SENSOR_MODE_RAW = SensorMode.RAW  # scaled = the normalized value
SENSOR_MODE_BOOLEAN = SensorMode.BOOLEAN  # scaled = 1 or 0
MAX_RAW = AD_MAX  # the brick's 10-bit analog input: raw counts 0..1023


@dataclass(frozen=True)
class InputValues:
    """The GETINPUTVALUES fields of one sensor port (LEGO direct commands, LCP)."""

    sensor_type: int
    sensor_mode: int
    raw: int  # raw ADC counts, 0..1023
    normalized: int  # the firmware's normalized value, 0..1023
    scaled: int  # what NXC's Sensor() returns for the configured type and mode


@dataclass(frozen=True)
class Mark:
    """A piece of a device as the viewer draws it: a body-frame polygon (cm) in a named colour."""

    color: str  # a key of nxtsim.ui.drawing.COLORS
    polygon: tuple[tuple[float, float], ...]


class Sensor:
    """One sensor on one port of the brick; subclasses are the device modules."""

    KIND: ClassVar[str] = ""  # "touch", "ultrasonic", "light": named in error messages
    READ_WITH: ClassVar[str] = "sensor"  # the Brick method that reads it
    SENSOR_TYPE: ClassVar[int] = 0x00  # the LCP sensor type SerialBrick sets (SETINPUTMODE)
    SENSOR_MODE: ClassVar[int] = SENSOR_MODE_RAW  # and the mode
    #: every sensor type a program may set this device's port to and read it (SETIN, SETINPUTMODE)
    SENSOR_TYPES: ClassVar[tuple[int, ...]] = ()

    #: the kind-specific fields of a ``[[sensors]]`` table: name -> the values allowed (a
    #: tuple of names or numbers) or a (low, high) range of numbers as a list
    OPTIONS: ClassVar[dict[str, tuple | list]] = {}

    def __init__(self, placement: SensorPlacement, world: World, rng_for: RngFor):
        self.placement = placement
        self.port = placement.port
        self.world = world

    @classmethod
    def lcp_setup(cls, placement: Any) -> tuple[int, int]:
        """The LCP sensor type and mode SerialBrick sets (SETINPUTMODE) for this placement of
        the device on a real brick (a device whose type depends on its fields overrides it)."""
        return int(cls.SENSOR_TYPE), int(cls.SENSOR_MODE)

    @classmethod
    def placements(cls, spec: RobotSpec) -> list[SensorPlacement]:
        """This kind's sensors in ``spec`` (its ``[[sensors]]`` or its flat wiring)."""
        return [p for p in spec.placements if p.kind == cls.KIND]

    @classmethod
    def ports(cls, spec: RobotSpec) -> tuple[int, ...]:
        """The sensor ports (S1 = 0 .. S4 = 3) this kind occupies in ``spec``'s wiring."""
        return tuple(p.port for p in cls.placements(spec))

    @classmethod
    def check(cls, placement: SensorPlacement) -> None:
        """RobotConfigError naming the table for a kind-specific field this kind does not take
        or a value it does not allow."""
        for name, value in placement.options:
            if name not in cls.OPTIONS:
                allowed = ", ".join(["port", "kind", "x_cm", "y_cm", *cls.OPTIONS])
                raise RobotConfigError(
                    f"{placement.source}: a {cls.KIND} sensor has no field {name!r} "
                    f"(its fields: {allowed})"
                )
            ok = cls.OPTIONS[name]
            inside = (isinstance(value, int | float) and not isinstance(value, bool)
                      and ok[0] <= value <= ok[1]) if isinstance(ok, list) else value in ok  # fmt: skip
            if not inside:
                say = (
                    f"{ok[0]:g} to {ok[1]:g}"
                    if isinstance(ok, list)
                    else " or ".join(map(repr, ok))
                )
                raise RobotConfigError(
                    f"{placement.source}: {name} = {value!r} is not allowed for a {cls.KIND} "
                    f"sensor: use {say}"
                )

    @classmethod
    def attach(cls, spec: RobotSpec, world: World, rng_for: RngFor) -> list[Sensor]:
        """One device per placement of this kind, reading ``world``."""
        return [cls(p, world, rng_for) for p in cls.placements(spec)]

    @classmethod
    def marks(cls, spec: RobotSpec) -> list[Mark]:
        """What the viewer draws of this kind on the robot (none by default)."""
        return []

    def read(self) -> int:
        """The value the Brick API returns now."""
        raise NotImplementedError

    def input_values(self, sensor_type: int, sensor_mode: int) -> InputValues:
        """The GETINPUTVALUES answer of a brick whose port was set to ``sensor_type``/``mode``."""
        return open_port_values(sensor_type, sensor_mode)


def firmware_values(sensor_type: int, sensor_mode: int, raw: int) -> InputValues:
    """The input module's fields for ``raw`` ADC counts on a port set to ``sensor_type`` and
    ``sensor_mode``, as firmware 1.29 computes them (:func:`nxtsim.robot.firmware.normalize`,
    :func:`~nxtsim.robot.firmware.scale`); a mode that counts edges or converts to degrees is not
    modelled and reports the normalized value."""
    normalized = normalize(sensor_type, raw)
    scaled = scale(sensor_mode, normalized)
    return InputValues(sensor_type, sensor_mode, raw, normalized,
                       normalized if scaled is None else scaled)  # fmt: skip


def raw_of_percent(percent: float, span: AnalogSpan) -> int:
    """The raw ADC count (0..1023) at which the firmware reads ``percent`` of full scale on an
    inverted analog sensor of ``span`` (light, sound): more signal, fewer counts."""
    inverted = MAX_RAW - percent * MAX_RAW / 100.0  # what the firmware inverts back
    raw = span.zero + inverted * span.pct_dyn / 100.0
    return max(0, min(MAX_RAW, int(round(raw))))


def open_port_values(sensor_type: int, sensor_mode: int) -> InputValues:
    """GETINPUTVALUES of a port with nothing on it that loads it: raw full scale (1023), then
    what the firmware makes of that for the type and mode (a light port reads 0 %)."""
    return firmware_values(sensor_type, sensor_mode, MAX_RAW)
