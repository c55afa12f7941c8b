"""A program running on a brick whose clock someone else drives (the emulated brick behind
``nxtsim serve``): :class:`BrickProgram` and the ``program_runner`` hook for STARTPROGRAM.

The emulator calls ``program_runner(name, rxe_bytes, brick_files)`` when a client starts a
program; it then moves time on with :meth:`BrickProgram.advance` instead of ``brick.wait`` while
the program runs (the program's VM advances the world itself, up to the same brick time).
"""

from __future__ import annotations

from collections.abc import Callable

from nxtsim.errors import ProgramError
from nxtsim.vm.files import BrickFiles
from nxtsim.vm.machine import INSTRUCTIONS_PER_S, VM
from nxtsim.vm.rxe import parse_rxe

__all__ = ["BrickProgram", "make_program_runner"]


class BrickProgram:
    """One program on ``brick``: its files are ``brick_files`` (shared with the brick's)."""

    def __init__(
        self,
        brick,
        name: str,
        rxe_bytes: bytes,
        brick_files: dict[str, bytes] | None = None,
        seed: int = 0,
        instructions_per_s: float = INSTRUCTIONS_PER_S,
    ):
        self.name = name
        self.files = BrickFiles(brick_files)
        self.vm = VM(parse_rxe(rxe_bytes, name), brick, seed=seed,
                     instructions_per_s=instructions_per_s, files=self.files)  # fmt: skip
        self.stop_reason: str | None = None
        self.error: str | None = None

    @property
    def running(self) -> bool:
        """True until the program ends, stops with an error or is stopped."""
        return self.stop_reason is None

    def advance(self, ms: int) -> None:
        """Run the program (and the world behind the brick) for ``ms`` ms of brick time."""
        if ms <= 0:
            return
        if not self.running:
            self.vm.tick += int(ms)
            self.vm.sync()
            return
        vm = self.vm
        goal = vm.tick + int(ms)
        try:
            reason = vm.run(goal)
        except ProgramError as exc:
            reason, self.error = "error", str(exc)
        if reason is not None:
            self._end(reason)
        vm.tick = max(vm.tick, goal)  # a program that ended does not stop the clock
        vm.sync()

    @property
    def screen(self) -> bytes:
        """The LCD as the brick's display buffer (800 bytes, Display.mod's ``Normal`` layout):
        what READIOMAP of the display, and so ``nxt-screenshot``, shows of this program."""
        return bytes(self.vm.sys.lcd.buf)

    def stop(self) -> None:
        """STOPPROGRAM: end the program now, closing its files."""
        if self.running:
            self._end("stopped from outside")

    def _end(self, reason: str) -> None:
        self.stop_reason = reason
        self.vm.shutdown()


def make_program_runner(brick, seed: int = 0) -> Callable[[str, bytes, dict], BrickProgram]:
    """A ``program_runner(name, rxe_bytes, brick_files)`` for the emulated brick on ``brick``."""

    def program_runner(name: str, rxe_bytes: bytes, brick_files: dict) -> BrickProgram:
        return BrickProgram(brick, name, rxe_bytes, brick_files, seed=seed)

    return program_runner
