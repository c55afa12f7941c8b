"""The rest of firmware 1.29's system commands: versions, linear and data files, modules and
their I/O maps, the brick's name and address, the poll buffers, and their replies.

Written from the LCP documents and firmware 1.29's system-command interpreter (``c_comm.c``,
``cCommInterpreteCmd``): each command's bytes and its reply's. What the emulated brick does with
them is in :mod:`nxtsim.link.emulator_commands`.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass, field
from typing import ClassVar

from nxtsim.link.direct_replies import Reply, StatusReply
from nxtsim.link.system import (
    OpenWriteReply,
    SystemCommand,
    SystemOpcode,
)
from nxtsim.link.telegram import (
    MAX_SYSTEM_TELEGRAM,
    Status,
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
    "GetFirmwareVersionReply",
    "OpenWriteLinearReply",
    "OpenWriteDataReply",
    "OpenAppendDataReply",
    "CropDataFileReply",
    "FindFirstModuleReply",
    "FindNextModuleReply",
    "CloseModuleHandleReply",
    "ReadIoMapReply",
    "WriteIoMapReply",
    "BootCommandReply",
    "BtGetAddressReply",
    "GetDeviceInfoReply",
    "PollCommandLengthReply",
    "PollCommandReply",
    "SYSTEM_EXTRA_COMMANDS",
    "SYSTEM_EXTRA_REPLIES",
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


@dataclass(frozen=True)
class GetFirmwareVersionReply(Reply):
    """GETFIRMWAREVERSION reply: protocol minor, major; firmware minor, major (1.124, 1.29)."""

    status: int = wire_field("B")
    protocol_minor: int = wire_field("B")
    protocol_major: int = wire_field("B")
    firmware_minor: int = wire_field("B")
    firmware_major: int = wire_field("B")
    OPCODE: ClassVar[SystemOpcode] = SystemOpcode.GETFIRMWAREVERSION


@dataclass(frozen=True)
class OpenWriteLinearReply(OpenWriteReply):
    """OPENWRITELINEAR reply: the handle."""

    OPCODE: ClassVar[SystemOpcode] = SystemOpcode.OPENWRITELINEAR


@dataclass(frozen=True)
class OpenWriteDataReply(OpenWriteReply):
    """OPENWRITEDATA reply: the handle."""

    OPCODE: ClassVar[SystemOpcode] = SystemOpcode.OPENWRITEDATA


@dataclass(frozen=True)
class OpenAppendDataReply(Reply):
    """OPENAPPENDDATA reply: the handle and the room left in the file (u32 bytes)."""

    status: int = wire_field("B")
    handle: int = wire_field("B")
    available: int = wire_field("I")  # bytes
    OPCODE: ClassVar[SystemOpcode] = SystemOpcode.OPENAPPENDDATA


@dataclass(frozen=True)
class CropDataFileReply(OpenWriteReply):
    """CROPDATAFILE reply: the handle."""

    OPCODE: ClassVar[SystemOpcode] = SystemOpcode.CROPDATAFILE


@dataclass(frozen=True)
class FindFirstModuleReply(Reply):
    """FINDFIRSTMODULE reply: handle, module name (``Display.mod``), module id u32, module size
    u32, I/O map size u16 (all zero when none is found, 0x90 MODULE_NOT_FOUND)."""

    status: int = wire_field("B")
    handle: int = wire_field("B")
    name: str = filename_field()
    module_id: int = wire_field("I")
    module_size: int = wire_field("I")  # bytes
    iomap_size: int = wire_field("H")  # bytes
    OPCODE: ClassVar[SystemOpcode] = SystemOpcode.FINDFIRSTMODULE


@dataclass(frozen=True)
class FindNextModuleReply(FindFirstModuleReply):
    """FINDNEXTMODULE reply: as FINDFIRSTMODULE's."""

    OPCODE: ClassVar[SystemOpcode] = SystemOpcode.FINDNEXTMODULE


@dataclass(frozen=True)
class CloseModuleHandleReply(OpenWriteReply):
    """CLOSEMODULEHANDLE reply: the handle (0)."""

    OPCODE: ClassVar[SystemOpcode] = SystemOpcode.CLOSEMODULEHANDLE


@dataclass(frozen=True)
class ReadIoMapReply(Reply):
    """READIOMAP reply: module id u32, count u16, the bytes read."""

    status: int = wire_field("B")
    module_id: int = wire_field("I")
    data: bytes = tail_field(MAX_IOMAP_CHUNK)
    OPCODE: ClassVar[SystemOpcode] = SystemOpcode.READIOMAP

    def payload(self) -> bytes:
        return struct.pack("<IH", self.module_id, len(self.data)) + self.data

    @classmethod
    def from_payload(cls, status: int, payload: bytes, telegram: bytes) -> Reply:
        if len(payload) < 6:
            if status != Status.SUCCESS:
                return cls(status)
            raise TelegramError(f"READIOMAP reply has {len(telegram)} bytes, at least 9")
        module_id, count = struct.unpack_from("<IH", payload)
        if count > len(payload) - 6:
            raise TelegramError(
                f"READIOMAP reply bytes 7-8 (count) say {count} bytes but "
                f"{len(payload) - 6} follow: {hex_preview(telegram)}"
            )
        return cls(status, module_id, bytes(payload[6 : 6 + count]))


@dataclass(frozen=True)
class WriteIoMapReply(Reply):
    """WRITEIOMAP reply: module id u32, bytes written u16."""

    status: int = wire_field("B")
    module_id: int = wire_field("I")
    written: int = wire_field("H")  # bytes
    OPCODE: ClassVar[SystemOpcode] = SystemOpcode.WRITEIOMAP


