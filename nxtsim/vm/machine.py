"""The virtual NXT: a program's dataspace, its clumps and the firmware's scheduler on a Brick.

Scheduling as in ``c_cmd.c`` (``cCmdInterpFromClump``): the clump at the head of the run queue
runs up to 20 instructions, then goes to the tail; at every 1 ms tick the sleeping clumps whose
time has come join the tail. Brick time is the VM's own clock: each instruction costs
``1 / instructions_per_ms`` ms (the real brick runs about 1.2 x 10^5 instructions/s, issue 11),
and when every clump sleeps the clock jumps to the next wake-up. The world behind the Brick is
advanced lazily, to the VM's time, just before the program touches a device (:meth:`VM.sync`).
"""

from __future__ import annotations

from collections.abc import Callable

from nxtsim.errors import ProgramError
from nxtsim.vm.dataspace import Dataspace
from nxtsim.vm.decode import decode_program
from nxtsim.vm.io import BrickIO
from nxtsim.vm.ops_flow import EV_DONE, EV_ROTATE, EV_STOP, EV_SUSPEND
from nxtsim.vm.rxe import Program

__all__ = ["VM", "INSTRUCTIONS_PER_S", "SLICE"]

INSTRUCTIONS_PER_S = 120_000  # the real brick: 1.1-1.3 x 10^5 instructions/s (issue 11)
SLICE = 20  # instructions per clump slice (gInstrsToExecute)
INFINITY = float("inf")


