"""What the emulated brick tells its other parts: its name, screen, battery, flash, the running
program, and a clock that runs without a client (a mixin of
:class:`nxtsim.link.emulator.EmulatedNxt`; the I/O maps and the command handlers read these)."""

from __future__ import annotations

import inspect
import math
import threading
from collections.abc import Callable
from typing import Any

from nxtsim.errors import RunError
from nxtsim.link.iomap import SCREEN_BYTES
from nxtsim.link.server import IDLE_TICK_S

__all__ = ["BrickFacts", "MAX_TIME_SCALE", "check_time_scale", "runner_extras"]

MAX_TIME_SCALE = 1000.0  # the fastest the emulated brick may run (x real time)


def check_time_scale(time_scale: float) -> float:
    """``time_scale`` as a float, or RunError naming the parameter and its range."""
    ok = isinstance(time_scale, int | float) and math.isfinite(time_scale)
    if not ok or not 0 < time_scale <= MAX_TIME_SCALE:
        raise RunError(
            f"time_scale must be a finite number in (0, {MAX_TIME_SCALE:g}], got {time_scale!r}"
        )
    return float(time_scale)


def runner_extras(runner: Callable[..., Any], offered: dict[str, Any]) -> dict[str, Any]:
    """The keywords of ``offered`` that ``runner`` accepts (all of them if it takes
    ``**kwargs``), so a program runner written for ``(name, rxe, brick_files)`` still works."""
    try:
        params = inspect.signature(runner).parameters.values()
    except (TypeError, ValueError):
        return {}
    if any(p.kind is inspect.Parameter.VAR_KEYWORD for p in params):
        return dict(offered)
    names = {p.name for p in params if p.kind is not inspect.Parameter.POSITIONAL_ONLY}
    return {k: v for k, v in offered.items() if k in names}


class BrickFacts:
    """Needs ``program``, ``iomaps``, ``brick``, ``files``, ``warnings``, ``log``, ``advance()``
    and ``_clock_stop`` from the class it is mixed into."""

    def warn_once(self, text: str) -> None:
        """Say once, in the server log and :attr:`warnings`, what the brick does not model."""
        if text not in self.warnings:
            self.warnings.append(text)
            self.log(f"warning: {text}")

    def program_name(self) -> str | None:
        """The running program's file name, or None."""
        if self.program is None or not getattr(self.program[1], "running", True):
            return None
        return self.program[0]

    def screen_bytes(self) -> bytes:
        """The display (800 bytes, Display.mod's ``Normal`` layout): the running program's LCD
        when its runner's handle has ``screen``, else the brick's own screen buffer."""
        handle = self.program[1] if self.program is not None else None
        screen = getattr(handle, "screen", None)
        if screen is not None and len(screen) == SCREEN_BYTES:
            return bytes(screen)
        return bytes(self.iomaps.screen)

    def battery_mv(self) -> int:
        """The battery reading (mV), as GETBATTERYLEVEL answers."""
        return int(self.brick.battery_level())

    def free_flash(self) -> int:
        """Free user flash in bytes (GETDEVICEINFO)."""
        return self.files.free_bytes()

    def set_brick_name(self, name: bytes) -> None:
        """SETBRICKNAME / Comm.mod's name: at most 15 bytes, up to the first NUL."""
        self.brick_name = bytes(name[:15]).split(b"\0", 1)[0]

    def start_clock(self, period_s: float = IDLE_TICK_S) -> None:
        """Advance the simulation every ``period_s`` of wall time in a daemon thread, so brick
        time runs while no client talks even without an :class:`EmulatorServer` (which ticks
        the brick itself). :meth:`stop_clock` ends it."""
        if self._clock_stop is not None:
            return
        stop = self._clock_stop = threading.Event()

        def tick() -> None:
            while not stop.wait(period_s):
                self.advance()

        threading.Thread(target=tick, name="nxtsim-brick-clock", daemon=True).start()

    def stop_clock(self) -> None:
        """End the thread :meth:`start_clock` began."""
        if self._clock_stop is not None:
            self._clock_stop.set()
            self._clock_stop = None
