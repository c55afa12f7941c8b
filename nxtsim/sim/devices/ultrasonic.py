"""The LEGO ultrasonic sensor (9846): an I2C device on a 9 V low-speed port, read in cm.

Its model is :class:`Ultrasonic`; it reads the world by casting rays (:meth:`World.cast_rays`).
On a real brick it is set up as ``LOWSPEED_9V`` and read through I2C at address 0x02, register
0x42 (the distance in cm); :data:`US_NO_ECHO` is what it reports when no echo comes back.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from nxtsim.robot.brick import US_DISTANCE_QUERY, US_DISTANCE_REGISTER, US_I2C_ADDRESS, US_NO_ECHO
from nxtsim.robot.firmware import SensorType
from nxtsim.robot.placement import SensorPlacement
from nxtsim.robot.spec import RobotSpec
from nxtsim.sim.devices.base import Mark, RngFor, Sensor

if TYPE_CHECKING:
    from nxtsim.sim.world import World

__all__ = [
    "Ultrasonic",
    "US_NO_ECHO",
    "US_I2C_ADDRESS",
    "US_DISTANCE_REGISTER",
    "US_DISTANCE_QUERY",
    "SENSOR_TYPE_LOWSPEED_9V",
    "US_INFO_REGISTERS",
]

SENSOR_TYPE_LOWSPEED_9V = SensorType.LOWSPEED_9V  # LCP sensor type: an I2C sensor at 9 V
#: the sensor's read-only registers: version, product id, sensor type, measurement units
US_INFO_REGISTERS = {0x00: b"V1.0", 0x08: b"LEGO", 0x10: b"Sonar", 0x14: b"10E-2m"}
RAY_MARGIN_CM = 60.0  # rays reach this far past the range, so an echo just beyond reads 255


class Ultrasonic(Sensor):
    """The LEGO ultrasonic sensor: a fan of rays, incidence-limited echoes, bias, noise, 20 Hz hold.

    ``measure`` takes the true distances and incidence angles of the rays (cast by the world) and
    returns integer cm: the nearest echo whose incidence the sensor hears, as ``gain * d + offset``
    plus Gaussian noise; :data:`US_NO_ECHO` when nothing answers, past its range, or on a rare
    dropout; an unreliable value under ~6 cm (docs/physics.md).
    """

    KIND = "ultrasonic"
    READ_WITH = "sensor_us"
    SENSOR_TYPE = SENSOR_TYPE_LOWSPEED_9V
    SENSOR_TYPES = (SensorType.LOWSPEED_9V, SensorType.LOWSPEED)
    NO_ECHO = US_NO_ECHO  # cm

    def __init__(self, placement: SensorPlacement, world: World, rng_for: RngFor):
        super().__init__(placement, world, rng_for)
        spec = world.spec
        self.spec = spec
        # the sonar draws from the world's physics stream, as it always has (same seed, same log)
        self.rng: np.random.Generator = world.rng
        half = math.radians(spec.sonar_cone_deg) / 2
        n = spec.sonar_rays
        #: the rays' directions off the heading, rad
        self.ray_angles = np.array(
            [(-half + 2 * half * i / (n - 1)) if n > 1 else 0.0 for i in range(n)]
        )
        self.cos_max_incidence = math.cos(math.radians(spec.sonar_max_incidence_deg))
        self.origin = (placement.x_cm, placement.y_cm)  # the rays' start, cm
        self.reach_cm = spec.sonar_range_cm + RAY_MARGIN_CM  # how far the rays are cast, cm
        self.last_sample_ms: float | None = None
        self.held = self.NO_ECHO

    @classmethod
    def marks(cls, spec: RobotSpec) -> list[Mark]:
        marks = []
        for p in cls.placements(spec):  # the two "eyes" on top of the brick
            sx, sy = p.x_cm, p.y_cm
            box = ((sx - 0.8, sy - 2.5), (sx + 0.8, sy - 2.5), (sx + 0.8, sy + 2.5),
                   (sx - 0.8, sy + 2.5))  # fmt: skip
            marks.append(Mark("sonar", box))
        return marks

    def sample_ms(self, now_ms: float) -> float:
        """The start (ms) of the ~20 Hz sample period ``now_ms`` falls in."""
        period = self.spec.sonar_period_ms
        return (now_ms // period) * period

    def due(self, now_ms: float) -> bool:
        """True if the sensor has a new reading at ``now_ms`` (a new sample period began)."""
        return self.last_sample_ms is None or self.sample_ms(now_ms) > self.last_sample_ms

    def read(self) -> int:
        """The reading now (cm, :data:`US_NO_ECHO` = no echo), held between its samples."""
        world = self.world
        now = world.time_ms
        if not self.due(now):
            return self.held
        hits = world.cast_rays(self.origin, self.ray_angles, self.reach_cm)
        return self.measure(hits, self.sample_ms(now))

    def measure(self, echoes: list[tuple[float, float]], now_ms: float) -> int:
        """A new reading from ``echoes``: (distance cm, cos of incidence) per ray that hit."""
        s = self.spec
        heard = [d for d, cos_inc in echoes if cos_inc >= self.cos_max_incidence]
        rng = self.rng
        u = rng.random(2).tolist()
        if not heard or u[0] < s.sonar_dropout:
            value = self.NO_ECHO
        else:
            d = min(heard)
            if d > s.sonar_range_cm:
                value = self.NO_ECHO
            elif d < s.sonar_min_cm:
                # too close: the echo merges with the ping; the firmware reports junk
                value = self.NO_ECHO if u[1] < 0.5 else int(s.sonar_min_cm + rng.integers(0, 3))
            else:
                reading = (
                    s.sonar_gain * d + s.sonar_offset_cm + s.sonar_sigma_cm * rng.standard_normal()
                )
                value = max(0, min(self.NO_ECHO - 1, int(round(reading))))
        self.held = value
        self.last_sample_ms = now_ms
        return value
