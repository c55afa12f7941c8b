"""The brick's I/O map on the Brick API: output ports (motors, encoders), input ports (every
modelled sensor), and the low-speed (I2C) channel that talks to the ultrasonic sensor.

Field numbers and flag bits are the firmware's (:mod:`nxtsim.robot.firmware`). The output module
is :mod:`nxtsim.sim.devices.output_module` (the emulator's too): TachoCount, BlockTachoCount and
RotationCount reset only on their flags, TachoLimit ends RUNNING/RAMPUP/RAMPDOWN moves, speed
regulation and synchronisation act every 100 ms. An input port reads its device through the
Brick's ``input_values`` (the device table, :mod:`nxtsim.sim.devices`): raw, normalised and scaled
as the firmware computes them for the type and mode the program set. A port set up for a sensor
the robot does not have there, or an output driven with no motor, is a warning
(:attr:`BrickIO.warnings`, summary.json), never a silent 0.
"""

from __future__ import annotations

import math

from nxtsim.errors import PortError
from nxtsim.robot.firmware import (
    INVALID_RELOAD_MS,
    INVALID_RELOAD_SOUND_MS,
    US_DISTANCE_REGISTER,
    US_I2C_ADDRESS,
    InputField,
    OutputField,
    SensorMode,
    SensorType,
    UpdateFlag,
)
from nxtsim.robot.ports import sensor_name
from nxtsim.sim.devices import mode_note
from nxtsim.sim.devices.output_module import output_ports
from nxtsim.sim.devices.ultrasonic import US_INFO_REGISTERS

__all__ = ["BrickIO", "US_ADDRESS"]

# output fields (the firmware's numbers, kept under the short names the VM's code uses)
F_FLAGS, F_MODE, F_POWER, F_ACTUAL = (OutputField.UPDATE_FLAGS, OutputField.OUTPUT_MODE,
                                      OutputField.POWER, OutputField.ACTUAL_SPEED)  # fmt: skip
F_TACHO, F_LIMIT, F_RUNSTATE, F_TURN = (OutputField.TACHO_COUNT, OutputField.TACHO_LIMIT,
                                        OutputField.RUN_STATE, OutputField.TURN_RATIO)  # fmt: skip
F_REGMODE, F_OVERLOAD, F_P, F_I, F_D = (OutputField.REG_MODE, OutputField.OVERLOAD,
                                        OutputField.REG_P_VALUE, OutputField.REG_I_VALUE,
                                        OutputField.REG_D_VALUE)  # fmt: skip
F_BLOCK, F_ROTATION = OutputField.BLOCK_TACHO_COUNT, OutputField.ROTATION_COUNT
UF_UPDATE_MODE, UF_UPDATE_SPEED = UpdateFlag.UPDATE_MODE, UpdateFlag.UPDATE_SPEED
UF_UPDATE_LIMIT, UF_RESET_COUNT = UpdateFlag.UPDATE_TACHO_LIMIT, UpdateFlag.RESET_COUNT
UF_UPDATE_PID = UpdateFlag.UPDATE_PID_VALUES
UF_RESET_BLOCK, UF_RESET_ROTATION = UpdateFlag.RESET_BLOCK_COUNT, UpdateFlag.RESET_ROTATION_COUNT
# input fields and types
I_TYPE, I_MODE, I_RAW = InputField.TYPE, InputField.INPUT_MODE, InputField.RAW_VALUE
I_NORM, I_SCALED, I_INVALID = (InputField.NORMALIZED_VALUE, InputField.SCALED_VALUE,
                               InputField.INVALID_DATA)  # fmt: skip
TYPE_SWITCH, TYPE_LOWSPEED, TYPE_LOWSPEED_9V = (SensorType.SWITCH, SensorType.LOWSPEED,
                                                SensorType.LOWSPEED_9V)  # fmt: skip
MODE_BOOLEAN = SensorMode.BOOLEAN
_SOUND_TYPES = (SensorType.SOUND_DB, SensorType.SOUND_DBA)
# low speed
US_ADDRESS = US_I2C_ADDRESS  # the LEGO ultrasonic sensor's I2C address
I2C_BIT_RATE = 9600  # bit/s of the NXT's low-speed port (NXT Hardware Developer Kit)
I2C_BITS_PER_BYTE = 9  # 8 data bits and the acknowledge
I2C_SETUP_MS = 1  # one low-speed module pass to start the transaction
STAT_COMM_PENDING, ERR_COMM_CHAN_NOT_READY, ERR_COMM_BUS_ERR = 32, -32, -35
ERR_COMM_CHAN_INVALID, ERR_INVALID_SIZE = -33, -19
LS_BUFFER_SIZE = 16  # bytes (SIZE_OF_LSBUF)
US_REGISTERS = {**US_INFO_REGISTERS, 0x41: b"\x02"}  # 0x41: the command (continuous measurement)
US_MEASUREMENT = US_DISTANCE_REGISTER  # first of the eight measurement registers


