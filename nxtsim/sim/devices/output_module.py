"""The NXT's output module: ports A, B and C stepped on a Brick, with firmware 1.29's regulation.

The per-port state and its firmware rules are :class:`~nxtsim.sim.devices.output_port.OutputPort`
(the module docstring there lists the facts and their sources). Here the three ports are updated
as SETOUTPUTSTATE or SETOUT asks, the Brick is advanced in passes while any port needs attention
(at most 10 ms, shorter near a limit; in one wait otherwise), the speed-regulated ports and a
synchronised pair are regulated every 100 ms, and the power each port decided goes to its motor
through the Brick API (``on_fwd``/``on_rev``/``off``/``coast``). One module per brick
(:func:`output_ports`): the emulator and the program it runs share it.
"""

from __future__ import annotations

import weakref
from collections.abc import Callable
from typing import Any

from nxtsim.errors import NxtsimError
from nxtsim.robot.firmware import OutputMode, RegulationMode, RunState, UpdateFlag
from nxtsim.robot.ports import output_name
from nxtsim.sim.devices.output_port import (
    MAX_CAPTURE_COUNT,
    PASS_MS,
    PID_DIV,
    REGULATION_MS,
    SYNC_ACC_BOUND,
    SYNC_ERROR_BOUND,
    OutputPort,
    bound,
    c_div,
)

#: the bits as plain ints: an IntFlag's ``&`` is a Python call, this is the VM's hot path
_BRAKE = int(OutputMode.BRAKE)
_MOTORON = int(OutputMode.MOTORON)
_REGULATED = int(OutputMode.REGULATED)
_UPDATE_MODE = int(UpdateFlag.UPDATE_MODE)
_UPDATE_SPEED = int(UpdateFlag.UPDATE_SPEED)
_UPDATE_TACHO_LIMIT = int(UpdateFlag.UPDATE_TACHO_LIMIT)

__all__ = ["OutputPorts", "output_ports"]


