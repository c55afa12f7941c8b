"""The LEGO NXT light sensor (9844): a photo-transistor and a red LED, looking down at the floor.

It reads the floor's reflectance (:meth:`nxtsim.arena.Arena.reflectance_at`, 0..1) under a spot
``light_spot_cm`` wide at ``(light_x_cm, light_y_cm)`` in the body frame, averaged over the spot.
The reading is linear in that reflectance, with Gaussian noise:

- active (LED on, ``light_active = 1``; NXC ``SetSensorLight``, LCP type ``LIGHT_ACTIVE``):
  ``light_dark_pct + light_gain_pct * reflectance``;
- ambient (LED off, LCP type ``LIGHT_INACTIVE``): ``light_ambient_dark_pct +
  light_ambient_gain_pct * reflectance`` (the room's light reflected by the floor).

On the brick the sensor is an analog input, 10-bit: the more light, the *lower* the raw count.
The firmware (``c_input.c`` of the LEGO NXT firmware, ``LIGHT_ACTIVE``/``LIGHT_INACTIVE``)
normalises it, inverted, over the sensor's span of raw counts 200..900 (0.8..4.4 V):
``normalized = 1023 - min(1023, (raw - 200) * 100 // 68)``, and its percent mode
(``PCTFULLSCALE``, what NXC's ``Sensor()`` returns for a light sensor) is
``normalized * 100 // 1023``. The simulation goes the same way: percent -> raw count -> the
firmware's integers, so that the emulator's GETINPUTVALUES and ``brick.sensor(port)`` agree.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from nxtsim.robot.firmware import LIGHT_SPAN, SensorMode, SensorType, normalize
from nxtsim.robot.placement import SensorPlacement
from nxtsim.robot.spec import RobotSpec
from nxtsim.sim.devices.base import MAX_RAW, InputValues, Mark, RngFor, Sensor, firmware_values
from nxtsim.sim.devices.base import raw_of_percent as raw_for_span

if TYPE_CHECKING:
    from nxtsim.sim.world import World

__all__ = [
    "LightSensor",
    "SENSOR_TYPE_LIGHT_ACTIVE",
    "SENSOR_TYPE_LIGHT_INACTIVE",
    "SENSOR_MODE_PCTFULLSCALE",
    "percent_of_raw",
    "normalized_of_raw",
    "raw_of_percent",
]

SENSOR_TYPE_LIGHT_ACTIVE = SensorType.LIGHT_ACTIVE  # LCP sensor type: its LED on
SENSOR_TYPE_LIGHT_INACTIVE = SensorType.LIGHT_INACTIVE  # LED off (ambient light)
SENSOR_MODE_PCTFULLSCALE = SensorMode.PCTFULLSCALE  # scaled = 0..100 %
#: the firmware's light sensor span: zero at 800 mV, 5000 mV / 1023 counts taken as 4 (integers)
LIGHT_ZERO_RAW = LIGHT_SPAN.zero  # raw counts (200)
LIGHT_PCT_DYN = LIGHT_SPAN.pct_dyn  # (900 - 200) counts as a percent of 1023 (68)
SPOT_RING_POINTS = 6  # points on the spot's rim averaged with its centre


def raw_of_percent(percent: float) -> int:
    """The raw ADC count (0..1023) at which the firmware reads ``percent``: more light, fewer."""
    return raw_for_span(percent, LIGHT_SPAN)


def normalized_of_raw(raw: int) -> int:
    """The firmware's normalized value (0..1023, more light, higher) of a raw count."""
    return normalize(SensorType.LIGHT_ACTIVE, raw)


def percent_of_raw(raw: int) -> int:
    """The firmware's percent (``PCTFULLSCALE`` mode), 0..100, of a raw count."""
    return normalized_of_raw(raw) * 100 // MAX_RAW


class LightSensor(Sensor):
    """The light sensor on ``light_sensor_port``: ``brick.sensor(port)`` is the light in percent."""

    KIND = "light"
    SENSOR_TYPE = SENSOR_TYPE_LIGHT_ACTIVE  # SerialBrick's setup: LED on, as NXC SetSensorLight
    SENSOR_MODE = SENSOR_MODE_PCTFULLSCALE
    SENSOR_TYPES = (SensorType.LIGHT_ACTIVE, SensorType.LIGHT_INACTIVE)

    #: 1: LED on (reflected light, NXC SetSensorLight), 0: LED off (ambient)
    OPTIONS = {"active": (0, 1)}

    @classmethod
    def lcp_setup(cls, placement: SensorPlacement) -> tuple[int, int]:
        """LIGHT_ACTIVE (LED on, NXC ``SetSensorLight``) or, with ``active = 0``, LIGHT_INACTIVE."""
        active = placement.option("active", 1)
        kind = SENSOR_TYPE_LIGHT_ACTIVE if active else SENSOR_TYPE_LIGHT_INACTIVE
        return int(kind), int(cls.SENSOR_MODE)

    def __init__(self, placement: SensorPlacement, world: World, rng_for: RngFor):
        super().__init__(placement, world, rng_for)
        spec = world.spec
        self.spec = spec
        first = self.placements(spec)[0].port == placement.port
        # the first light sensor keeps the stream it always had (same seed, same log)
        self.rng: np.random.Generator = rng_for(
            "light-sensor" if first else f"light-sensor-S{placement.port + 1}"
        )
        self.active = bool(placement.option("active", spec.light_active))
        r = spec.light_spot_cm / 2
        cx, cy = placement.x_cm, placement.y_cm
        angles = [2 * math.pi * k / SPOT_RING_POINTS for k in range(SPOT_RING_POINTS)]
        ring = [(cx + r * math.cos(a), cy + r * math.sin(a)) for a in angles]
        self.spot = [(cx, cy), *ring]  # body frame, cm

    @classmethod
    def marks(cls, spec: RobotSpec) -> list[Mark]:
        h = 1.0  # the sensor's 2 x 2 cm housing
        return [
            Mark("light", ((x - h, y - h), (x + h, y - h), (x + h, y + h), (x - h, y + h)))
            for x, y in ((p.x_cm, p.y_cm) for p in cls.placements(spec))
        ]

    def reflectance(self) -> float:
        """The floor's reflectance (0..1) averaged over the spot under the sensor now."""
        world = self.world
        floor = world.arena.reflectance_at
        return sum(floor(world.to_world(p)) for p in self.spot) / len(self.spot)

    def percent(self, active: bool) -> float:
        """The light level (%) the photo-transistor sees now, with noise, before the ADC."""
        s = self.spec
        r = self.reflectance()
        if active:
            level = s.light_dark_pct + s.light_gain_pct * r
        else:
            level = s.light_ambient_dark_pct + s.light_ambient_gain_pct * r
        if s.light_sigma_pct > 0:
            level += s.light_sigma_pct * self.rng.standard_normal()
        return level

    def read(self) -> int:
        """The light in percent, 0..100 (NXC ``Sensor()`` of a light sensor port)."""
        return percent_of_raw(raw_of_percent(self.percent(self.active)))

    def input_values(self, sensor_type: int, sensor_mode: int) -> InputValues:
        if sensor_type not in self.SENSOR_TYPES:
            return super().input_values(sensor_type, sensor_mode)
        raw = raw_of_percent(self.percent(sensor_type == SENSOR_TYPE_LIGHT_ACTIVE))
        return firmware_values(sensor_type, sensor_mode, raw)
