"""The emulated NXT: a LEGO direct-command (LCP) brick in front of a real :class:`Simulation`.

The far side of a serial link cannot be stepped, so the emulated brick runs in real time (or
``time_scale`` times real time): before each request, and at least every ``IDLE_TICK_S`` of wall
time (the server's tick, or :meth:`EmulatedNxt.start_clock` without a server), the simulation is
advanced to ``(wall time since start) x time_scale``. The simulation is not thread-safe: every
access goes through :attr:`EmulatedNxt.lock`. The server that carries the telegrams is
:class:`nxtsim.link.server.EmulatorServer`; ``nxtsim serve`` is :func:`nxtsim.link.serve.serve`.

Emulated devices (protocol facts as in :mod:`nxtsim.link.lcp`):

- motors: the brick's output module (:mod:`nxtsim.sim.devices.output_module`, the VM's too).
  SETOUTPUTSTATE sets mode, power, regulation, turn ratio, run state and tacho limit as firmware
  1.29 does (UPDATE_MODE, UPDATE_SPEED, UPDATE_TACHO_LIMIT; it resets no count); GETOUTPUTSTATE
  reports the run state and the tacho, block tacho and rotation counts; RESETMOTORPOSITION
  ``relative=True`` zeroes the block tacho count, ``False`` the rotation count. An output with no
  motor is a warning in the server log, once.
- sensors: GETINPUTVALUES answers whatever the device table (:mod:`nxtsim.sim.devices`) encodes
  for the port's type and mode (touch raw 183 pressed / 1023 released; light and sound raw
  0..1023, more signal fewer counts, scaled 0..100 % in PCTFULLSCALE). SETINPUTMODE of a type
  the port's device does not answer is a warning in the server log, once.
- the ultrasonic sensor (type 0x0B): :mod:`nxtsim.link.emulated_i2c`.
- GETBATTERYLEVEL (mV), KEEPALIVE (the sleep limit in ms; it restarts the sleep timer: the brick
  switches itself off and drops the link after ``sleep_limit_ms`` of brick time without one; 0:
  never).
- sound, mailboxes (:attr:`EmulatedNxt.mailboxes`, :mod:`nxtsim.robot.mailboxes`), I/O maps
  (:mod:`nxtsim.link.iomap`), versions, the brick's name and the other commands firmware 1.29
  answers: :mod:`nxtsim.link.emulator_commands`.
- files (system commands): :mod:`nxtsim.link.brick_files`. STARTPROGRAM hands the program file to
  ``program_runner(name, rxe, brick_files)`` (a virtual machine), with ``mailboxes=`` the
  brick's :class:`~nxtsim.robot.mailboxes.Mailboxes` if the runner takes that keyword; a
  missing file is 0xC0, as on the brick; without a runner it answers 0xEC NO_ACTIVE_PROGRAM and
  says why in the server log. The runner may return an object with ``stop()`` (called by
  STOPPROGRAM), ``running`` (False once the program ended) and ``screen`` (its LCD, for
  READIOMAP).
"""

from __future__ import annotations

import sys
import threading
import time
from collections.abc import Callable, Sequence
from typing import Any

from nxtsim.errors import NxtsimError, ProtocolError, RunError
from nxtsim.link import emulator_commands, lcp
from nxtsim.link.brick_facts import MAX_TIME_SCALE, BrickFacts, check_time_scale, runner_extras
from nxtsim.link.brick_files import BrickFileSystem
from nxtsim.link.emulated_i2c import I2C_BYTE_MS, US_STRINGS, I2cPort
from nxtsim.link.faults import FAULT_KINDS, Fault, parse_fault
from nxtsim.link.iomap import IoMaps, SoundState
from nxtsim.link.lcp import Status
from nxtsim.link.server import EmulatorServer
from nxtsim.robot.brick import US_NO_ECHO
from nxtsim.robot.firmware import UpdateFlag
from nxtsim.robot.mailboxes import Mailboxes
from nxtsim.robot.ports import sensor_name
from nxtsim.sim.devices import mode_note
from nxtsim.sim.devices.output_module import output_ports

__all__ = [
    "FAULT_KINDS",
    "Fault",
    "parse_fault",
    "EmulatedNxt",
    "EmulatorServer",
    "ProgramRunner",
    "I2C_BYTE_MS",
    "DEFAULT_SLEEP_LIMIT_MS",
    "MAX_TIME_SCALE",
    "US_STRINGS",
]

