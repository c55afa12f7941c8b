"""The LEGO touch sensor (9843): a switch on an analog port, here one per half of the bumper bar.

What it reads from the world is :meth:`World.bumpers` (the contact impulses along the plungers'
axis). On a real brick it is set up as ``SWITCH`` in ``BOOLEAN`` mode: the raw ADC value drops to
~183 counts when the switch closes and stays at full scale (1023) when it is open.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from nxtsim.robot.firmware import TOUCH_RAW_PRESSED, TOUCH_RAW_RELEASED, SensorType
from nxtsim.robot.placement import SensorPlacement
from nxtsim.sim.devices.base import (
    SENSOR_MODE_BOOLEAN,
    InputValues,
    RngFor,
    Sensor,
    firmware_values,
)

if TYPE_CHECKING:
    from nxtsim.sim.world import World

__all__ = [
    "TouchSensor",
    "SENSOR_TYPE_SWITCH",
    "SENSOR_MODE_BOOLEAN",
    "TOUCH_RAW_PRESSED",
    "TOUCH_RAW_RELEASED",
]

SENSOR_TYPE_SWITCH = SensorType.SWITCH  # LCP sensor type of the touch sensor


class TouchSensor(Sensor):
    """One bumper switch: 1 pressed, 0 released (NXC ``Sensor`` of a ``SENSOR_TOUCH`` port)."""

    KIND = "touch"
    SENSOR_TYPE = SENSOR_TYPE_SWITCH
    SENSOR_MODE = SENSOR_MODE_BOOLEAN
    SENSOR_TYPES = (SensorType.SWITCH,)

    #: which half of the bumper bar presses it
    OPTIONS = {"side": ("left", "right")}

    def __init__(self, placement: SensorPlacement, world: World, rng_for: RngFor):
        super().__init__(placement, world, rng_for)
        #: 0 for the left bumper switch, 1 for the right one
        self.side = 0 if placement.option("side", "left") == "left" else 1

    def read(self) -> int:
        return self.world.bumpers()[self.side]

    def input_values(self, sensor_type: int, sensor_mode: int) -> InputValues:
        pressed = sensor_type in self.SENSOR_TYPES and bool(self.read())
        raw = TOUCH_RAW_PRESSED if pressed else TOUCH_RAW_RELEASED
        return firmware_values(sensor_type, sensor_mode, raw)
