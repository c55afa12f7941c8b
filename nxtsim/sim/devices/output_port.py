"""The NXT's output module: three motor ports with firmware 1.29's counters, limits and regulation.

One implementation for the LCP emulator (SETOUTPUTSTATE, GETOUTPUTSTATE, RESETMOTORPOSITION) and
the VM (``setout``/``getout``). It sits on a Brick (``on_fwd``/``on_rev``/``off``/``coast``,
``motor_rotation_count``, ``wait``): the motor physics stays in :class:`~nxtsim.sim.devices.Motor`,
and this module decides, pass after pass, the power each port gets and keeps its counts.

What it models, from the firmware's ``c_output.c``/``d_output.c`` (read, not copied):

- **Counters.** TachoCount, BlockTachoCount and RotationCount count the motor's degrees; each is
  zeroed only by its update flag (RESET_COUNT, RESET_BLOCK_COUNT, RESET_ROTATION_COUNT), never by
  a new command. A port running without a limit zeroes TachoCount past 10,000,000 (the
  firmware's overflow guard).
- **TachoLimit.** A limit adds to the port's goal (the goal follows the count while a port runs
  without one, so a limit counts from where the motor is; after a limited move it counts from the
  old goal, so that an overshoot is taken back on the next move). RUNNING ends at the goal,
  RAMPUP raises the power from 10 % to the set power over the limit, RAMPDOWN lowers it to the
  set power; each ends with the run state IDLE.
- **IDLE.** The motor floats and its power falls by 1 % a millisecond to 0 (so a stop at a limit
  runs on a little, as on a brick). A program that wants to hold the motor sets BRAKE with power 0
  (NXC ``Off``; ``RotateMotor`` does so after its limit).
- **Speed regulation** (REGULATED + MOTOR_SPEED): every 100 ms the port compares the degrees it
  should have turned (power x 10 deg/s: 100 counts per 100 ms at power 100) with those it turned,
  and a PID on that position error (the port's P, I, D values / 32; the defaults 96, 32, 32 give
  3, 1, 1) sets the power. Under load or on a sagging battery the power rises to hold the speed.
- **Synchronisation** (REGULATED + MOTOR_SYNC on two ports): every 100 ms the difference of the
  two block counts, shifted by the turn ratio's share of the speed, corrects the first motor down
  and the second up (turn ratio 50: the second stands still; 100: it turns backwards).

The regulation and limit figures come from the firmware; how the port is stepped is nxtsim's:
the Brick is advanced in passes of at most 10 ms (shorter near a limit) while any port needs
attention, in one wait otherwise (docs/physics.md, "Output ports").
"""

from __future__ import annotations

import weakref
from collections.abc import Callable
from typing import Any

from nxtsim.errors import NxtsimError
from nxtsim.robot.firmware import OutputMode, RegulationMode, RunState, UpdateFlag
from nxtsim.robot.ports import output_name

__all__ = ["OutputPort", "OutputPorts", "output_ports", "REGULATION_MS", "PASS_MS"]

REGULATION_MS = 100  # the firmware's regulation interval (REGULATION_TIME)
PASS_MS = 10  # the longest pass nxtsim steps while a port needs attention
MAX_CAPTURE_COUNT = 100  # counts per regulation interval at power 100
MIN_MOVEMENT_POWER = 10  # where a ramp-up starts (%)
MAX_COUNT_TO_RUN = 10_000_000  # TachoCount's overflow guard when running without a limit
DEFAULT_PID = (96, 32, 32)  # the output module's P, I, D values at start-up
PID_DIV = 32  # the PID values are divided by this
POSITION_ERROR_BOUND, ACC_ERROR_BOUND, TERM_BOUND = 32000, 800, 100
SYNC_ERROR_BOUND, SYNC_ACC_BOUND = 500, 900


def _bound(value: int, limit: int) -> int:
    return -limit if value < -limit else limit if value > limit else value


def _cdiv(a: int, b: int) -> int:
    """C's integer division (truncates toward zero), as the firmware divides."""
    q = abs(a) // abs(b)
    return q if (a >= 0) == (b > 0) else -q


