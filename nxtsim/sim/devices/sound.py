"""The LEGO NXT sound sensor (9845) and the sound field it hears.

**The field** (:class:`SoundField`, one per world) is the arena's ambient level
(``ambient_sound_db``, dB SPL) plus what sounds now: the tones the robot plays (NXC
``PlayTone``, LCP PLAYTONE) and scripted events (``--events "5.0:clap"``). Levels add as energies,
``L = 10 log10(sum 10^(L_i / 10))``. The A-weighted level (dBA) weights a tone by the standard
A-curve at its frequency (IEC 61672) and a broadband source by a fixed offset. The field is the
same everywhere on the robot: the sensor's position on the robot is drawn, not heard.

**The sensor** turns a level into the percent the firmware reports. LEGO documents the readings
as ranges: 4-5 % a silent living room, 5-10 % someone talking at a distance, 10-30 % a normal
conversation close by or music, 30-100 % shouting or loud music, 90 dB full scale. The estimate
``percent = 100 x 10^((L - 90) / 43)`` passes through those ranges (35 dB: 5 %, 60 dB: 20 %,
80 dB: 59 %). The firmware (``c_input.c``) takes the raw count over the sound sensor's span
(650..4980 mV: 162 counts, 83 %) and inverts it, like the light sensor's, so the simulation goes
percent -> raw count -> the firmware's integers (types SOUND_DB and SOUND_DBA; docs/physics.md,
"Sound sensor", has the figures and their sources).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from nxtsim.errors import RunError
from nxtsim.robot.firmware import SOUND_SPAN, SensorMode, SensorType
from nxtsim.robot.placement import SensorPlacement
from nxtsim.robot.spec import RobotSpec
from nxtsim.sim.devices.base import (
    InputValues,
    Mark,
    RngFor,
    Sensor,
    firmware_values,
    raw_of_percent,
)

if TYPE_CHECKING:
    from nxtsim.sim.world import World

__all__ = [
    "SoundSensor",
    "SoundField",
    "SoundEvent",
    "SOUND_EVENTS",
    "parse_events",
    "a_weighting_db",
    "percent_of_db",
]

FULL_SCALE_DB = 90.0  # LEGO: the sensor reads up to about 90 dB
DB_PER_DECADE = 43.0  # the estimate's slope: fits LEGO's published ranges (see above)
AMBIENT_A_OFFSET_DB = -6.0  # room noise is mostly low frequencies: dBA about 6 below dB
TONE_DB = 70.0  # the brick's own speaker at the sensor, a few cm away (estimate 65-80)
SIGMA_PCT = 0.5  # noise of one reading, %


@dataclass(frozen=True)
class SoundEvent:
    """A sound from ``start_ms`` for ``duration_ms``: ``level_db`` SPL at the robot; a tone of
    ``frequency_hz``, or broadband (None) whose A-weighted level is ``a_offset_db`` lower."""

    start_ms: float
    duration_ms: float
    level_db: float
    frequency_hz: float | None = None
    a_offset_db: float = 0.0


#: the scripted events ``--events`` knows: (level dB SPL at the robot, duration ms, tone Hz or
#: None, dBA offset of a broadband one); estimates, docs/physics.md
SOUND_EVENTS: dict[str, tuple[float, float, float | None, float]] = {
    "clap": (90.0, 100.0, None, -1.0),  # hands clapped about 1 m away
    "shout": (85.0, 800.0, None, -1.0),
    "whistle": (80.0, 600.0, 2500.0, 0.0),
    "talk": (62.0, 1500.0, None, -2.0),  # a conversation close by
}


def a_weighting_db(frequency_hz: float) -> float:
    """The A-weighting (dB) at ``frequency_hz`` (IEC 61672: 0 dB at 1 kHz, -19 dB at 100 Hz)."""
    f2 = frequency_hz * frequency_hz
    num = 12194.0**2 * f2 * f2
    den = (f2 + 20.6**2) * math.sqrt((f2 + 107.7**2) * (f2 + 737.9**2)) * (f2 + 12194.0**2)
    return 20.0 * math.log10(num / den) + 2.0


def percent_of_db(level_db: float) -> float:
    """The sensor's reading (%, before the ADC) at ``level_db`` (the estimate above)."""
    return min(100.0, 100.0 * 10.0 ** ((level_db - FULL_SCALE_DB) / DB_PER_DECADE))


def parse_events(text: str | None) -> list[tuple[float, str]]:
    """``"5.0:clap,12:shout"`` as [(5.0, "clap"), (12.0, "shout")] (seconds of brick time);
    RunError naming the item and the kinds allowed."""
    if not text:
        return []
    events = []
    for item in text.split(","):
        at, _, kind = item.strip().partition(":")
        try:
            seconds = float(at)
        except ValueError:
            seconds = float("nan")
        if not math.isfinite(seconds) or seconds < 0 or kind not in SOUND_EVENTS:
            raise RunError(
                f"--events item {item.strip()!r}: use SECONDS:KIND with SECONDS >= 0 and KIND "
                f"one of {', '.join(SOUND_EVENTS)} (e.g. --events 5.0:clap,12:shout)"
            )
        events.append((seconds, kind))
    return events