class OutputPorts:
    """The output module of one brick: ports A, B, C on a Brick's motors."""

    def __init__(self, brick: Any, warn: Callable[[str], None] | None = None):
        self.brick = brick
        self.ports = [OutputPort(i, self._raw(i)) for i in range(3)]
        self.warnings: list[str] = []
        self._warn = warn
        self.sync_error = [0, 0, 0]  # accumulated turn offset, last error, accumulated error
        #: ``on_event(port, what)``: told when a move ends at its limit (the VM's trace)
        self.on_event: Callable[[int, str], None] | None = None

    def _raw(self, index: int) -> int:
        try:
            return int(self.brick.motor_rotation_count(index))
        except NxtsimError:
            return 0  # nothing attached: the count stays 0

    def warn(self, note: str) -> None:
        """Record ``note`` once (summary.json ``warnings``) and pass it to the warn hook."""
        if note in self.warnings:
            return
        self.warnings.append(note)
        if self._warn is not None:
            self._warn(note)

    # ------------------------------------------------------------------ commands
    def update(self, index: int, flags: int, **fields: int) -> None:
        """Set I/O-map fields of port ``index`` (mode, power, reg_mode, turn_ratio, run_state,
        tacho_limit, pid) and carry out ``flags`` as the firmware's next pass does."""
        port, flags = self.ports[index], int(flags)
        for name, value in fields.items():
            setattr(port, name, value)
        self._refresh()
        port.reset(flags)
        if flags & _UPDATE_SPEED and port.mode & _MOTORON:
            port.set_speed_state(port.run_state, bound(port.power, 100), port.turn_ratio)
        if flags & _UPDATE_MODE:
            port.brake = bool(port.mode & _BRAKE)
            if port.mode & _MOTORON:
                regulated = port.mode & _REGULATED
                port.regulation = port.reg_mode if regulated else int(RegulationMode.IDLE)
                if port.regulation == RegulationMode.MOTOR_SPEED and port.set_speed == 0:
                    port.acc_error = port.pos_error = 0
                if port.regulation == RegulationMode.MOTOR_SYNC:
                    self.sync_error = [0, 0, 0]
            else:
                port.set_speed_state(int(RunState.IDLE), 0, 0)
                port.regulation = int(RegulationMode.IDLE)
        if flags & _UPDATE_TACHO_LIMIT:
            port.set_limit(port.tacho_limit)
        if port.state == RunState.RUNNING and port.regulation == RegulationMode.IDLE:
            port.actual = port.target
        running = port.mode & _MOTORON and port.power != 0
        if flags & (_UPDATE_MODE | _UPDATE_SPEED) and running:
            self._check_motor(index)  # stopping an empty port (PORT_ALL off) is no news
        self._apply(index)

    def _check_motor(self, index: int) -> None:
        try:
            self.brick.motor_rotation_count(index)
        except NxtsimError:
            self.warn(
                f"{output_name(index)}: the program drives an output with no motor attached "
                "(not modelled: the port turns nothing)"
            )

    def zero_counts(self, index: int) -> None:
        """All three counts of port ``index`` to 0 and its goal with them (a program's start)."""
        self._refresh()
        p = self.ports[index]
        p.zero = [p.raw, p.raw, p.raw]
        p.to_run = 0

    def counts(self, index: int) -> tuple[int, int, int]:
        """(TachoCount, BlockTachoCount, RotationCount) of port ``index`` now."""
        self._refresh()
        p = self.ports[index]
        return p.tacho, p.block, p.rotation

    def run_state(self, index: int) -> int:
        """The run state the port reports."""
        return self.ports[index].state

    # ------------------------------------------------------------------ time
    def advance(self, ms: int) -> None:
        """Move the Brick on ``ms`` ms, the ports' firmware acting as it goes."""
        ms = int(ms)
        while ms > 0:
            if not any(p.needs_passes() for p in self.ports):
                self.brick.wait(ms)
                self._refresh()
                for p in self.ports:
                    p.control(ms)
                return
            to_regulation = min(REGULATION_MS - p.reg_ms for p in self.ports)
            dt = min(ms, PASS_MS, max(1, to_regulation), self._to_goal_ms())
            self.brick.wait(dt)
            ms -= dt
            self._pass(dt)

    def _to_goal_ms(self) -> int:
        """ms until the nearest limit at the ports' present speeds (at least 1)."""
        best = PASS_MS
        for p in self.ports:
            if p.forever or p.state == RunState.IDLE or not p.last_dps:
                continue
            left = abs(p.to_run - p.tacho)
            best = min(best, max(1, int(left * 1000 / abs(p.last_dps))))
        return best

    def _pass(self, dt: int) -> None:
        self._refresh(dt)
        before = [p.state for p in self.ports]
        for p in self.ports:
            p.control(dt)
        self._sync_limits()
        for p, was in zip(self.ports, before, strict=True):
            if was != RunState.IDLE and p.state == RunState.IDLE and self.on_event is not None:
                self.on_event(p.index, f"limit reached at {p.tacho}: run state idle, coasting")
        due = []
        for p in self.ports:
            p.reg_ms += dt
            if p.reg_ms >= REGULATION_MS:
                p.reg_ms = 0
                due.append(p)
        if due:
            self._regulate(due)
        for i in range(3):
            self._apply(i)

    def _refresh(self, dt: int = 0) -> None:
        for p in self.ports:
            raw = self._raw(p.index)
            moved = raw - p.raw
            p.delta += moved
            if dt:
                p.last_dps = moved * 1000 / dt
            p.raw = raw

    def _regulate(self, due: list[OutputPort]) -> None:
        """The regulation step of the ports whose interval is up (a synchronised pair is
        regulated on its first port's interval)."""
        synced = [p for p in self.ports if p.regulation == RegulationMode.MOTOR_SYNC
                  and p.state != RunState.IDLE]  # fmt: skip
        for p in due:
            if p.regulation == RegulationMode.MOTOR_SPEED and p.state != RunState.IDLE:
                p.regulate_speed()
            elif len(synced) >= 2 and p is synced[0]:
                self._regulate_sync(synced[0], synced[1])
            p.delta = 0

    def _regulate_sync(self, one: OutputPort, two: OutputPort) -> None:
        """Keep ``one`` and ``two`` together, the turn ratio offsetting their difference."""
        turn = one.turn_ratio
        speed = one.target
        turn_share = c_div(turn * abs(speed), 100) if turn else 0
        acc_turn, old, acc = self.sync_error
        acc_turn += c_div(turn_share * MAX_CAPTURE_COUNT, 100) * 2
        error = bound(one.block - two.block + acc_turn, SYNC_ERROR_BOUND)
        p, i, d = (v // PID_DIV for v in one.pid)
        acc = bound(acc + error, SYNC_ACC_BOUND)
        correction = c_div(error * p + acc * i + (error - old) * d, 4)
        self.sync_error = [acc_turn, error, acc]
        for port, sign in ((one, -1), (two, 1)):
            power = bound(port.target + sign * correction, 100)
            if turn:
                power = bound(power, abs(port.target))
            port.actual = power

    def _sync_limits(self) -> None:
        """A synchronised pair stops together when either reaches its goal."""
        synced = [p for p in self.ports if p.regulation == RegulationMode.MOTOR_SYNC
                  and p.state == RunState.RUNNING and not p.forever]  # fmt: skip
        if not any(p.past_goal(p.set_speed) for p in synced):
            return
        for port in synced:
            port.state, port.regulation = int(RunState.IDLE), int(RegulationMode.IDLE)
            port.set_speed = port.target = port.actual = 0
        self.sync_error = [0, 0, 0]

    def _apply(self, index: int) -> None:
        """Give the motor the power the port decided (only when it changed)."""
        p = self.ports[index]
        if p.actual:
            how = ("fwd", p.actual) if p.actual > 0 else ("rev", -p.actual)
        elif p.brake and p.state != RunState.IDLE:
            how = ("off", 0)
        else:
            how = ("coast", 0)
        if how == p.applied:
            return
        p.applied = how
        b = self.brick
        try:
            if how[0] == "fwd":
                b.on_fwd(index, how[1])
            elif how[0] == "rev":
                b.on_rev(index, how[1])
            elif how[0] == "off":
                b.off(index)
            else:
                b.coast(index)
        except NxtsimError:
            pass  # no motor: warned when the port was set up


_BY_BRICK: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def output_ports(brick: Any, warn: Callable[[str], None] | None = None) -> OutputPorts:
    """The one output module of ``brick`` (made on first use): the emulator and a program the
    emulated brick runs share it, as they share the brick's motors."""
    ports = _BY_BRICK.get(brick)
    if ports is None:
        ports = OutputPorts(brick, warn)
        _BY_BRICK[brick] = ports
    elif warn is not None and ports._warn is None:
        ports._warn = warn
    return ports
