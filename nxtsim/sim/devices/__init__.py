"""The device table: the NXT's motors, battery and sensors, one module each.

Actuators and power: :mod:`~nxtsim.sim.devices.motor` (servo with encoder) and
:mod:`~nxtsim.sim.devices.battery`. Sensors, each a :class:`~nxtsim.sim.devices.base.Sensor`
registered in :data:`SENSOR_KINDS`: :mod:`~nxtsim.sim.devices.touch`,
:mod:`~nxtsim.sim.devices.ultrasonic`, :mod:`~nxtsim.sim.devices.light`.

A new sensor is one new module (its model, what it reads from the world, its LCP encoding and its
drawing) plus one entry in :data:`SENSOR_KINDS`, and the RobotSpec key that wires it to a port.
The world builds a :class:`SensorTable` from the robot's wiring; the Brick API, the emulator and
the viewer all look sensors up there by port.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from nxtsim.errors import RobotConfigError
from nxtsim.robot.firmware import MODE_MASK, SensorMode, SensorType, scale
from nxtsim.robot.ports import sensor_name
from nxtsim.robot.spec import RobotSpec
from nxtsim.sim.devices.base import InputValues, Mark, RngFor, Sensor, open_port_values
from nxtsim.sim.devices.battery import Battery
from nxtsim.sim.devices.light import LightSensor
from nxtsim.sim.devices.motor import MODE_BRAKE, MODE_COAST, MODE_ON, Motor
from nxtsim.sim.devices.sound import SoundField, SoundSensor
from nxtsim.sim.devices.touch import TouchSensor
from nxtsim.sim.devices.ultrasonic import US_NO_ECHO, Ultrasonic

if TYPE_CHECKING:
    from nxtsim.sim.world import World

__all__ = [
    "SENSOR_KINDS",
    "SensorTable",
    "Sensor",
    "InputValues",
    "Mark",
    "Motor",
    "Battery",
    "TouchSensor",
    "Ultrasonic",
    "LightSensor",
    "SoundSensor",
    "SoundField",
    "US_NO_ECHO",
    "MODE_ON",
    "MODE_BRAKE",
    "MODE_COAST",
    "device_marks",
    "mode_note",
    "wiring_text",
]

#: every kind of sensor the simulator knows, in the order they are attached and drawn
SENSOR_KINDS: tuple[type[Sensor], ...] = (TouchSensor, Ultrasonic, LightSensor, SoundSensor)


class SensorTable:
    """The sensors of one robot, by port (S1 = 0 .. S4 = 3)."""

    def __init__(self, spec: RobotSpec, world: World, rng_for: RngFor):
        self.spec = spec
        self.by_port: dict[int, Sensor] = {}
        check_placements(spec)
        for kind in SENSOR_KINDS:
            for device in kind.attach(spec, world, rng_for):
                self.by_port[device.port] = device

    def get(self, port: int) -> Sensor | None:
        """The sensor on ``port``, or None."""
        return self.by_port.get(port)

    def first(self, kind: type[Sensor]) -> Sensor | None:
        """The first sensor of ``kind`` (by port), or None."""
        return next((d for _, d in sorted(self.by_port.items()) if isinstance(d, kind)), None)

    def mismatch(self, port: int, sensor_type: int) -> str | None:
        """Why a port set to ``sensor_type`` reads nothing real (None when its device answers
        that type): the words of the warning the emulator and the VM give."""
        device = self.by_port.get(port)
        if device is not None and sensor_type in device.SENSOR_TYPES:
            return None
        wanted = kind_of_type(sensor_type)
        has = f"the {device.KIND} sensor" if device is not None else "nothing"
        return (
            f"set up as {wanted} ({type_name(sensor_type)}), but the robot has {has} there "
            "(not modelled: the port reads as an open input)"
        )

    def input_values(self, port: int, sensor_type: int, sensor_mode: int) -> InputValues:
        """GETINPUTVALUES of ``port`` set to ``sensor_type``/``sensor_mode`` (any port 0..3)."""
        device = self.by_port.get(port)
        if device is None:
            return open_port_values(sensor_type, sensor_mode)
        return device.input_values(sensor_type, sensor_mode)


def kind_named(name: str) -> type[Sensor] | None:
    """The device class of kind ``name`` ("light"), or None."""
    return next((k for k in SENSOR_KINDS if k.KIND == name), None)


def check_placements(spec: RobotSpec) -> None:
    """RobotConfigError naming the ``[[sensors]]`` table whose kind is not in the device table
    or whose kind-specific fields its device does not take."""
    for placement in spec.placements:
        kind = kind_named(placement.kind)
        if kind is None:
            kinds = ", ".join(k.KIND for k in SENSOR_KINDS)
            raise RobotConfigError(
                f"{placement.source}: kind {placement.kind!r} is not a modelled sensor: use one of "
                f"{kinds}"
            )
        kind.check(placement)


def mode_note(sensor_mode: int) -> str | None:
    """None for a sensor mode whose scaled value is modelled (RAW, BOOLEAN, PCTFULLSCALE); else
    the words of the warning (the counting and conversion modes report the normalised value)."""
    if scale(sensor_mode, 0) is not None:
        return None
    try:
        name = SensorMode(sensor_mode & MODE_MASK).name
    except ValueError:
        name = f"{sensor_mode:#04x}"
    return f"sensor mode {name} is not modelled (the scaled value reads the normalised value)"


def type_name(sensor_type: int) -> str:
    """The firmware's name of a sensor type (``LIGHT_ACTIVE``), or its number."""
    try:
        return SensorType(sensor_type).name
    except ValueError:
        return f"type {sensor_type:#04x}"


def kind_of_type(sensor_type: int) -> str:
    """The kind of device a sensor type asks for ("a light sensor"), from the device table."""
    for kind in SENSOR_KINDS:
        if sensor_type in kind.SENSOR_TYPES:
            return f"a {kind.KIND} sensor"
    return "a sensor nxtsim does not model"


def wiring_text(spec: RobotSpec) -> str:
    """The robot's sensors in words: ``touch on S3, touch on S2, ultrasonic on S4``."""
    parts = [f"{p.kind} on {sensor_name(p.port)}" for p in spec.placements]
    return ", ".join(parts) or "no sensors"


def device_marks(spec: RobotSpec) -> list[Mark]:
    """What the viewer draws of the robot's sensors (body frame), from its wiring alone."""
    return [m for kind in SENSOR_KINDS if kind.ports(spec) for m in kind.marks(spec)]
