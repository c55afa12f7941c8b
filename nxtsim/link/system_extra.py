"""The rest of firmware 1.29's system commands: versions, linear and data files, modules and
their I/O maps, the brick's name and address, the poll buffers, and their replies.

Written from the LCP documents and firmware 1.29's system-command interpreter (``c_comm.c``,
``cCommInterpreteCmd``): each command's bytes and its reply's. What the emulated brick does with
them is in :mod:`nxtsim.link.emulator_commands`; their replies are in
:mod:`nxtsim.link.system_extra_replies`.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass, field
from typing import ClassVar

from nxtsim.link.system import SystemCommand, SystemOpcode
from nxtsim.link.telegram import (
    MAX_SYSTEM_TELEGRAM,
    TelegramError,
    filename_field,
    hex_preview,
    tail_field,
    wire_field,
)

__all__ = [
    "BRICK_NAME_BYTES",
    "BT_ADDRESS_BYTES",
    "MAX_IOMAP_CHUNK",
    "GetFirmwareVersion",
    "OpenWriteLinear",
    "OpenWriteData",
    "OpenAppendData",
    "CropDataFile",
    "FindFirstModule",
    "FindNextModule",
    "CloseModuleHandle",
    "ReadIoMap",
    "WriteIoMap",
    "BootCommand",
    "SetBrickName",
    "BtGetAddress",
    "GetDeviceInfo",
    "DeleteUserFlash",
    "PollCommandLength",
    "PollCommand",
    "BtFactoryReset",
    "SYSTEM_EXTRA_COMMANDS",
]

BRICK_NAME_BYTES = 15  # bytes: the brick's name in SETBRICKNAME and GETDEVICEINFO
BT_ADDRESS_BYTES = 7  # bytes: a Bluetooth address as the brick sends it (6 and a 0)
#: bytes of I/O map one READIOMAP answers over Bluetooth (SIZE_OF_BTBUF - 9 in c_comm.c)
MAX_IOMAP_CHUNK = MAX_SYSTEM_TELEGRAM - 9


@dataclass(frozen=True)
class GetFirmwareVersion(SystemCommand):
    """GETFIRMWAREVERSION 0x88 (VERSIONS): the protocol and firmware versions."""

    OPCODE: ClassVar[SystemOpcode] = SystemOpcode.GETFIRMWAREVERSION


@dataclass(frozen=True)
class OpenWriteLinear(SystemCommand):
    """OPENWRITELINEAR 0x89: create file ``name`` of ``size`` bytes in contiguous flash."""

    name: str = filename_field()
    size: int = wire_field("I")  # bytes
    OPCODE: ClassVar[SystemOpcode] = SystemOpcode.OPENWRITELINEAR


@dataclass(frozen=True)
class OpenWriteData(SystemCommand):
    """OPENWRITEDATA 0x8B: create data file ``name`` with room for ``size`` bytes."""

    name: str = filename_field()
    size: int = wire_field("I")  # bytes
    OPCODE: ClassVar[SystemOpcode] = SystemOpcode.OPENWRITEDATA


@dataclass(frozen=True)
class OpenAppendData(SystemCommand):
    """OPENAPPENDDATA 0x8C: reopen data file ``name`` to write in the room it has left."""

    name: str = filename_field()
    OPCODE: ClassVar[SystemOpcode] = SystemOpcode.OPENAPPENDDATA


@dataclass(frozen=True)
class CropDataFile(SystemCommand):
    """CROPDATAFILE 0x8D: shrink the data file open on ``handle`` to the bytes written."""

    handle: int = wire_field("B")
    OPCODE: ClassVar[SystemOpcode] = SystemOpcode.CROPDATAFILE


@dataclass(frozen=True)
class FindFirstModule(SystemCommand):
    """FINDFIRSTMODULE 0x90: the first firmware module matching ``pattern`` (``*.*``)."""

    pattern: str = filename_field("*.*")
    OPCODE: ClassVar[SystemOpcode] = SystemOpcode.FINDFIRSTMODULE


@dataclass(frozen=True)
class FindNextModule(SystemCommand):
    """FINDNEXTMODULE 0x91: the next module of the search (one search at a time)."""

    handle: int = wire_field("B")
    OPCODE: ClassVar[SystemOpcode] = SystemOpcode.FINDNEXTMODULE


@dataclass(frozen=True)
class CloseModuleHandle(SystemCommand):
    """CLOSEMODULEHANDLE 0x92: end the module search."""

    handle: int = wire_field("B")
    OPCODE: ClassVar[SystemOpcode] = SystemOpcode.CLOSEMODULEHANDLE


@dataclass(frozen=True)
class ReadIoMap(SystemCommand):
    """READIOMAP 0x94: ``count`` bytes of module ``module_id``'s I/O map from ``offset``."""

    module_id: int = wire_field("I")
    offset: int = wire_field("H")  # bytes
    count: int = wire_field("H")  # bytes
    OPCODE: ClassVar[SystemOpcode] = SystemOpcode.READIOMAP