class OutputPort:
    """One output port: its I/O-map fields (what a program or LCP sets and reads) and the
    firmware's motor state behind them."""

    def __init__(self, index: int, raw: int):
        self.index = index
        # I/O-map fields
        self.mode = 0
        self.power = 0  # the set speed, -100..100
        self.reg_mode = int(RegulationMode.IDLE)
        self.turn_ratio = 0
        self.run_state = int(RunState.IDLE)
        self.tacho_limit = 0
        self.pid = list(DEFAULT_PID)
        self.overloaded = 0
        # counters as offsets from the Brick's raw count (degrees)
        self.raw = raw
        self.zero = [raw, raw, raw]  # tacho, block, rotation
        # the firmware's motor state
        self.state = int(RunState.IDLE)
        self.regulation = int(RegulationMode.IDLE)  # what is regulated now
        self.set_speed = 0
        self.target = 0
        self.actual = 0  # the power applied now (%)
        self.brake = False
        self.forever = True
        self.to_run = 0  # the goal of a limited move, in TachoCount
        self.ramp_start = 0
        self.ramp_from = 0
        self.pos_error = 0
        self.acc_error = 0
        self.delta = 0  # counts since the last regulation
        self.reg_ms = 0  # ms since the last regulation
        self.last_dps = 0.0  # speed over the last pass (deg/s)
        self.applied: tuple[str, int] | None = None

    # counters
    @property
    def tacho(self) -> int:
        return self.raw - self.zero[0]

    @property
    def block(self) -> int:
        return self.raw - self.zero[1]

    @property
    def rotation(self) -> int:
        return self.raw - self.zero[2]

    def needs_passes(self) -> bool:
        """True while the port changes its power by itself (limit, ramp, regulation, run-down)."""
        if self.state == RunState.IDLE:
            return self.actual != 0
        return (
            (not self.forever)
            or self.regulation != RegulationMode.IDLE
            or (self.state != RunState.RUNNING)
        )

    # commands (c_output's handling of the update flags)
    def set_speed_state(self, run_state: int, speed: int, turn: int) -> None:
        """The firmware's new speed and run state for the port."""
        changed = (self.set_speed != speed or self.state != run_state
                   or run_state == RunState.IDLE or self.turn_ratio != turn)  # fmt: skip
        if not changed:
            return
        if self.target == 0:
            self.acc_error = self.pos_error = self.delta = self.reg_ms = 0
        if run_state == RunState.IDLE:
            self.regulation = int(RegulationMode.IDLE)
        elif run_state == RunState.RAMPUP:
            if self.set_speed == 0 or abs(self.set_speed) < abs(speed):
                self.set_speed, self.ramp_start = speed, self.tacho
                self.ramp_from = self.target
            else:
                run_state = int(RunState.RUNNING)
        elif run_state == RunState.RUNNING:
            self.set_speed = self.target = speed
            if speed == 0:
                self.actual = 0
                self.pos_error = self.acc_error = self.delta = 0
        elif run_state == RunState.RAMPDOWN:
            if abs(self.set_speed) <= abs(speed):
                run_state = int(RunState.RUNNING)
            else:
                self.set_speed, self.ramp_start = speed, self.tacho
                self.ramp_from = self.target
        self.state = int(run_state)
        self.overloaded = 0

    def set_limit(self, limit: int) -> None:
        """UPDATE_TACHO_LIMIT: 0 runs forever; else the goal moves ``limit`` degrees on, in the
        direction of the set speed (of the target speed if none is set)."""
        if limit == 0:
            self.forever = True
            return
        self.forever = False
        direction = self.set_speed if self.set_speed else self.target
        self.to_run += limit if direction > 0 else -limit

    def reset(self, flags: int) -> None:
        """The three counter resets, in the firmware's order."""
        if flags & UpdateFlag.RESET_ROTATION_COUNT:
            self.zero[2] = self.raw
        if flags & UpdateFlag.RESET_COUNT:
            self.zero[0] = self.raw
            self.to_run = 0
            self.forever = False
        if flags & UpdateFlag.RESET_BLOCK_COUNT:
            self.zero[1] = self.raw

    # one pass of the firmware's motor control
    def control(self, dt_ms: int) -> None:
        """Ramps, limits and the idle run-down after ``dt_ms`` ms with the power unchanged."""
        if self.state == RunState.RAMPUP:
            self._ramp(up=True)
        elif self.state == RunState.RAMPDOWN:
            self._ramp(up=False)
        elif self.state == RunState.RUNNING:
            if not self.forever and self.regulation != RegulationMode.MOTOR_SYNC:
                if self._past_goal(self.set_speed):
                    self.state, self.regulation = int(RunState.IDLE), int(RegulationMode.IDLE)
            elif self.forever:
                if self.tacho > MAX_COUNT_TO_RUN:
                    self.zero[0] = self.raw
                if self.target != 0:
                    self.to_run = self.tacho
            if self.regulation == RegulationMode.IDLE and self.state == RunState.RUNNING:
                self.actual = self.target
        if self.state == RunState.IDLE:
            step = dt_ms
            for name in ("actual", "target", "set_speed"):
                v = getattr(self, name)
                setattr(self, name, v - min(step, v) if v > 0 else v + min(step, -v))

    def _past_goal(self, direction: int) -> bool:
        if direction > 0:
            return self.tacho >= self.to_run
        if direction < 0:
            return self.tacho <= self.to_run
        return False

    def _ramp(self, up: bool) -> None:
        start_power = self.ramp_from
        if up and start_power == 0:
            start_power = MIN_MOVEMENT_POWER if self.set_speed > 0 else -MIN_MOVEMENT_POWER
        span = self.to_run - self.ramp_start
        done = self.tacho - self.ramp_start
        if self.forever or span == 0 or (done * span > 0 and abs(done) >= abs(span)):
            self.target = self.set_speed
            if not self.forever:
                if not up and self.set_speed == 0:
                    self.actual = 0
                self.state, self.regulation = int(RunState.IDLE), int(RegulationMode.IDLE)
            else:
                self.state = int(RunState.RUNNING)
        else:
            share = max(0.0, done / span)
            self.target = int(start_power + (self.set_speed - start_power) * share)
        if self.regulation == RegulationMode.IDLE:
            self.actual = self.target

    def regulate_speed(self) -> None:
        """One speed-regulation step: the PID on the position error sets the power."""
        change = self.target * MAX_CAPTURE_COUNT // 100 * REGULATION_MS // 100
        error = _bound(self.pos_error - self.delta + change, POSITION_ERROR_BOUND)
        p, i, d = (v // PID_DIV for v in self.pid)
        p_term = _bound(error * p, TERM_BOUND)
        d_term = (error - self.pos_error) * d
        self.pos_error = error
        self.acc_error = _bound(_cdiv(self.acc_error * 3 + error, 4), ACC_ERROR_BOUND)
        i_term = _bound(self.acc_error * i, TERM_BOUND)
        total = _cdiv(p_term + i_term + d_term, 2)
        if abs(total) > 100:
            self.overloaded = 1
        self.actual = _bound(total, 100)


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
        port = self.ports[index]
        for name, value in fields.items():
            setattr(port, name, value)
        self._refresh()
        port.reset(flags)
        if flags & UpdateFlag.UPDATE_SPEED and port.mode & OutputMode.MOTORON:
            port.set_speed_state(port.run_state, _bound(port.power, 100), port.turn_ratio)
        if flags & UpdateFlag.UPDATE_MODE:
            port.brake = bool(port.mode & OutputMode.BRAKE)
            if port.mode & OutputMode.MOTORON:
                regulated = port.mode & OutputMode.REGULATED
                port.regulation = port.reg_mode if regulated else int(RegulationMode.IDLE)
                if port.regulation == RegulationMode.MOTOR_SPEED and port.set_speed == 0:
                    port.acc_error = port.pos_error = 0
                if port.regulation == RegulationMode.MOTOR_SYNC:
                    self.sync_error = [0, 0, 0]
            else:
                port.set_speed_state(int(RunState.IDLE), 0, 0)
                port.regulation = int(RegulationMode.IDLE)
        if flags & UpdateFlag.UPDATE_TACHO_LIMIT:
            port.set_limit(port.tacho_limit)
        if port.state == RunState.RUNNING and port.regulation == RegulationMode.IDLE:
            port.actual = port.target
        running = port.mode & OutputMode.MOTORON and port.power != 0
        if flags & (UpdateFlag.UPDATE_MODE | UpdateFlag.UPDATE_SPEED) and running:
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
        turn_share = _cdiv(turn * abs(speed), 100) if turn else 0
        acc_turn, old, acc = self.sync_error
        acc_turn += _cdiv(turn_share * MAX_CAPTURE_COUNT, 100) * 2
        error = _bound(one.block - two.block + acc_turn, SYNC_ERROR_BOUND)
        p, i, d = (v // PID_DIV for v in one.pid)
        acc = _bound(acc + error, SYNC_ACC_BOUND)
        correction = _cdiv(error * p + acc * i + (error - old) * d, 4)
        self.sync_error = [acc_turn, error, acc]
        for port, sign in ((one, -1), (two, 1)):
            power = _bound(port.target + sign * correction, 100)
            if turn:
                power = _bound(power, abs(port.target))
            port.actual = power

    def _sync_limits(self) -> None:
        """A synchronised pair stops together when either reaches its goal."""
        synced = [p for p in self.ports if p.regulation == RegulationMode.MOTOR_SYNC
                  and p.state == RunState.RUNNING and not p.forever]  # fmt: skip
        if not any(p._past_goal(p.set_speed) for p in synced):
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
