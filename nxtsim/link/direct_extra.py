"""The rest of firmware 1.29's direct commands: sound files, mailboxes, the datalog, Bluetooth
tables, properties, and their replies.

Written from the LCP documents and firmware 1.29's remote-command table (``c_cmd.c``,
``cCmdHandleRemoteCommands``): which bytes each command carries and which the brick answers. The
codec is in :mod:`nxtsim.link.lcp`; what the emulated brick does with them is in
:mod:`nxtsim.link.emulator_commands`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

from nxtsim.link.direct import Command, Opcode
from nxtsim.link.direct_replies import Reply, StatusReply
from nxtsim.link.telegram import (
    Status,
    TelegramError,
    filename_field,
    hex_preview,
    wire_field,
)

__all__ = [
    "MAX_MESSAGE_BYTES",
    "MAX_DATALOG_BYTES",
    "BT_NAME_BYTES",
    "Property",
    "PlaySoundFile",
    "ResetInputScaledValue",
    "MessageWrite",
    "StopSoundPlayback",
    "MessageRead",
    "DatalogRead",
    "DatalogSetTimes",
    "BtGetContactCount",
    "BtGetContactName",
    "BtGetConnCount",
    "BtGetConnName",
    "SetProperty",
    "GetProperty",
    "UpdateResetCount",
    "MessageReadReply",
    "DatalogReadReply",
    "BtCountReply",
    "BtGetContactCountReply",
    "BtGetConnCountReply",
    "BtNameReply",
    "BtGetContactNameReply",
    "BtGetConnNameReply",
    "GetPropertyReply",
    "EXTRA_COMMANDS",
    "EXTRA_REPLIES",
]

MAX_MESSAGE_BYTES = 59  # bytes: a mailbox message with its NUL (MAX_MESSAGE_SIZE in c_cmd.h)
MAX_DATALOG_BYTES = 60  # bytes: one datalog record (MAX_DATALOG_SIZE in c_cmd.h)
BT_NAME_BYTES = 17  # bytes: a Bluetooth name field in a reply (SIZE_OF_BT_NAME + 1)
_IN_PORTS = (0, 1, 2, 3)
_OUT_PORTS = (0, 1, 2)


class Property:
    """SETPROPERTY / GETPROPERTY selectors (``RC_PROP_*``) and their value sizes in bytes."""

    BT_ON_OFF = 0  # u8: Bluetooth on (1) or off (0)
    SOUND_LEVEL = 1  # u8: volume 0..4
    SLEEP_TIMEOUT = 2  # u32: ms before the brick switches itself off
    SIZES: ClassVar[dict[int, int]] = {BT_ON_OFF: 1, SOUND_LEVEL: 1, SLEEP_TIMEOUT: 4}


def _count_and_data(
    what: str, payload: bytes, telegram: bytes, at: int, limit: int
) -> tuple[int, bytes]:
    """The count byte at ``payload[at]`` and the data after it, checked against each other."""
    if len(payload) < at + 1:
        raise TelegramError(
            f"{what} telegram has {len(telegram)} bytes, too short: {hex_preview(telegram)}"
        )
    count, data = payload[at], bytes(payload[at + 1 :])
    if count > limit:
        raise TelegramError(
            f"{what} byte {at + len(telegram) - len(payload)} (size) is {count}: allowed 0..{limit}",
            Status.OUT_OF_RANGE,
        )
    return count, data


@dataclass(frozen=True)
class PlaySoundFile(Command):
    """PLAYSOUNDFILE 0x02: play sound file ``name`` (``"! Click.rso"``) once or in a loop."""

    loop: bool = wire_field("?", False)
    name: str = filename_field()
    OPCODE: ClassVar[Opcode] = Opcode.PLAYSOUNDFILE


@dataclass(frozen=True)
class ResetInputScaledValue(Command):
    """RESETINPUTSCALEDVALUE 0x08: port (0..3); zeroes the scaled value (a counter's count)."""

    port: int = wire_field("B", allowed=_IN_PORTS)
    OPCODE: ClassVar[Opcode] = Opcode.RESETINPUTSCALEDVALUE


@dataclass(frozen=True)
class MessageWrite(Command):
    """MESSAGEWRITE 0x09: inbox (queue 0..19), size u8, the message (NUL-terminated, 1..59
    bytes with the NUL). The brick checks the NUL and the inbox, not the codec."""

    inbox: int = wire_field("B")
    data: bytes = field(default=b"\0", metadata={})
    OPCODE: ClassVar[Opcode] = Opcode.MESSAGEWRITE

    def payload(self) -> bytes:
        return bytes((self.inbox, len(self.data))) + self.data

    @classmethod
    def from_payload(cls, payload: bytes, telegram: bytes) -> MessageWrite:
        if len(payload) < 2:
            raise TelegramError(
                f"MESSAGEWRITE telegram has {len(telegram)} bytes, at least 4 expected: "
                f"{hex_preview(telegram)}"
            )
        size, data = payload[1], bytes(payload[2:])
        if size != len(data):
            raise TelegramError(
                f"MESSAGEWRITE byte 3 (size) says {size} bytes but {len(data)} follow: "
                f"{hex_preview(telegram)}"
            )
        return cls(payload[0], data)


@dataclass(frozen=True)
class StopSoundPlayback(Command):
    """STOPSOUNDPLAYBACK 0x0C: stop the tone or sound file playing."""

    OPCODE: ClassVar[Opcode] = Opcode.STOPSOUNDPLAYBACK


@dataclass(frozen=True)
class MessageRead(Command):
    """MESSAGEREAD 0x13: the oldest message of queue ``remote_inbox`` (the program's outboxes
    are 10..19), echoed with ``local_inbox``; ``remove`` takes it off the queue."""

    remote_inbox: int = wire_field("B")
    local_inbox: int = wire_field("B")
    remove: bool = wire_field("?", True)
    OPCODE: ClassVar[Opcode] = Opcode.MESSAGEREAD


@dataclass(frozen=True)
class DatalogRead(Command):
    """DATALOGREAD 0x19: the oldest datalog record of the running program."""

    remove: bool = wire_field("?", True)
    OPCODE: ClassVar[Opcode] = Opcode.DATALOGREAD


@dataclass(frozen=True)
class DatalogSetTimes(Command):
    """DATALOGSETTIMES 0x1A: the PC's synchronisation time (u32) for datalog records."""

    sync_time: int = wire_field("I")
    OPCODE: ClassVar[Opcode] = Opcode.DATALOGSETTIMES


@dataclass(frozen=True)
class BtGetContactCount(Command):
    """BTGETCONTACTCOUNT 0x1B: the size of the Bluetooth device table."""

    OPCODE: ClassVar[Opcode] = Opcode.BTGETCONTACTCOUNT


@dataclass(frozen=True)
class BtGetContactName(Command):
    """BTGETCONTACTNAME 0x1C: the device type and name of Bluetooth contact ``index``."""

    index: int = wire_field("B")
    OPCODE: ClassVar[Opcode] = Opcode.BTGETCONTACTNAME


@dataclass(frozen=True)
class BtGetConnCount(Command):
    """BTGETCONNCOUNT 0x1D: the size of the Bluetooth connection table."""

    OPCODE: ClassVar[Opcode] = Opcode.BTGETCONNCOUNT


@dataclass(frozen=True)
class BtGetConnName(Command):
    """BTGETCONNNAME 0x1E: the device type and name of Bluetooth connection ``index``."""

    index: int = wire_field("B")
    OPCODE: ClassVar[Opcode] = Opcode.BTGETCONNNAME


@dataclass(frozen=True)
class SetProperty(Command):
    """SETPROPERTY 0x1F: property (:class:`Property`) and its value (1 or 4 bytes)."""

    prop: int = wire_field("B")
    value: bytes = field(default=b"\0", metadata={})
    OPCODE: ClassVar[Opcode] = Opcode.SETPROPERTY

    def payload(self) -> bytes:
        return bytes((self.prop,)) + self.value

    @classmethod
    def from_payload(cls, payload: bytes, telegram: bytes) -> SetProperty:
        if len(payload) < 1:
            raise TelegramError(f"SETPROPERTY telegram has {len(telegram)} bytes, at least 3")
        return cls(payload[0], bytes(payload[1:5]))


@dataclass(frozen=True)
class GetProperty(Command):
    """GETPROPERTY 0x20: property (:class:`Property`)."""

    prop: int = wire_field("B")
    OPCODE: ClassVar[Opcode] = Opcode.GETPROPERTY


@dataclass(frozen=True)
class UpdateResetCount(Command):
    """UPDATERESETCOUNT 0x21: port (0..2); resets the output's tacho count (UPDATE_RESET_COUNT)."""

    port: int = wire_field("B", allowed=_OUT_PORTS)
    OPCODE: ClassVar[Opcode] = Opcode.UPDATERESETCOUNT


@dataclass(frozen=True)
class MessageReadReply(Reply):
    """MESSAGEREAD reply: local inbox, size u8, 59 message bytes zero padded (``data`` holds the
    first ``size``)."""

    status: int = wire_field("B")
    local_inbox: int = wire_field("B")
    data: bytes = field(default=b"", metadata={})
    OPCODE: ClassVar[Opcode] = Opcode.MESSAGEREAD

    def payload(self) -> bytes:
        return bytes((self.local_inbox, len(self.data))) + self.data.ljust(MAX_MESSAGE_BYTES, b"\0")

    @classmethod
    def from_payload(cls, status: int, payload: bytes, telegram: bytes) -> Reply:
        if status != Status.SUCCESS and not payload:
            return cls(status)
        if len(payload) != 2 + MAX_MESSAGE_BYTES:
            raise TelegramError(
                f"MESSAGEREAD reply has {len(telegram)} bytes, expected {5 + MAX_MESSAGE_BYTES}: "
                f"{hex_preview(telegram)}"
            )
        count, data = _count_and_data("MESSAGEREAD reply", payload, telegram, 1, MAX_MESSAGE_BYTES)
        return cls(status, payload[0], data[:count])


@dataclass(frozen=True)
class DatalogReadReply(Reply):
    """DATALOGREAD reply: size u8 and 60 record bytes zero padded."""

    status: int = wire_field("B")
    data: bytes = field(default=b"", metadata={})
    OPCODE: ClassVar[Opcode] = Opcode.DATALOGREAD

    def payload(self) -> bytes:
        return bytes((len(self.data),)) + self.data.ljust(MAX_DATALOG_BYTES, b"\0")

    @classmethod
    def from_payload(cls, status: int, payload: bytes, telegram: bytes) -> Reply:
        if status != Status.SUCCESS and not payload:
            return cls(status)
        if len(payload) != 1 + MAX_DATALOG_BYTES:
            raise TelegramError(
                f"DATALOGREAD reply has {len(telegram)} bytes, expected {4 + MAX_DATALOG_BYTES}"
            )
        count, data = _count_and_data("DATALOGREAD reply", payload, telegram, 0, MAX_DATALOG_BYTES)
        return cls(status, data[:count])


@dataclass(frozen=True)
class BtCountReply(Reply):
    """A Bluetooth table size (BTGETCONTACTCOUNT, BTGETCONNCOUNT)."""

    status: int = wire_field("B")
    count: int = wire_field("B")
    OPCODE: ClassVar[Opcode] = Opcode.BTGETCONTACTCOUNT


@dataclass(frozen=True)
class BtGetContactCountReply(BtCountReply):
    """BTGETCONTACTCOUNT reply: the device table's size (30)."""

    OPCODE: ClassVar[Opcode] = Opcode.BTGETCONTACTCOUNT


@dataclass(frozen=True)
class BtGetConnCountReply(BtCountReply):
    """BTGETCONNCOUNT reply: the connection table's size (4)."""

    OPCODE: ClassVar[Opcode] = Opcode.BTGETCONNCOUNT


@dataclass(frozen=True)
class BtNameReply(Reply):
    """A Bluetooth table entry: device type u8 and its name (17 bytes, NUL padded)."""

    status: int = wire_field("B")
    device_type: int = wire_field("B")
    name: bytes = field(default=b"", metadata={})
    OPCODE: ClassVar[Opcode] = Opcode.BTGETCONTACTNAME

    def payload(self) -> bytes:
        return bytes((self.device_type,)) + self.name[:BT_NAME_BYTES].ljust(BT_NAME_BYTES, b"\0")

    @classmethod
    def from_payload(cls, status: int, payload: bytes, telegram: bytes) -> Reply:
        if status != Status.SUCCESS and not payload:
            return cls(status)
        if len(payload) != 1 + BT_NAME_BYTES:
            raise TelegramError(
                f"{cls.OPCODE.name} reply has {len(telegram)} bytes, expected {4 + BT_NAME_BYTES}"
            )
        return cls(status, payload[0], bytes(payload[1:]).split(b"\0", 1)[0])


@dataclass(frozen=True)
class BtGetContactNameReply(BtNameReply):
    """BTGETCONTACTNAME reply."""

    OPCODE: ClassVar[Opcode] = Opcode.BTGETCONTACTNAME


@dataclass(frozen=True)
class BtGetConnNameReply(BtNameReply):
    """BTGETCONNNAME reply."""

    OPCODE: ClassVar[Opcode] = Opcode.BTGETCONNNAME


@dataclass(frozen=True)
class GetPropertyReply(Reply):
    """GETPROPERTY reply: the value, 1 byte (Bluetooth on, volume) or 4 (sleep timeout, ms);
    none for an unknown property (0xBE)."""

    status: int = wire_field("B")
    value: bytes = field(default=b"", metadata={})
    OPCODE: ClassVar[Opcode] = Opcode.GETPROPERTY

    def payload(self) -> bytes:
        return self.value

    @classmethod
    def from_payload(cls, status: int, payload: bytes, telegram: bytes) -> Reply:
        if len(payload) not in (0, 1, 4):
            raise TelegramError(f"GETPROPERTY reply has {len(telegram)} bytes: 3, 4 or 7 expected")
        return cls(status, bytes(payload))


#: the direct commands of this module, by opcode
EXTRA_COMMANDS: dict[int, type[Command]] = {
    c.OPCODE: c
    for c in (
        PlaySoundFile,
        ResetInputScaledValue,
        MessageWrite,
        StopSoundPlayback,
        MessageRead,
        DatalogRead,
        DatalogSetTimes,
        BtGetContactCount,
        BtGetContactName,
        BtGetConnCount,
        BtGetConnName,
        SetProperty,
        GetProperty,
        UpdateResetCount,
    )
}
#: their replies, by opcode
EXTRA_REPLIES: dict[int, type[Reply]] = {
    Opcode.PLAYSOUNDFILE: StatusReply,
    Opcode.RESETINPUTSCALEDVALUE: StatusReply,
    Opcode.MESSAGEWRITE: StatusReply,
    Opcode.STOPSOUNDPLAYBACK: StatusReply,
    Opcode.DATALOGSETTIMES: StatusReply,
    Opcode.SETPROPERTY: StatusReply,
    Opcode.UPDATERESETCOUNT: StatusReply,
    Opcode.MESSAGEREAD: MessageReadReply,
    Opcode.DATALOGREAD: DatalogReadReply,
    Opcode.BTGETCONTACTCOUNT: BtGetContactCountReply,
    Opcode.BTGETCONNCOUNT: BtGetConnCountReply,
    Opcode.BTGETCONTACTNAME: BtGetContactNameReply,
    Opcode.BTGETCONNNAME: BtGetConnNameReply,
    Opcode.GETPROPERTY: GetPropertyReply,
}
