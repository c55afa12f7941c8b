"""A program running on a brick whose clock someone else drives (the emulated brick behind
``nxtsim serve``): :class:`BrickProgram` and the ``program_runner`` hook for STARTPROGRAM.

The emulator calls ``program_runner(name, rxe_bytes, brick_files)`` when a client starts a
program; it then moves time on with :meth:`BrickProgram.advance` instead of ``brick.wait`` while
the program runs (the program's VM advances the world itself, up to the same brick time).

Mailboxes: the emulator passes its own queues (``program_runner(..., mailboxes=nxt.mailboxes)``)
and the program's MessageRead/MessageWrite use them, so LCP MESSAGEWRITE/MESSAGEREAD reach it.
Starting a program empties them, as the firmware's program activation does.
"""

from __future__ import annotations

from collections.abc import Callable

from nxtsim.errors import ProgramError
from nxtsim.robot.mailboxes import Mailboxes
from nxtsim.vm.files import BrickFiles
from nxtsim.vm.iomap import read_iomap, write_iomap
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
        mailboxes=None,
    ):
        self.name = name
        self.files = BrickFiles(brick_files)
        self.mailboxes = mailboxes if mailboxes is not None else Mailboxes()
        prog = parse_rxe(rxe_bytes, name)
        self.mailboxes.clear()  # the firmware empties the queues when a program starts
        self.vm = VM(prog, brick, seed=seed, instructions_per_s=instructions_per_s,
                     files=self.files, mailboxes=self.mailboxes)  # fmt: skip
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

    def read_iomap(self, module: str | int, offset: int, count: int) -> tuple[int, bytes]:
        """The program's view of a module's I/O map (name or id, e.g. Display.mod 0x000A0001
        from 119 for the screen, as LCP READIOMAP asks): (status, bytes); see
        :func:`nxtsim.vm.iomap.read_iomap` (a status of the VM's: 0, or negative)."""
        return read_iomap(self.vm, module, offset, count)

    def write_iomap(self, module: str | int, offset: int, data: bytes) -> int:
        """LCP WRITEIOMAP into the program's I/O map; the VM's status."""
        return write_iomap(self.vm, module, offset, data)

    def stop(self) -> None:
        """STOPPROGRAM: end the program now, closing its files."""
        if self.running:
            self._end("stopped from outside")

    def _end(self, reason: str) -> None:
        self.stop_reason = reason
        self.vm.shutdown()


def make_program_runner(brick, seed: int = 0, mailboxes=None) -> Callable[..., BrickProgram]:
    """A ``program_runner(name, rxe_bytes, brick_files, mailboxes=None)`` for the emulated brick
    on ``brick``. Its programs use the ``mailboxes`` the emulator passes at STARTPROGRAM (its
    ``nxt.mailboxes``), else the ones given here, else each program its own. Any object with
    ``write(box, data)``, ``read(box, remove)`` and ``clear()`` will do
    (:class:`nxtsim.robot.mailboxes.Mailboxes`)."""
    default = mailboxes

    def program_runner(name: str, rxe_bytes: bytes, brick_files: dict,
                       mailboxes=None) -> BrickProgram:  # fmt: skip
        boxes = mailboxes if mailboxes is not None else default
        return BrickProgram(brick, name, rxe_bytes, brick_files, seed=seed, mailboxes=boxes)

    return program_runner
