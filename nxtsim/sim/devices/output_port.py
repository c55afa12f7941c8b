"""The NXT's output module: three motor ports with firmware 1.29's counters, limits and regulation.

The state of one port is :class:`OutputPort` (here); the module of three ports that steps the
Brick, regulates and synchronises is :class:`~nxtsim.sim.devices.output_module.OutputPorts`.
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

from nxtsim.robot.firmware import RegulationMode, RunState, UpdateFlag

#: the bits as plain ints: an IntFlag's ``&`` is a Python call, this is the VM's hot path
_RESET_BLOCK_COUNT = int(UpdateFlag.RESET_BLOCK_COUNT)
_RESET_COUNT = int(UpdateFlag.RESET_COUNT)
_RESET_ROTATION_COUNT = int(UpdateFlag.RESET_ROTATION_COUNT)

__all__ = ["OutputPort", "REGULATION_MS", "PASS_MS", "bound", "c_div"]

REGULATION_MS = 100  # the firmware's regulation interval (REGULATION_TIME)
PASS_MS = 10  # the longest pass nxtsim steps while a port needs attention
MAX_CAPTURE_COUNT = 100  # counts per regulation interval at power 100
MIN_MOVEMENT_POWER = 10  # where a ramp-up starts (%)
MAX_COUNT_TO_RUN = 10_000_000  # TachoCount's overflow guard when running without a limit
DEFAULT_PID = (96, 32, 32)  # the output module's P, I, D values at start-up
PID_DIV = 32  # the PID values are divided by this
POSITION_ERROR_BOUND, ACC_ERROR_BOUND, TERM_BOUND = 32000, 800, 100
SYNC_ERROR_BOUND, SYNC_ACC_BOUND = 500, 900


def bound(value: int, limit: int) -> int:
    return -limit if value < -limit else limit if value > limit else value


def c_div(a: int, b: int) -> int:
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
        self.turn = 0  # the turn ratio the motor runs with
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
                   or run_state == RunState.IDLE or self.turn != turn)  # fmt: skip
        if not changed:
            return
        self.turn = turn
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
        flags = int(flags)
        if flags & _RESET_ROTATION_COUNT:
            self.zero[2] = self.raw
        if flags & _RESET_COUNT:
            self.zero[0] = self.raw
            self.to_run = 0
            self.forever = False
        if flags & _RESET_BLOCK_COUNT:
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
                if self.past_goal(self.set_speed):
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

    def past_goal(self, direction: int) -> bool:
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
        error = bound(self.pos_error - self.delta + change, POSITION_ERROR_BOUND)
        p, i, d = (v // PID_DIV for v in self.pid)
        p_term = bound(error * p, TERM_BOUND)
        d_term = (error - self.pos_error) * d
        self.pos_error = error
        self.acc_error = bound(c_div(self.acc_error * 3 + error, 4), ACC_ERROR_BOUND)
        i_term = bound(self.acc_error * i, TERM_BOUND)
        total = c_div(p_term + i_term + d_term, 2)
        if abs(total) > 100:
            self.overloaded = 1
        self.actual = bound(total, 100)