class VM:
    """One program loaded on one Brick; :meth:`run` executes it in brick time.

    Parameters
    ----------
    prog:
        A validated :class:`~nxtsim.vm.rxe.Program`.
    brick:
        The Brick API the program drives (a ``SimBrick`` or the emulator's brick).
    seed:
        Seeds ``Random``.
    instructions_per_s:
        The CPU-time model: how many instructions the brick runs in one second.
    logger:
        Called as ``logger(tick_ms, kind, port, what, value)`` for every device access.
    files, buttons:
        The brick's files (:class:`~nxtsim.vm.files.BrickFiles`) and the button script.
    mailboxes:
        The brick's message queues (:class:`~nxtsim.robot.mailboxes.Mailboxes`); the emulated
        brick passes its own, so that LCP MESSAGEWRITE/MESSAGEREAD reach the program.
    brick_name:
        The name the Comm module's BrickData holds (``BrickDataName``).
    """

    def __init__(
        self,
        prog: Program,
        brick,
        seed: int = 0,
        instructions_per_s: float = INSTRUCTIONS_PER_S,
        logger: Callable | None = None,
        files=None,
        buttons=None,
        mailboxes=None,
        brick_name: str = "NXT",
    ):
        if instructions_per_s < 1000:
            raise ProgramError(
                f"instructions_per_s must be at least 1000, got {instructions_per_s!r}"
            )
        self.prog = prog
        self.brick = brick
        self.seed = int(seed)
        self.ipms = max(1, int(round(instructions_per_s / 1000.0)))
        self.logger = logger
        self.ds = Dataspace(prog)
        self.clumps = prog.clumps
        self.pc = [c.code_start for c in prog.clumps]
        self.fire = [c.fire_count for c in prog.clumps]
        self.runq: list[int] = [i for i, c in enumerate(prog.clumps) if c.fire_count == 0]
        self.rest: list[tuple[int, int]] = []  # (wake tick, clump)
        self.next_wake = INFINITY
        self.tick = 0  # ms since the program started
        self.used_in_ms = 0  # instructions run in the current ms
        self.instructions = 0
        self.event = 0
        self.resume_pc = 0
        self.stop_reason: str | None = None
        self.start_tick = int(brick.current_tick())
        self._synced = self.start_tick
        self.io = BrickIO(self, brick)
        from nxtsim.vm.syscalls import SyscallState

        self.sys = SyscallState(self, files=files, buttons=buttons, mailboxes=mailboxes,
                                brick_name=brick_name)  # fmt: skip
        self.ops = decode_program(self)

    # ------------------------------------------------------------------ clock and devices
    def tick_now(self) -> int:
        """CurrentTick: ms since the brick started."""
        return self.start_tick + self.tick

    def sync(self) -> None:
        """Advance the world behind the Brick to the VM's time."""
        target = self.start_tick + self.tick
        if target > self._synced:
            self.io.advance(target - self._synced)
            self._synced = target

    def log(self, kind: str, port: int, what: str, value) -> None:
        """Record one device access (trace.csv)."""
        if self.logger is not None:
            self.logger(self.tick, kind, port, what, value)

    # ------------------------------------------------------------------ scheduling
    def schedule(self, clump: int) -> None:
        """One more prerequisite of ``clump`` is done; queue it when none is left."""
        self.fire[clump] -= 1
        if self.fire[clump] <= 0:
            self.fire[clump] = 0
            self.runq.append(clump)

    def sleep_head(self, ms: int) -> None:
        """Put the running clump to rest for ``ms`` ms (WAIT)."""
        wake = self.tick + ms
        self.rest.append((wake, self.runq.pop(0)))
        if wake < self.next_wake:
            self.next_wake = wake

    def _wake(self) -> None:
        now = self.tick
        rest = self.rest
        self.rest = [r for r in rest if r[0] > now]
        self.runq.extend(c for w, c in rest if w <= now)
        self.next_wake = min((r[0] for r in self.rest), default=INFINITY)

    def run(self, until_ms: int) -> str | None:
        """Run until the program ends or ``until_ms`` ms of brick time have passed.

        Returns why it stopped ("finished", "stopped", "aborted") or None at the limit; a firmware
        error raises :class:`ProgramError`.
        """
        try:
            return self._run(until_ms)
        except (TypeError, ValueError, IndexError, KeyError, AttributeError, OverflowError) as exc:
            head = self.runq[0] if self.runq else -1
            raise ProgramError(
                f"{self.prog.name}: clump {head}, near word {self.pc[head] if head >= 0 else '?'}: "
                f"the virtual NXT cannot execute this instruction ({type(exc).__name__}: {exc}); "
                "this is a limitation of nxtsim: please report it with the program"
            ) from None

    def _run(self, until_ms: int) -> str | None:
        """The scheduler loop; the dispatch loop inside is the hot path (one list index and one
        call per instruction)."""
        ops, runq, pc_of = self.ops, self.runq, self.pc
        ipms = self.ipms
        exit_ms = self.sys.buttons.exit_ms
        while self.stop_reason is None:
            if self.tick >= self.next_wake:
                self._wake()
            if self.tick >= exit_ms:
                self.stop_reason = "aborted"  # the exit button ends a program on the brick
                break
            if not runq:
                if not self.rest:
                    self.stop_reason = "finished"
                    break
                nxt = min(r[0] for r in self.rest)
                nxt = min(nxt, exit_ms)
                if nxt >= until_ms:
                    self.tick, self.used_in_ms = until_ms, 0
                    return None
                self.tick, self.used_in_ms = max(nxt, self.tick + 1), 0
                continue
            if self.tick >= until_ms:
                return None
            budget = ipms - self.used_in_ms
            n = SLICE if budget > SLICE else budget
            head = runq[0]
            pc = pc_of[head]
            k = n
            for i in range(n):
                pc = ops[pc]()
                if pc < 0:
                    k = i + 1
                    break
            self.instructions += k
            self.used_in_ms += k
            if pc >= 0:
                pc_of[head] = pc
                if k == SLICE and budget > SLICE and len(runq) > 1:
                    runq.append(runq.pop(0))
            else:
                self._event(head)
            if self.used_in_ms >= ipms:
                self.tick += 1
                self.used_in_ms = 0
        return self.stop_reason

    def _event(self, head: int) -> None:
        ev = self.event
        if ev == EV_SUSPEND:
            self.pc[head] = self.resume_pc
        elif ev == EV_DONE:
            self.pc[head] = self.clumps[head].code_start
            self.fire[head] = self.clumps[head].fire_count
        elif ev == EV_ROTATE:
            self.pc[head] = self.resume_pc
            if self.runq and self.runq[0] == head:
                self.runq.append(self.runq.pop(0))
        elif ev == EV_STOP:
            self.pc[head] = self.resume_pc
            self.stop_reason = "stopped"

    def shutdown(self) -> None:
        """What the firmware does when a program ends: open files closed, motors coasting."""
        self.sync()
        self.sys.files.close_all()
        self.io.shutdown()