@dataclass(frozen=True)
class BootCommandReply(Reply):
    """BOOTCOMMAND reply: 4 bytes (``Yes\\0`` when the brick goes to SAM-BA, else zeros)."""

    status: int = wire_field("B")
    answer: bytes = field(default=b"\0\0\0\0", metadata={})
    OPCODE: ClassVar[SystemOpcode] = SystemOpcode.BOOTCOMMAND

    def payload(self) -> bytes:
        return self.answer[:4].ljust(4, b"\0")

    @classmethod
    def from_payload(cls, status: int, payload: bytes, telegram: bytes) -> Reply:
        if len(payload) not in (0, 4):
            raise TelegramError(f"BOOTCOMMAND reply has {len(telegram)} bytes, expected 7")
        return cls(status, bytes(payload) or b"\0\0\0\0")


@dataclass(frozen=True)
class BtGetAddressReply(Reply):
    """BTGETADR reply: the 7-byte address."""

    status: int = wire_field("B")
    address: bytes = field(default=bytes(BT_ADDRESS_BYTES), metadata={})
    OPCODE: ClassVar[SystemOpcode] = SystemOpcode.BTGETADDRESS

    def payload(self) -> bytes:
        return self.address[:BT_ADDRESS_BYTES].ljust(BT_ADDRESS_BYTES, b"\0")

    @classmethod
    def from_payload(cls, status: int, payload: bytes, telegram: bytes) -> Reply:
        if len(payload) != BT_ADDRESS_BYTES:
            raise TelegramError(f"BTGETADR reply has {len(telegram)} bytes, expected 10")
        return cls(status, bytes(payload))


@dataclass(frozen=True)
class GetDeviceInfoReply(Reply):
    """GETDEVICEINFO reply: name (15 bytes), Bluetooth address (7), four link qualities, free
    user flash u32 (bytes)."""

    status: int = wire_field("B")
    name: bytes = field(default=b"NXT", metadata={})
    address: bytes = field(default=bytes(BT_ADDRESS_BYTES), metadata={})
    signal: tuple[int, int, int, int] = (0, 0, 0, 0)
    free_flash: int = 0  # bytes
    OPCODE: ClassVar[SystemOpcode] = SystemOpcode.GETDEVICEINFO

    def payload(self) -> bytes:
        return (
            self.name[:BRICK_NAME_BYTES].ljust(BRICK_NAME_BYTES, b"\0")
            + self.address[:BT_ADDRESS_BYTES].ljust(BT_ADDRESS_BYTES, b"\0")
            + struct.pack("<4BI", *self.signal, self.free_flash)
        )

    @classmethod
    def from_payload(cls, status: int, payload: bytes, telegram: bytes) -> Reply:
        if len(payload) != 30:
            raise TelegramError(
                f"GETDEVICEINFO reply has {len(telegram)} bytes, expected 33: "
                f"{hex_preview(telegram)}"
            )
        *signal, free = struct.unpack_from("<4BI", payload, 22)
        name = bytes(payload[:BRICK_NAME_BYTES]).split(b"\0", 1)[0]
        return cls(status, name, bytes(payload[15:22]), tuple(signal), free)


@dataclass(frozen=True)
class PollCommandLengthReply(Reply):
    """POLLCOMMANDLENGTH reply: the buffer number and the bytes waiting in it."""

    status: int = wire_field("B")
    buffer: int = wire_field("B")
    length: int = wire_field("B")  # bytes
    OPCODE: ClassVar[SystemOpcode] = SystemOpcode.POLLCOMMANDLENGTH


@dataclass(frozen=True)
class PollCommandReply(Reply):
    """POLLCOMMAND reply: buffer number, count u8, the bytes (zero padded to the length asked)."""

    status: int = wire_field("B")
    buffer: int = wire_field("B")
    data: bytes = b""
    padded_to: int = 0  # bytes: the length asked, zero padded
    OPCODE: ClassVar[SystemOpcode] = SystemOpcode.POLLCOMMAND

    def payload(self) -> bytes:
        size = max(len(self.data), self.padded_to)
        return bytes((self.buffer, len(self.data))) + self.data.ljust(size, b"\0")

    @classmethod
    def from_payload(cls, status: int, payload: bytes, telegram: bytes) -> Reply:
        if len(payload) < 2:
            raise TelegramError(f"POLLCOMMAND reply has {len(telegram)} bytes, at least 5")
        count = payload[1]
        if count > len(payload) - 2:
            raise TelegramError(f"POLLCOMMAND reply count {count} exceeds its bytes")
        return cls(status, payload[0], bytes(payload[2 : 2 + count]), len(payload) - 2)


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
#: their replies, by opcode
SYSTEM_EXTRA_REPLIES: dict[int, type[Reply]] = {
    **{
        r.OPCODE: r
        for r in (
            GetFirmwareVersionReply,
            OpenWriteLinearReply,
            OpenWriteDataReply,
            OpenAppendDataReply,
            CropDataFileReply,
            FindFirstModuleReply,
            FindNextModuleReply,
            CloseModuleHandleReply,
            ReadIoMapReply,
            WriteIoMapReply,
            BootCommandReply,
            BtGetAddressReply,
            GetDeviceInfoReply,
            PollCommandLengthReply,
            PollCommandReply,
        )
    },
    SystemOpcode.SETBRICKNAME: StatusReply,
    SystemOpcode.DELETEUSERFLASH: StatusReply,
    SystemOpcode.BTFACTORYRESET: StatusReply,
}
