"""LCP direct commands (telegram types 0x00 / 0x80): motors, sensors, I2C, programs.

Each command is a frozen dataclass whose fields carry their wire form (:mod:`nxtsim.link.telegram`);
:mod:`nxtsim.link.lcp` encodes and decodes them. Their replies are in
:mod:`nxtsim.link.direct_replies`.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum
from typing import ClassVar

from nxtsim.link.telegram import (
    Status,
    TelegramError,
    filename_field,
    hex_preview,
    pack_fields,
    unpack_fields,
    wire_field,
)
from nxtsim.robot.brick import US_DISTANCE_QUERY, US_DISTANCE_REGISTER, US_I2C_ADDRESS
from nxtsim.robot.firmware import OutputMode, RunState, SensorMode, SensorType
from nxtsim.robot.firmware import RegulationMode as Regulation

__all__ = [
    "LS_MAX_BYTES",
    "PORT_ALL",
    "US_I2C_ADDRESS",
    "US_DISTANCE_REGISTER",
    "US_DISTANCE_QUERY",
    "Opcode",
    "OutputMode",
    "Regulation",
    "RunState",
    "SensorType",
    "SensorMode",
    "Command",
    "StartProgram",
    "StopProgram",
    "PlayTone",
    "SetOutputState",
    "SetInputMode",
    "GetOutputState",
    "GetInputValues",
    "ResetMotorPosition",
    "GetBatteryLevel",
    "KeepAlive",
    "LsGetStatus",
    "LsWrite",
    "LsRead",
    "GetCurrentProgramName",
    "COMMANDS",
]

LS_MAX_BYTES = 16  # bytes: the most a low-speed (I2C) transaction writes or reads
PORT_ALL = 0xFF  #: SETOUTPUTSTATE's port value addressing all three outputs


class Opcode(IntEnum):
    """Direct-command opcodes (byte 1): firmware 1.29's ``RC_*`` table (``c_cmd.iom``); 0x12
    (GETBUTTONSTATE) and 0x14..0x18 are reserved there, and the brick answers them 0xBE."""

    STARTPROGRAM = 0x00
    STOPPROGRAM = 0x01
    PLAYSOUNDFILE = 0x02
    PLAYTONE = 0x03
    SETOUTPUTSTATE = 0x04
    SETINPUTMODE = 0x05
    GETOUTPUTSTATE = 0x06
    GETINPUTVALUES = 0x07
    RESETINPUTSCALEDVALUE = 0x08
    MESSAGEWRITE = 0x09
    RESETMOTORPOSITION = 0x0A
    GETBATTERYLEVEL = 0x0B
    STOPSOUNDPLAYBACK = 0x0C
    KEEPALIVE = 0x0D
    LSGETSTATUS = 0x0E
    LSWRITE = 0x0F
    LSREAD = 0x10
    GETCURRENTPROGRAMNAME = 0x11
    MESSAGEREAD = 0x13
    DATALOGREAD = 0x19
    DATALOGSETTIMES = 0x1A
    BTGETCONTACTCOUNT = 0x1B
    BTGETCONTACTNAME = 0x1C
    BTGETCONNCOUNT = 0x1D
    BTGETCONNNAME = 0x1E
    SETPROPERTY = 0x1F
    GETPROPERTY = 0x20
    UPDATERESETCOUNT = 0x21


_OUT_PORTS = (0, 1, 2)
_IN_PORTS = (0, 1, 2, 3)
_RUN_STATES = tuple(int(r) for r in RunState)


@dataclass(frozen=True)
class Command:
    """Base of the commands; subclasses define ``OPCODE`` and their fields."""

    OPCODE: ClassVar[IntEnum]
    SYSTEM: ClassVar[bool] = False  # True for system commands (telegram type 0x01 / 0x81)

    def payload(self) -> bytes:
        """The bytes after the type and opcode."""
        return pack_fields(self)

    @classmethod
    def from_payload(cls, payload: bytes, telegram: bytes) -> Command:
        """The command whose bytes after the type and opcode are ``payload``."""
        return cls(*unpack_fields(cls, payload, cls.OPCODE.name, telegram))


@dataclass(frozen=True)
class StartProgram(Command):
    """STARTPROGRAM 0x00: run the program file ``name`` (``"wander1.rxe"``)."""

    name: str = filename_field()
    OPCODE: ClassVar[Opcode] = Opcode.STARTPROGRAM


@dataclass(frozen=True)
class StopProgram(Command):
    """STOPPROGRAM 0x01: stop the running program (0xEC NO_ACTIVE_PROGRAM if none)."""

    OPCODE: ClassVar[Opcode] = Opcode.STOPPROGRAM


@dataclass(frozen=True)
class PlayTone(Command):
    """PLAYTONE 0x03: a tone of ``frequency`` Hz (200..14000) for ``duration`` ms."""

    frequency: int = wire_field("H", 440, lo=200, hi=14000)  # Hz
    duration: int = wire_field("H", 100)  # ms
    OPCODE: ClassVar[Opcode] = Opcode.PLAYTONE


@dataclass(frozen=True)
class SetOutputState(Command):
    """SETOUTPUTSTATE 0x04: port (0..2, 0xFF all), power s8 (-100..100), mode bits
    (ON 1, BRAKE 2, REGULATED 4), regulation (0 idle, 1 speed, 2 sync), turn ratio s8
    (-100..100), run state (0 idle, 0x10 ramp-up, 0x20 running, 0x40 ramp-down), tacho limit u32
    (degrees, 0 = run forever)."""

    port: int = wire_field("B", allowed=_OUT_PORTS + (PORT_ALL,))
    power: int = wire_field("b", lo=-100, hi=100)  # %
    mode: int = wire_field("B", OutputMode.ON, hi=0x07)
    regulation: int = wire_field("B", Regulation.IDLE, hi=2)
    turn_ratio: int = wire_field("b", lo=-100, hi=100)  # %
    run_state: int = wire_field("B", RunState.RUNNING, allowed=_RUN_STATES)
    tacho_limit: int = wire_field("I")  # degrees
    OPCODE: ClassVar[Opcode] = Opcode.SETOUTPUTSTATE


@dataclass(frozen=True)
class SetInputMode(Command):
    """SETINPUTMODE 0x05: port (0..3), sensor type (touch 0x01, low-speed 9 V 0x0B, ...),
    sensor mode (raw 0x00, boolean 0x20, ...)."""

    port: int = wire_field("B", allowed=_IN_PORTS)
    sensor_type: int = wire_field("B", SensorType.SWITCH)
    sensor_mode: int = wire_field("B", SensorMode.BOOLEAN)
    OPCODE: ClassVar[Opcode] = Opcode.SETINPUTMODE


@dataclass(frozen=True)
class GetOutputState(Command):
    """GETOUTPUTSTATE 0x06: port (0..2); answered by ``GetOutputStateReply``."""

    port: int = wire_field("B", allowed=_OUT_PORTS)
    OPCODE: ClassVar[Opcode] = Opcode.GETOUTPUTSTATE


@dataclass(frozen=True)
class GetInputValues(Command):
    """GETINPUTVALUES 0x07: port (0..3); answered by ``GetInputValuesReply``."""

    port: int = wire_field("B", allowed=_IN_PORTS)
    OPCODE: ClassVar[Opcode] = Opcode.GETINPUTVALUES


@dataclass(frozen=True)
class ResetMotorPosition(Command):
    """RESETMOTORPOSITION 0x0A: port (0..2), relative (bool). ``relative=True`` resets the block
    tacho count (position relative to the last movement), ``False`` the rotation count (the
    program's position, NXC ``ResetRotationCount``)."""

    port: int = wire_field("B", allowed=_OUT_PORTS)
    relative: bool = wire_field("?", False)
    OPCODE: ClassVar[Opcode] = Opcode.RESETMOTORPOSITION


@dataclass(frozen=True)
class GetBatteryLevel(Command):
    """GETBATTERYLEVEL 0x0B; answered by ``GetBatteryLevelReply`` (mV)."""

    OPCODE: ClassVar[Opcode] = Opcode.GETBATTERYLEVEL


@dataclass(frozen=True)
class KeepAlive(Command):
    """KEEPALIVE 0x0D: resets the brick's sleep timer (ordinary traffic does not); answered by
    ``KeepAliveReply`` (the sleep limit in ms)."""

    OPCODE: ClassVar[Opcode] = Opcode.KEEPALIVE


@dataclass(frozen=True)
class LsGetStatus(Command):
    """LSGETSTATUS 0x0E: port (0..3); the reply says how many bytes are ready to read, or status
    0x20 PENDING while the I2C transaction runs."""

    port: int = wire_field("B", allowed=_IN_PORTS)
    OPCODE: ClassVar[Opcode] = Opcode.LSGETSTATUS


@dataclass(frozen=True)
class LsWrite(Command):
    """LSWRITE 0x0F: port (0..3), tx length u8, rx length u8 (0..16), tx data (1..16 bytes). For
    the ultrasonic sensor, ``data = US_DISTANCE_QUERY`` with ``rx_length = 1`` reads the distance
    register."""

    port: int = wire_field("B", allowed=_IN_PORTS)
    rx_length: int = wire_field("B", 1, hi=LS_MAX_BYTES)  # bytes
    data: bytes = US_DISTANCE_QUERY
    OPCODE: ClassVar[Opcode] = Opcode.LSWRITE

    def __post_init__(self) -> None:
        if not isinstance(self.data, bytes) or not 1 <= len(self.data) <= LS_MAX_BYTES:
            n = len(self.data) if isinstance(self.data, bytes | bytearray) else self.data
            raise TelegramError(
                f"LSWRITE data must be 1..{LS_MAX_BYTES} bytes, got {n!r}",
                Status.ILLEGAL_SIZE,
                Opcode.LSWRITE,
            )

    def payload(self) -> bytes:
        return bytes((self.port, len(self.data), self.rx_length)) + self.data

    @classmethod
    def from_payload(cls, payload: bytes, telegram: bytes) -> LsWrite:
        if len(payload) < 3:
            raise TelegramError(
                f"LSWRITE telegram has {len(telegram)} bytes, at least 6 "
                f"expected: {hex_preview(telegram)}",
                Status.INSANE_PACKET,
                cls.OPCODE,
            )
        port, tx_len, rx_len = payload[0], payload[1], payload[2]
        data = payload[3:]
        if not 1 <= tx_len <= LS_MAX_BYTES:
            raise TelegramError(
                f"LSWRITE byte 3 (tx length) is {tx_len}: allowed 1..{LS_MAX_BYTES}",
                Status.ILLEGAL_SIZE,
                cls.OPCODE,
            )
        if len(data) != tx_len:
            raise TelegramError(
                f"LSWRITE byte 3 (tx length) says {tx_len} data bytes but "
                f"{len(data)} follow: {hex_preview(telegram)}",
                Status.INSANE_PACKET,
                cls.OPCODE,
            )
        return cls(port, rx_len, bytes(data))


@dataclass(frozen=True)
class LsRead(Command):
    """LSREAD 0x10: port (0..3); answered by ``LsReadReply``."""

    port: int = wire_field("B", allowed=_IN_PORTS)
    OPCODE: ClassVar[Opcode] = Opcode.LSREAD


@dataclass(frozen=True)
class GetCurrentProgramName(Command):
    """GETCURRENTPROGRAMNAME 0x11: the running program's file name (0xEC if none)."""

    OPCODE: ClassVar[Opcode] = Opcode.GETCURRENTPROGRAMNAME


#: every direct command this module knows, by opcode
COMMANDS: dict[int, type[Command]] = {
    c.OPCODE: c
    for c in (
        StartProgram,
        StopProgram,
        PlayTone,
        SetOutputState,
        SetInputMode,
        GetOutputState,
        GetInputValues,
        ResetMotorPosition,
        GetBatteryLevel,
        KeepAlive,
        LsGetStatus,
        LsWrite,
        LsRead,
        GetCurrentProgramName,
    )
}