DEFAULT_SLEEP_LIMIT_MS = 10 * 60 * 1000  # ms: the brick's default sleep timer (10 min)
#: the emulated brick's Bluetooth address: LEGO's OUI 00:16:53, then "NXT", then the 7th byte 0
DEFAULT_BT_ADDRESS = bytes((0x00, 0x16, 0x53, 0x4E, 0x58, 0x54, 0x00))
LINKS = ("bluetooth", "usb")  # what the client is on: USB-only commands differ
#: ``program_runner(name, rxe, brick_files)``: runs a program file; may return a handle
ProgramRunner = Callable[[str, bytes, dict], Any]


class EmulatedNxt(BrickFacts):
    """The brick: decodes a telegram, acts on the simulation, encodes the reply.

    ``handle(telegram)`` returns the reply telegram, or None for a no-reply command (and for
    malformed no-reply telegrams, which a brick ignores). ``advance()`` moves simulated time to the
    wall clock. Both lock the simulation.
    """

    def __init__(
        self,
        sim: Any,
        *,
        time_scale: float = 1.0,
        faults: Sequence[Fault] = (),
        clock: Callable[[], float] = time.monotonic,
        sleep_limit_ms: int = DEFAULT_SLEEP_LIMIT_MS,
        program_runner: ProgramRunner | None = None,
        log: Callable[[str], None] | None = None,
        link: str = "bluetooth",
    ) -> None:
        self.sim = sim
        self.brick = sim.brick
        self.time_scale = check_time_scale(time_scale)
        self.faults = {f.kind: f for f in faults}
        self.lock = threading.RLock()
        self._clock = clock
        self._t0 = clock()
        self.sim_ms = 0  # brick time the simulation has been advanced to (ms)
        self.sleep_limit_ms = int(sleep_limit_ms)
        self.last_keepalive_ms = 0.0
        self.asleep = False
        self.files = BrickFileSystem()
        if link not in LINKS:
            raise RunError(f"link must be one of {', '.join(LINKS)}, got {link!r}")
        self.link = link
        self.warnings: list[str] = []  # what the brick does not model, said once each
        self.mailboxes = Mailboxes()  # the program's message queues (nxtsim.robot.mailboxes)
        self.sound = SoundState()
        self.brick_name = b"NXT"
        self.bt_address = DEFAULT_BT_ADDRESS
        self.datalog_sync_time = 0
        self.program_runner = program_runner
        self.program: tuple[str, Any] | None = None  # (name, the runner's handle)
        self.log = log or (lambda text: print(text, file=sys.stderr, flush=True))
        #: the output module (ports A..C), shared with a program the brick runs
        self.ports = output_ports(self.brick, warn=self.warn_once)
        self._in = {p: (lcp.SensorType.NO_SENSOR, lcp.SensorMode.RAW) for p in range(4)}
        self._i2c = {p: I2cPort(lambda p=p: self._distance(p)) for p in range(4)}
        self._lswrites = 0
        self.iomaps = IoMaps(self, self.warn_once)
        self._clock_stop: threading.Event | None = None
        self.requests = 0  # telegrams handled
        self.counts: dict[str, int] = {}  # per opcode name
        low = self.faults.get("low-battery")
        if low is not None:
            self._set_low_battery(low.n)

    # ------------------------------------------------------------------ time
    def brick_ms(self) -> float:
        """Brick time (ms) at this wall instant: wall time since the start x time_scale."""
        return (self._clock() - self._t0) * 1000.0 * self.time_scale

    def advance(self) -> None:
        """Advance the simulation to the wall clock (whole ms), checking the sleep timer."""
        with self.lock:
            delta = int(self.brick_ms() - self.sim_ms)
            if delta >= 1:
                handle = self.program[1] if self.program is not None else None
                if getattr(handle, "running", False) and hasattr(handle, "advance"):
                    handle.advance(delta)  # a running program moves the world with its VM
                else:
                    self.ports.advance(delta)
                self.sim_ms += delta
            limit = self.sleep_limit_ms  # 0: never sleeps, as on the brick
            if limit and self.sim_ms - self.last_keepalive_ms > limit:
                self.asleep = True

    def wake(self) -> None:
        """Switched on again (a new client after the brick slept): the sleep timer restarts."""
        with self.lock:
            self.asleep = False
            self.last_keepalive_ms = self.sim_ms

    def _set_low_battery(self, mv: int) -> None:
        set_battery = getattr(self.sim, "set_battery", None)
        if set_battery is None:
            return
        # the reading sags below the open-circuit voltage: aim at mv with the motors idle
        volts = mv / 1000.0
        for _ in range(4):
            set_battery(volts)
            volts += (mv - self.brick.battery_level()) / 1000.0

    # ------------------------------------------------------------------ dispatch
    def handle(self, telegram: bytes) -> bytes | None:
        """The reply telegram to ``telegram`` (None when no reply is due)."""
        want_reply = len(telegram) >= 1 and telegram[0] in (lcp.DIRECT_REPLY, lcp.SYSTEM_REPLY)
        try:
            command, want_reply = lcp.decode_command(telegram)
        except ProtocolError as exc:
            status = getattr(exc, "status", Status.INSANE_PACKET)
            opcode = telegram[1] if len(telegram) > 1 else 0
            return bytes((lcp.REPLY, opcode, status)) if want_reply else None
        with self.lock:
            self.advance()
            self.requests += 1
            name = command.OPCODE.name
            self.counts[name] = self.counts.get(name, 0) + 1
            try:
                reply = self._execute(command)
            except NxtsimError:
                reply = _status_only(command, Status.BAD_ARGUMENTS)
        return lcp.encode_reply(reply) if want_reply else None

    def _execute(self, c: lcp.Command) -> lcp.Reply:
        extra = emulator_commands.execute(self, c)  # sound, mailboxes, I/O maps, name, ...
        if extra is not None:
            return extra
        if c.SYSTEM:
            return self.files.execute(c)
        ok = Status.SUCCESS
        if isinstance(c, lcp.SetOutputState):
            for p in (0, 1, 2) if c.port == lcp.PORT_ALL else (c.port,):
                self._set_output(p, c)
            return lcp.StatusReply(ok, c.OPCODE)
        if isinstance(c, lcp.GetOutputState):
            p = self.ports.ports[c.port]
            tacho, block, rotation = self.ports.counts(c.port)
            return lcp.GetOutputStateReply(
                ok, c.port, p.power, p.mode, p.reg_mode, p.turn_ratio, p.state,
                p.tacho_limit, tacho, block, rotation,
            )  # fmt: skip
        if isinstance(c, lcp.ResetMotorPosition):
            flag = UpdateFlag.RESET_BLOCK_COUNT if c.relative else UpdateFlag.RESET_ROTATION_COUNT
            self.ports.update(c.port, flag)
            return lcp.StatusReply(ok, c.OPCODE)
        if isinstance(c, lcp.SetInputMode):
            self._in[c.port] = (c.sensor_type, c.sensor_mode)
            if c.sensor_type != lcp.SensorType.NO_SENSOR:
                note = self.brick.input_device_note(c.port, c.sensor_type)
                if note:
                    self.warn_once(f"{sensor_name(c.port)}: {note}")
            if mode_note(c.sensor_mode):
                self.warn_once(f"{sensor_name(c.port)}: {mode_note(c.sensor_mode)}")
            return lcp.StatusReply(ok, c.OPCODE)
        if isinstance(c, lcp.GetInputValues):
            return self._input_values(c.port)
        if isinstance(c, lcp.GetBatteryLevel):
            return lcp.GetBatteryLevelReply(ok, int(self.brick.battery_level()))
        if isinstance(c, lcp.KeepAlive):
            self.last_keepalive_ms = self.sim_ms
            return lcp.KeepAliveReply(ok, self.sleep_limit_ms)
        if isinstance(c, lcp.LsWrite | lcp.LsGetStatus | lcp.LsRead):
            return self._low_speed(c)
        return self._program(c)

    # ------------------------------------------------------------------ programs
    def _program(self, c: lcp.Command) -> lcp.Reply:
        running = self.program is not None and getattr(self.program[1], "running", True)
        if not running:
            self.program = None
        if isinstance(c, lcp.GetCurrentProgramName):
            if self.program is None:
                return lcp.GetCurrentProgramNameReply(Status.NO_ACTIVE_PROGRAM)
            return lcp.GetCurrentProgramNameReply(Status.SUCCESS, self.program[0])
        if isinstance(c, lcp.StopProgram):
            if self.program is None:
                return lcp.StatusReply(Status.NO_ACTIVE_PROGRAM, c.OPCODE)
            stop = getattr(self.program[1], "stop", None)
            if stop is not None:
                stop()
            self.program = None
            self.mailboxes.clear()
            return lcp.StatusReply(Status.SUCCESS, c.OPCODE)
        assert isinstance(c, lcp.StartProgram)
        rxe = self.files.files.get(c.name)
        if rxe is None:
            self.log(f"STARTPROGRAM {c.name!r}: no such file on the brick")
            return lcp.StatusReply(Status.OUT_OF_RANGE, c.OPCODE)  # as 1.29: 0xC0
        if self.program_runner is None:
            self.log(
                f"STARTPROGRAM {c.name!r}: this emulated brick has no program runner (virtual "
                f"machine) installed, so it cannot run programs; answered 0xEC NO_ACTIVE_PROGRAM"
            )
            return lcp.StatusReply(Status.NO_ACTIVE_PROGRAM, c.OPCODE)
        if self.program is not None:
            self._program(lcp.StopProgram())
        self.mailboxes.clear()  # the queues live in the new program's dataspace
        extra = runner_extras(self.program_runner, {"mailboxes": self.mailboxes})
        self.program = (c.name, self.program_runner(c.name, rxe, self.files.files, **extra))
        return lcp.StatusReply(Status.SUCCESS, c.OPCODE)

    # ------------------------------------------------------------------ what other modules see
    def output_state(self, port: int) -> lcp.GetOutputStateReply:
        """What GETOUTPUTSTATE answers for ``port`` (Output.mod's I/O map shows the same)."""
        return self._execute(lcp.GetOutputState(port))

    def input_values(self, port: int) -> lcp.GetInputValuesReply:
        """What GETINPUTVALUES answers for ``port`` (Input.mod's I/O map shows the same)."""
        return self._input_values(port)

    def input_mode(self, port: int) -> int:
        """The sensor mode SETINPUTMODE last set on ``port``."""
        return int(self._in[port][1])

    def reset_tacho_count(self, port: int) -> None:
        """UPDATERESETCOUNT: the tacho count restarts from 0 (the output module's RESET_COUNT)."""
        self.ports.update(port, UpdateFlag.RESET_COUNT)

    # ------------------------------------------------------------------ motors
    @property
    def outputs(self) -> dict[int, lcp.SetOutputState]:
        """Each output port's fields as a SETOUTPUTSTATE would set them now (run state: the
        port's own)."""
        return {
            i: lcp.SetOutputState(
                i, p.power, p.mode, p.reg_mode, p.turn_ratio, p.state, p.tacho_limit
            )  # fmt: skip
            for i, p in enumerate(self.ports.ports)
        }

    def _set_output(self, port: int, c: lcp.SetOutputState) -> None:
        """SETOUTPUTSTATE as the firmware's command module applies it: the fields, then the
        flags UPDATE_MODE, UPDATE_SPEED and UPDATE_TACHO_LIMIT (no count is reset)."""
        flags = UpdateFlag.UPDATE_MODE | UpdateFlag.UPDATE_SPEED | UpdateFlag.UPDATE_TACHO_LIMIT
        self.ports.update(
            port, flags, mode=c.mode, power=c.power, reg_mode=c.regulation,
            turn_ratio=c.turn_ratio, run_state=c.run_state, tacho_limit=c.tacho_limit,
        )  # fmt: skip

    # ------------------------------------------------------------------ sensors
    def _distance(self, port: int) -> int:
        try:
            return int(self.brick.sensor_us(port))
        except NxtsimError:
            return US_NO_ECHO  # no ultrasonic sensor on this port: no echo

    def _low_speed(self, c: lcp.Command) -> lcp.Reply:
        port = self._i2c[c.port]
        now = self.brick_ms()
        if isinstance(c, lcp.LsWrite):
            self._lswrites += 1
            busy = self.faults.get("i2c-busy")
            pend = self.faults.get("i2c-pending")
            status = port.write(
                c,
                self._in[c.port][0],
                now,
                busy is not None and self._lswrites % busy.n == 0,
                pend.n if pend is not None else 0,
            )
            return lcp.StatusReply(status, c.OPCODE)
        st = port.status(now)
        if isinstance(c, lcp.LsGetStatus):
            return lcp.LsGetStatusReply(st, len(port.result) if st == Status.SUCCESS else 0)
        return lcp.LsReadReply(st, port.result if st == Status.SUCCESS else b"")

    def _input_values(self, port: int) -> lcp.GetInputValuesReply:
        stype, smode = self._in[port]
        v = self.brick.input_values(port, stype, smode)  # the device table's encoding
        return lcp.GetInputValuesReply(
            Status.SUCCESS, port, True, False, stype, smode, v.raw, v.normalized, v.scaled, 0
        )


def _status_only(command: lcp.Command, status: int) -> lcp.Reply:
    cls = lcp.reply_class(command.OPCODE)
    if cls is lcp.StatusReply:
        return lcp.StatusReply(status, command.OPCODE)
    return cls(status)