class _LowSpeed:
    __slots__ = ("ready_ms", "request", "reply_len", "inbuf", "error")

    def __init__(self) -> None:
        self.ready_ms = -1
        self.request = b""
        self.reply_len = 0
        self.inbuf = b""
        self.error = False


class BrickIO:
    """The I/O map of one program run, bound to a Brick and the VM's clock."""

    def __init__(self, vm, brick):
        self.vm = vm
        self.brick = brick
        self.out = [[0] * 15 for _ in range(3)]
        self.inp = [[0] * 6 for _ in range(4)]
        self.invalid_until = [0] * 4
        self.ls = [_LowSpeed() for _ in range(4)]
        self.motor_commands = 0
        #: what the program asked of hardware the robot does not have (summary.json ``warnings``)
        self.warnings: list[str] = []
        self.ports = output_ports(brick)
        self.ports.on_event = lambda port, what: vm.log("motor", port, what, 0)
        for port in range(3):  # a program starts with its counters at 0
            self.ports.zero_counts(port)
        for port, row in enumerate(self.out):
            row[F_P], row[F_I], row[F_D] = self.ports.ports[port].pid

    def warn(self, note: str) -> None:
        """Record ``note`` once (and tell the brick's output module, whose hook the emulated
        brick's server log is)."""
        if note not in self.warnings:
            self.warnings.append(note)
            self.ports.warn(note)

    def all_warnings(self) -> list[str]:
        """This run's warnings: the input ports' and the output module's."""
        return self.warnings + [w for w in self.ports.warnings if w not in self.warnings]

    # ------------------------------------------------------------------ time
    def advance(self, ms: int) -> None:
        """Move the world ``ms`` ms on, the output module acting as it goes."""
        self.ports.advance(ms)

    # ------------------------------------------------------------------ outputs
    def set_output(self, port: int, fields: list[tuple[int, int]]) -> None:
        """SETOUT on one port: store the fields, then carry out the update flags."""
        row = self.out[port]
        for f, v in fields:
            row[f] = v
        flags = row[F_FLAGS]
        if not flags:
            return
        self.vm.sync()
        values = {
            "mode": row[F_MODE], "power": row[F_POWER], "reg_mode": row[F_REGMODE],
            "turn_ratio": row[F_TURN], "run_state": row[F_RUNSTATE], "tacho_limit": row[F_LIMIT],
        }  # fmt: skip
        if flags & UF_UPDATE_PID:
            values["pid"] = [row[F_P], row[F_I], row[F_D]]
        self.ports.update(port, flags, **values)
        row[F_FLAGS] = 0
        if flags & (UF_UPDATE_MODE | UF_UPDATE_SPEED):
            self.motor_commands += 1
            self.vm.log("motor", port, self._describe(port), row[F_POWER])

    def _describe(self, port: int) -> str:
        p = self.ports.ports[port]
        how = p.applied[0] if p.applied else "coast"
        return how if self.brick_has_motor(port) else how + " (no motor)"

    def brick_has_motor(self, port: int) -> bool:
        try:
            self.brick.motor_rotation_count(port)
        except PortError:
            return False
        return True

    def get_output(self, port: int, field: int) -> int:
        """GETOUT: a counter or state of the output module now, or a stored field."""
        row = self.out[port]
        if field in (F_TACHO, F_BLOCK, F_ROTATION, F_RUNSTATE, F_ACTUAL, F_OVERLOAD):
            self.vm.sync()
            p = self.ports.ports[port]
            if field == F_RUNSTATE:
                return p.state
            if field == F_ACTUAL:
                return p.actual
            if field == F_OVERLOAD:
                return p.overloaded
            counts = self.ports.counts(port)
            k = 0 if field == F_TACHO else 1 if field == F_BLOCK else 2
            self.vm.log("encoder", port, ("tacho", "block", "rotation")[k], counts[k])
            return counts[k]
        return row[field]

    def shutdown(self) -> None:
        """What the firmware does when a program ends: every output floats."""
        for port in range(3):
            if self.out[port][F_MODE] & 1:  # a motor left on (MOTORON)
                self.ports.update(port, UF_UPDATE_MODE | UF_UPDATE_SPEED, mode=0, power=0,
                                  run_state=0)  # fmt: skip
                self.vm.log("motor", port, "coast (program ended)", 0)

    # ------------------------------------------------------------------ inputs
    def set_input(self, port: int, field: int, value: int) -> None:
        """SETIN: a type change makes the data invalid for 20 ms (300 ms for the sound sensor);
        InvalidData set by the program holds until the next pass."""
        row = self.inp[port]
        now = self.vm.tick
        if field == I_TYPE and value != row[I_TYPE]:
            reload = INVALID_RELOAD_SOUND_MS if value in _SOUND_TYPES else INVALID_RELOAD_MS
            self.invalid_until[port] = now + reload
            self._check_device(port, value)
        elif field == I_INVALID and value:
            self.invalid_until[port] = max(self.invalid_until[port], now + 1)
        elif field == I_MODE and mode_note(value):
            self.warn(f"{sensor_name(port)}: {mode_note(value)}")
        row[field] = value

    def _check_device(self, port: int, sensor_type: int) -> None:
        """Warn when ``sensor_type`` on ``port`` is not what the robot has there."""
        if sensor_type == SensorType.NO_SENSOR:
            return
        note = self.brick.input_device_note(port, sensor_type)
        if note:
            self.warn(f"{sensor_name(port)}: {note}")

    def get_input(self, port: int, field: int) -> int:
        """GETIN: the device's raw, normalised or scaled value read now, or a stored field."""
        row = self.inp[port]
        if field == I_INVALID:
            return 1 if self.vm.tick < self.invalid_until[port] else 0
        if field not in (I_RAW, I_NORM, I_SCALED):
            return row[field]
        stype, smode = row[I_TYPE], row[I_MODE]
        if stype in (SensorType.NO_SENSOR, TYPE_LOWSPEED, TYPE_LOWSPEED_9V):
            return row[field]
        self.vm.sync()
        v = self.brick.input_values(port, stype, smode)
        value = v.raw if field == I_RAW else v.normalized if field == I_NORM else v.scaled
        self.vm.log("sensor", port, ("raw", "normalized", "scaled")[field - I_RAW], value)
        return value

    # ------------------------------------------------------------------ low speed
    def _ls_ready(self, port: int) -> int | None:
        """None if the port is a configured low-speed port, else the error status."""
        if not 0 <= port < 4:
            return ERR_COMM_CHAN_INVALID
        if self.inp[port][I_TYPE] not in (TYPE_LOWSPEED, TYPE_LOWSPEED_9V):
            return ERR_COMM_CHAN_NOT_READY
        if self.vm.tick < self.invalid_until[port]:
            return ERR_COMM_CHAN_NOT_READY
        return None

    def ls_write(self, port: int, data: bytes, reply_len: int) -> int:
        """CommLSWrite: start a transaction; the reply is ready after the bus time."""
        err = self._ls_ready(port)
        if err is not None:
            return err
        if len(data) > LS_BUFFER_SIZE or reply_len > LS_BUFFER_SIZE:
            return ERR_INVALID_SIZE
        ch = self.ls[port]
        if self.vm.tick < ch.ready_ms:
            return ERR_COMM_CHAN_NOT_READY
        wire_bytes = len(data) + (1 + reply_len if reply_len else 0)
        bus_ms = math.ceil(wire_bytes * I2C_BITS_PER_BYTE * 1000 / I2C_BIT_RATE)
        ch.ready_ms = self.vm.tick + I2C_SETUP_MS + bus_ms
        ch.request, ch.reply_len, ch.inbuf = bytes(data), reply_len, b""
        ch.error = None  # resolved when the transaction completes
        return 0

    def _complete(self, port: int) -> None:
        ch = self.ls[port]
        if ch.error is not None or self.vm.tick < ch.ready_ms:
            return
        req = ch.request
        ch.error = False
        if len(req) < 1 or req[0] != US_ADDRESS:
            ch.error = True  # nobody answers at that address
            return
        if not ch.reply_len:
            return
        reg = req[1] if len(req) > 1 else 0
        if reg >= US_MEASUREMENT:
            self.vm.sync()
            try:
                cm = int(self.brick.sensor_us(port))
            except PortError:
                ch.error = True
                return
            self.vm.log("ultrasonic", port, "cm", cm)
            regs = bytes([cm]) + bytes([255] * 7)
            data = regs[reg - US_MEASUREMENT :]
        else:
            base = max((r for r in US_REGISTERS if r <= reg), default=0)
            data = US_REGISTERS[base].ljust(8, b"\0")[reg - base :]
        ch.inbuf = data[: ch.reply_len].ljust(ch.reply_len, b"\0")

    def ls_status(self, port: int) -> tuple[int, int]:
        """CommLSCheckStatus: (status, bytes ready)."""
        err = self._ls_ready(port)
        if err is not None:
            return err, 0
        self._complete(port)
        ch = self.ls[port]
        if ch.error is None:
            return STAT_COMM_PENDING, 0
        if ch.error:
            return ERR_COMM_BUS_ERR, 0
        return 0, len(ch.inbuf)

    def ls_read(self, port: int, count: int) -> tuple[int, bytes]:
        """CommLSRead: (status, up to ``count`` bytes of the reply)."""
        status, ready = self.ls_status(port)
        if status < 0 or status == STAT_COMM_PENDING or not ready:
            return status, b""
        ch = self.ls[port]
        data, ch.inbuf = ch.inbuf[:count], ch.inbuf[count:]
        return 0, data
