"""The replies to the system commands of :mod:`nxtsim.link.system_extra` (firmware 1.29's
``cCommInterpreteCmd`` in ``c_comm.c``: each reply's bytes)."""

from __future__ import annotations

import struct
from dataclasses import dataclass, field
from typing import ClassVar

from nxtsim.link.direct_replies import Reply, StatusReply
from nxtsim.link.system import OpenWriteReply, SystemOpcode
from nxtsim.link.system_extra import BRICK_NAME_BYTES, BT_ADDRESS_BYTES, MAX_IOMAP_CHUNK
from nxtsim.link.telegram import (
    Status,
    TelegramError,
    filename_field,
    hex_preview,
    tail_field,
    wire_field,
)

__all__ = [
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
    "SYSTEM_EXTRA_REPLIES",
]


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