@dataclass(frozen=True)
class WriteIoMap(SystemCommand):
    """WRITEIOMAP 0x95: ``data`` into module ``module_id``'s I/O map at ``offset``."""

    module_id: int = wire_field("I")
    offset: int = wire_field("H")  # bytes
    data: bytes = tail_field(MAX_SYSTEM_TELEGRAM - 10)
    OPCODE: ClassVar[SystemOpcode] = SystemOpcode.WRITEIOMAP

    def payload(self) -> bytes:
        return struct.pack("<IHH", self.module_id, self.offset, len(self.data)) + self.data

    @classmethod
    def from_payload(cls, payload: bytes, telegram: bytes) -> WriteIoMap:
        if len(payload) < 8:
            raise TelegramError(
                f"WRITEIOMAP telegram has {len(telegram)} bytes, at least 10 expected: "
                f"{hex_preview(telegram)}"
            )
        module_id, offset, count = struct.unpack_from("<IHH", payload)
        data = bytes(payload[8:])
        if count != len(data):
            raise TelegramError(
                f"WRITEIOMAP bytes 8-9 (count) say {count} bytes but {len(data)} follow: "
                f"{hex_preview(telegram)}"
            )
        return cls(module_id, offset, data)


@dataclass(frozen=True)
class BootCommand(SystemCommand):
    """BOOTCOMMAND 0x97: ``"Let's dance: SAMBA\\0"`` erases the firmware (USB only)."""

    text: bytes = tail_field(MAX_SYSTEM_TELEGRAM - 2)
    OPCODE: ClassVar[SystemOpcode] = SystemOpcode.BOOTCOMMAND


@dataclass(frozen=True)
class SetBrickName(SystemCommand):
    """SETBRICKNAME 0x98: the brick's new name (15 bytes, NUL padded)."""

    name: bytes = field(default=b"NXT", metadata={})
    OPCODE: ClassVar[SystemOpcode] = SystemOpcode.SETBRICKNAME

    def payload(self) -> bytes:
        return self.name[:BRICK_NAME_BYTES].ljust(BRICK_NAME_BYTES, b"\0")

    @classmethod
    def from_payload(cls, payload: bytes, telegram: bytes) -> SetBrickName:
        if len(payload) < 1:
            raise TelegramError(f"SETBRICKNAME telegram has {len(telegram)} bytes, no name")
        return cls(bytes(payload[:BRICK_NAME_BYTES]).split(b"\0", 1)[0])


@dataclass(frozen=True)
class BtGetAddress(SystemCommand):
    """BTGETADR 0x9A: the brick's Bluetooth address."""

    OPCODE: ClassVar[SystemOpcode] = SystemOpcode.BTGETADDRESS


@dataclass(frozen=True)
class GetDeviceInfo(SystemCommand):
    """GETDEVICEINFO 0x9B: name, Bluetooth address, link qualities, free user flash."""

    OPCODE: ClassVar[SystemOpcode] = SystemOpcode.GETDEVICEINFO


@dataclass(frozen=True)
class DeleteUserFlash(SystemCommand):
    """DELETEUSERFLASH 0xA0: delete every file on the brick."""

    OPCODE: ClassVar[SystemOpcode] = SystemOpcode.DELETEUSERFLASH


@dataclass(frozen=True)
class PollCommandLength(SystemCommand):
    """POLLCOMMANDLENGTH 0xA1: bytes waiting in poll buffer ``buffer`` (0 USB, 1 high speed)."""

    buffer: int = wire_field("B")
    OPCODE: ClassVar[SystemOpcode] = SystemOpcode.POLLCOMMANDLENGTH


@dataclass(frozen=True)
class PollCommand(SystemCommand):
    """POLLCOMMAND 0xA2: up to ``length`` bytes from poll buffer ``buffer``."""

    buffer: int = wire_field("B")
    length: int = wire_field("B")
    OPCODE: ClassVar[SystemOpcode] = SystemOpcode.POLLCOMMAND


@dataclass(frozen=True)
class BtFactoryReset(SystemCommand):
    """BTFACTORYRESET 0xA4: the Bluetooth chip's factory settings (USB only)."""

    OPCODE: ClassVar[SystemOpcode] = SystemOpcode.BTFACTORYRESET


#: the system commands of this module, by opcode
SYSTEM_EXTRA_COMMANDS: dict[int, type[SystemCommand]] = {
    c.OPCODE: c
    for c in (
        GetFirmwareVersion,
        OpenWriteLinear,
        OpenWriteData,
        OpenAppendData,
        CropDataFile,
        FindFirstModule,
        FindNextModule,
        CloseModuleHandle,
        ReadIoMap,
        WriteIoMap,
        BootCommand,
        SetBrickName,
        BtGetAddress,
        GetDeviceInfo,
        DeleteUserFlash,
        PollCommandLength,
        PollCommand,
        BtFactoryReset,
    )
}