class SoundField:
    """What a microphone on the robot hears: the room plus the sounds that are on now."""

    def __init__(self, ambient_db: float):
        self.ambient_db = float(ambient_db)
        self.events: list[SoundEvent] = []

    def schedule(self, at_s: float, kind: str) -> None:
        """A scripted event of ``kind`` (a key of :data:`SOUND_EVENTS`) at ``at_s`` brick s."""
        level, duration, freq, offset = SOUND_EVENTS[kind]
        self.events.append(SoundEvent(at_s * 1000.0, duration, level, freq, offset))

    def play_tone(self, now_ms: float, frequency_hz: float, duration_ms: float) -> None:
        """The robot's speaker plays ``frequency_hz`` for ``duration_ms`` from ``now_ms``."""
        self.events.append(SoundEvent(now_ms, duration_ms, TONE_DB, float(frequency_hz)))

    def level_db(self, now_ms: float, a_weighted: bool = False) -> float:
        """The level (dB SPL, or dBA) at ``now_ms``: every source on now, added as energies."""
        ambient = self.ambient_db + (AMBIENT_A_OFFSET_DB if a_weighted else 0.0)
        energy = 10.0 ** (ambient / 10.0)
        self.events = [e for e in self.events if e.start_ms + e.duration_ms > now_ms - 1000.0]
        for e in self.events:
            if e.start_ms <= now_ms < e.start_ms + e.duration_ms:
                level = e.level_db
                if a_weighted:
                    level += a_weighting_db(e.frequency_hz) if e.frequency_hz else e.a_offset_db
                energy += 10.0 ** (level / 10.0)
        return 10.0 * math.log10(energy)


class SoundSensor(Sensor):
    """A sound sensor: ``brick.sensor(port)`` is the sound level in percent (0..100)."""

    KIND = "sound"
    SENSOR_TYPE = SensorType.SOUND_DB  # SerialBrick's setup: NXC SetSensorSound
    SENSOR_MODE = SensorMode.PCTFULLSCALE
    SENSOR_TYPES = (SensorType.SOUND_DB, SensorType.SOUND_DBA)
    #: what the Brick API's ``sensor(port)`` reads: flat (dB) or A-weighted (dBA)
    OPTIONS = {"weighting": ("dB", "dBA")}

    @classmethod
    def lcp_setup(cls, placement: SensorPlacement) -> tuple[int, int]:
        """SOUND_DB (NXC ``SetSensorSound``) or, with ``weighting = "dBA"``, SOUND_DBA."""
        dba = placement.option("weighting", "dB") == "dBA"
        return int(SensorType.SOUND_DBA if dba else SensorType.SOUND_DB), int(cls.SENSOR_MODE)

    def __init__(self, placement: SensorPlacement, world: World, rng_for: RngFor):
        super().__init__(placement, world, rng_for)
        self.rng: np.random.Generator = rng_for(f"sound-sensor-S{placement.port + 1}")
        self.a_weighted = placement.option("weighting", "dB") == "dBA"

    @classmethod
    def marks(cls, spec: RobotSpec) -> list[Mark]:
        marks = []
        for p in cls.placements(spec):  # the microphone's round-ish housing, 2.4 cm across
            x, y, r = p.x_cm, p.y_cm, 1.2
            box = tuple((x + r * math.cos(a * math.pi / 4), y + r * math.sin(a * math.pi / 4))
                        for a in range(8))  # fmt: skip
            marks.append(Mark("sound", box))
        return marks

    def percent(self, a_weighted: bool) -> float:
        """The reading (%) before the ADC now, with noise."""
        world = self.world
        level = world.sound.level_db(world.time_ms, a_weighted)
        return percent_of_db(level) + SIGMA_PCT * self.rng.standard_normal()

    def read(self) -> int:
        """The sound level in percent, 0..100 (NXC ``Sensor()`` of a sound sensor port)."""
        raw = raw_of_percent(self.percent(self.a_weighted), SOUND_SPAN)
        return firmware_values(self.SENSOR_TYPE, SensorMode.PCTFULLSCALE, raw).scaled

    def input_values(self, sensor_type: int, sensor_mode: int) -> InputValues:
        if sensor_type not in self.SENSOR_TYPES:
            return super().input_values(sensor_type, sensor_mode)
        raw = raw_of_percent(self.percent(sensor_type == SensorType.SOUND_DBA), SOUND_SPAN)
        return firmware_values(sensor_type, sensor_mode, raw)
