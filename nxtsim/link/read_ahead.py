"""The read-ahead of :class:`~nxtsim.link.serial_brick.SerialBrick`: a step's readings in one burst.

On Bluetooth each change of direction costs ~30 ms, so each reading asked on its own would cost a
round trip of >= 60 ms (docs/real-robot.md). :class:`ReadAhead` keeps, per reading (a ``(kind,
port)`` key of :mod:`nxtsim.link.readings`), the last step the controller took it; at the start
of a step the readings taken within the last ``PREFETCH_MEMORY`` steps are asked in one burst, and
reads within the step return those values, sampled at its start (where the paper's loop observes
``s'``). A reading the burst did not hold (a miss) is asked together with the step's other usual
readings. The sonar's transaction is started ``US_LEAD_MS`` before it is read; a battery reading
is reused for ``BATTERY_CACHE_MS`` of brick time, and one below ``LOW_BATTERY_MV`` is a warning,
once.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable

from nxtsim.link.client import LcpClient
from nxtsim.link.readings import READ_REQUEST, READ_VALUE
from nxtsim.link.sonar import Sonar

__all__ = ["ReadAhead", "US_LEAD_MS", "BATTERY_CACHE_MS", "PREFETCH_MEMORY", "LOW_BATTERY_MV"]

US_LEAD_MS = 20  # ms of brick time before a step's deadline that the sonar transaction starts
BATTERY_CACHE_MS = 10_000  # ms of brick time a battery reading is reused (it changes slowly)
PREFETCH_MEMORY = 8  # steps: a reading taken within this many steps is read ahead
LOW_BATTERY_MV = 7000  # mV: below this a warning says to change the batteries

Key = tuple[str, int]  # a reading: ("touch", S2), ("tacho", OUT_B), ("us", S4), ("battery", 0)


class ReadAhead:
    """The readings of the current step, and which ones to ask ahead (see the module docstring).

    ``brick_ms()`` is the brick time now (ms); ``prefetch=False`` asks each reading when it is read
    (still reused within the step).
    """

    def __init__(
        self,
        client: LcpClient,
        sonar: Sonar,
        brick_ms: Callable[[], float],
        *,
        time_scale: float,
        prefetch: bool,
        warn: Callable[[str], None],
    ) -> None:
        self._client = client
        self._sonar = sonar
        self._brick_ms = brick_ms
        self.time_scale = time_scale
        self.prefetch = prefetch
        self._warn = warn
        self.cache: dict[Key, int] = {}  # readings of the current step
        self.wanted: dict[Key, int] = {}  # reading -> the last step it was taken
        self.step_no = 0
        self.battery: tuple[float, int] | None = None  # (brick ms, mV)
        self.us_started: set[int] = set()  # sonar ports whose LSWRITE went out this step
        self._low_battery_warned = False

    # ------------------------------------------------------------------ steps
    def expect(self, keys: Iterable[Key]) -> None:
        """Read ``keys`` ahead from the first step on, until the controller's own use shows."""
        for key in keys:
            self.wanted[key] = 0

    def next_step(self) -> list[Key]:
        """A step ends: count it; the readings to ask ahead for the next one."""
        self.step_no += 1
        return self.recent()

    def sonar_ahead(self, keys: Iterable[Key]) -> list[int]:
        """The sonar ports among ``keys`` whose transaction starts before the deadline."""
        return [p for (kind, p) in keys if kind == "us"] if self.prefetch else []

    def start_sonar(self, ports: list[int]) -> None:
        """Start the sonar's transaction on ``ports`` ahead of the step's burst."""
        self._sonar.start(ports)
        self.us_started = set(ports)

    def new_step(self) -> None:
        """The deadline passed: the last step's readings are gone."""
        self.cache.clear()

    def fetch_step(self, keys: list[Key]) -> None:
        """The step's burst (with ``prefetch``): ``keys`` read at the step's start."""
        if self.prefetch and keys:
            self.fetch(keys)
        self.us_started = set()

    def recent(self) -> list[Key]:
        """The readings taken within the last ``PREFETCH_MEMORY`` steps."""
        return [k for k, last in self.wanted.items() if self.step_no - last <= PREFETCH_MEMORY]

    # ------------------------------------------------------------------ readings
    def read(self, kind: str, port: int) -> int:
        """The step's value of the reading ``(kind, port)``, asked now on a miss."""
        key = (kind, port)
        self.wanted[key] = self.step_no
        if key not in self.cache:
            # a miss: read it together with the step's other usual readings, in one burst
            self.fetch([key, *(k for k in self.recent() if k != key)] if self.prefetch else [key])
        return self.cache[key]

    def fetch(self, keys: Iterable[Key]) -> None:
        """Read ``keys`` in one burst into the step's cache."""
        keys = [k for k in keys if k not in self.cache]
        if keys and ("battery", 0) in keys and self.battery_fresh():
            keys.remove(("battery", 0))
            self.cache[("battery", 0)] = self.battery[1]  # type: ignore[index]
        if not keys:
            return
        us_new = [p for kind, p in keys if kind == "us" and p not in self.us_started]
        if us_new:  # no transaction running for these: start one, give it a moment
            self._sonar.start(us_new)
            self.us_started.update(us_new)
            time.sleep(US_LEAD_MS / 1000.0 / self.time_scale)
        replies = self._client.transact([READ_REQUEST[kind](p) for kind, p in keys])
        for (kind, p), reply in zip(keys, replies, strict=True):
            if kind == "us":
                self.cache[(kind, p)] = self._sonar.result(p, reply)
                continue
            self.cache[(kind, p)] = READ_VALUE[kind](reply)
            if kind == "battery":
                self.note_battery(reply.millivolts)

    # ------------------------------------------------------------------ battery
    def battery_mv(self) -> int:
        """Battery mV: the last reading while fresh (``BATTERY_CACHE_MS``), else a new one."""
        if self.battery_fresh():
            self.wanted[("battery", 0)] = self.step_no
            return self.battery[1]  # type: ignore[index]
        return self.read("battery", 0)

    def battery_fresh(self) -> bool:
        """Whether the last battery reading is younger than ``BATTERY_CACHE_MS`` of brick time."""
        return self.battery is not None and (self._brick_ms() - self.battery[0] < BATTERY_CACHE_MS)

    def note_battery(self, mv: int) -> None:
        """Keep a battery reading; below ``LOW_BATTERY_MV`` warn, once."""
        self.battery = (self._brick_ms(), int(mv))
        if mv < LOW_BATTERY_MV and not self._low_battery_warned:
            self._low_battery_warned = True
            self._warn(
                f"the brick's battery reads {mv} mV (below {LOW_BATTERY_MV} mV): change or "
                f"charge the batteries; a low battery makes the robot drift more (paper 5.2.4)"
            )
