"""LCP system commands (telegram types 0x01 / 0x81): the brick's files, and their replies.

A program reaches the brick as a file: OPEN WRITE (name, size) gives a handle, WRITE sends the
bytes in chunks, CLOSE stores the file. OPEN READ / READ / CLOSE fetch one back, DELETE removes
one, FIND FIRST / FIND NEXT list them (``*.*``, ``*.rxe``, ``name.*``). Names are at most 15.3
characters (:data:`~nxtsim.link.telegram.FILENAME_BYTES` with the NUL).
"""

from __future__ import annotations

import struct
from dataclasses import dataclass
from enum import IntEnum
from typing import ClassVar

from nxtsim.link.direct import Command
from nxtsim.link.direct_replies import Reply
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
    "SystemOpcode",
    "MAX_WRITE_CHUNK",
    "MAX_READ_CHUNK",
    "OpenRead",
    "OpenWrite",
    "Read",
    "Write",
    "Close",
    "Delete",
    "FindFirst",
    "FindNext",
    "SYSTEM_COMMANDS",
    "OpenReadReply",
    "OpenWriteReply",
    "ReadReply",
    "WriteReply",
    "CloseReply",
    "DeleteReply",
    "FindFirstReply",
    "FindNextReply",
    "SYSTEM_REPLIES",
]

MAX_WRITE_CHUNK = MAX_SYSTEM_TELEGRAM - 3  # bytes of file data in one WRITE (type, opcode, handle)
MAX_READ_CHUNK = MAX_SYSTEM_TELEGRAM - 6  # bytes in one READ reply (type, op, status, handle, n)


class SystemOpcode(IntEnum):
    """System-command opcodes (byte 1): those firmware 1.29's ``cCommInterpreteCmd`` answers
    (0x8A OPENREADLINEAR is internal to the brick and 0xA3 RENAMEFILE is not in its table). The
    commands after FIND NEXT are in :mod:`nxtsim.link.system_extra`."""

    OPEN_READ = 0x80
    OPEN_WRITE = 0x81
    READ = 0x82
    WRITE = 0x83
    CLOSE = 0x84
    DELETE = 0x85
    FIND_FIRST = 0x86
    FIND_NEXT = 0x87
    GETFIRMWAREVERSION = 0x88
    OPENWRITELINEAR = 0x89
    OPENWRITEDATA = 0x8B
    OPENAPPENDDATA = 0x8C
    CROPDATAFILE = 0x8D
    FINDFIRSTMODULE = 0x90
    FINDNEXTMODULE = 0x91
    CLOSEMODULEHANDLE = 0x92
    READIOMAP = 0x94
    WRITEIOMAP = 0x95
    BOOTCOMMAND = 0x97
    SETBRICKNAME = 0x98
    BTGETADDRESS = 0x9A
    GETDEVICEINFO = 0x9B
    DELETEUSERFLASH = 0xA0
    POLLCOMMANDLENGTH = 0xA1
    POLLCOMMAND = 0xA2
    BTFACTORYRESET = 0xA4


@dataclass(frozen=True)
class SystemCommand(Command):
    """Base of the system commands."""

    OPCODE: ClassVar[SystemOpcode]
    SYSTEM: ClassVar[bool] = True


@dataclass(frozen=True)
class OpenRead(SystemCommand):
    """OPEN READ 0x80: open file ``name``; the reply gives a handle and the file's size."""

    name: str = filename_field()
    OPCODE: ClassVar[SystemOpcode] = SystemOpcode.OPEN_READ


@dataclass(frozen=True)
class OpenWrite(SystemCommand):
    """OPEN WRITE 0x81: create file ``name`` of ``size`` bytes; the reply gives a handle."""

    name: str = filename_field()
    size: int = wire_field("I")  # bytes
    OPCODE: ClassVar[SystemOpcode] = SystemOpcode.OPEN_WRITE


@dataclass(frozen=True)
class Read(SystemCommand):
    """READ 0x82: up to ``length`` bytes from an open file."""

    handle: int = wire_field("B")
    length: int = wire_field("H", 1, lo=1, hi=MAX_READ_CHUNK)  # bytes
    OPCODE: ClassVar[SystemOpcode] = SystemOpcode.READ


@dataclass(frozen=True)
class Write(SystemCommand):
    """WRITE 0x83: ``data`` appended to a file open for writing."""

    handle: int = wire_field("B")
    data: bytes = tail_field(MAX_WRITE_CHUNK)
    OPCODE: ClassVar[SystemOpcode] = SystemOpcode.WRITE


@dataclass(frozen=True)
class Close(SystemCommand):
    """CLOSE 0x84: close a handle (a written file is stored)."""

    handle: int = wire_field("B")
    OPCODE: ClassVar[SystemOpcode] = SystemOpcode.CLOSE


@dataclass(frozen=True)
class Delete(SystemCommand):
    """DELETE 0x85: remove file ``name``."""

    name: str = filename_field()
    OPCODE: ClassVar[SystemOpcode] = SystemOpcode.DELETE


@dataclass(frozen=True)
class FindFirst(SystemCommand):
    """FIND FIRST 0x86: the first file matching ``pattern`` (``*.*``, ``*.rxe``, ``name.*``)."""

    pattern: str = filename_field("*.*")
    OPCODE: ClassVar[SystemOpcode] = SystemOpcode.FIND_FIRST


@dataclass(frozen=True)
class FindNext(SystemCommand):
    """FIND NEXT 0x87: the next file of a FIND FIRST's handle."""

    handle: int = wire_field("B")
    OPCODE: ClassVar[SystemOpcode] = SystemOpcode.FIND_NEXT


#: every system command this module knows, by opcode
SYSTEM_COMMANDS: dict[int, type[Command]] = {
    c.OPCODE: c for c in (OpenRead, OpenWrite, Read, Write, Close, Delete, FindFirst, FindNext)
}


@dataclass(frozen=True)
class OpenReadReply(Reply):
    """OPEN READ reply: handle, file size u32."""

    status: int = wire_field("B")
    handle: int = wire_field("B")
    size: int = wire_field("I")  # bytes
    OPCODE: ClassVar[SystemOpcode] = SystemOpcode.OPEN_READ


@dataclass(frozen=True)
class OpenWriteReply(Reply):
    """OPEN WRITE reply: the handle."""

    status: int = wire_field("B")
    handle: int = wire_field("B")
    OPCODE: ClassVar[SystemOpcode] = SystemOpcode.OPEN_WRITE


@dataclass(frozen=True)
class ReadReply(Reply):
    """READ reply: handle, byte count u16, the bytes read (fewer at the end of the file)."""

    status: int = wire_field("B")
    handle: int = wire_field("B")
    data: bytes = tail_field(MAX_READ_CHUNK)
    OPCODE: ClassVar[SystemOpcode] = SystemOpcode.READ

    def payload(self) -> bytes:
        return struct.pack("<BH", self.handle, len(self.data)) + self.data

    @classmethod
    def from_payload(cls, status: int, payload: bytes, telegram: bytes) -> Reply:
        if status != Status.SUCCESS and len(payload) < 3:
            return cls(status, payload[0] if payload else 0)
        if len(payload) < 3:
            raise TelegramError(
                f"READ reply has {len(telegram)} bytes, at least 6 expected: "
                f"{hex_preview(telegram)}"
            )
        handle, count = struct.unpack_from("<BH", payload)
        if count != len(payload) - 3:
            raise TelegramError(
                f"READ reply byte 4 (count) says {count} bytes but {len(payload) - 3} follow: "
                f"{hex_preview(telegram)}"
            )
        return cls(status, handle, bytes(payload[3:]))


@dataclass(frozen=True)
class WriteReply(Reply):
    """WRITE reply: handle, bytes written u16."""

    status: int = wire_field("B")
    handle: int = wire_field("B")
    written: int = wire_field("H")  # bytes
    OPCODE: ClassVar[SystemOpcode] = SystemOpcode.WRITE


@dataclass(frozen=True)
class CloseReply(Reply):
    """CLOSE reply: the handle closed."""

    status: int = wire_field("B")
    handle: int = wire_field("B")
    OPCODE: ClassVar[SystemOpcode] = SystemOpcode.CLOSE


@dataclass(frozen=True)
class DeleteReply(Reply):
    """DELETE reply: the name deleted."""

    status: int = wire_field("B")
    name: str = filename_field()
    OPCODE: ClassVar[SystemOpcode] = SystemOpcode.DELETE


@dataclass(frozen=True)
class FindFirstReply(Reply):
    """FIND FIRST reply: handle, the file's name and size u32 (0x87 FILE_NOT_FOUND: none)."""

    status: int = wire_field("B")
    handle: int = wire_field("B")
    name: str = filename_field()
    size: int = wire_field("I")  # bytes
    OPCODE: ClassVar[SystemOpcode] = SystemOpcode.FIND_FIRST


@dataclass(frozen=True)
class FindNextReply(FindFirstReply):
    """FIND NEXT reply: as FIND FIRST's (0x87 FILE_NOT_FOUND: no more)."""

    OPCODE: ClassVar[SystemOpcode] = SystemOpcode.FIND_NEXT


#: the reply class of each system opcode
SYSTEM_REPLIES: dict[int, type[Reply]] = {
    r.OPCODE: r
    for r in (
        OpenReadReply,
        OpenWriteReply,
        ReadReply,
        WriteReply,
        CloseReply,
        DeleteReply,
        FindFirstReply,
        FindNextReply,
    )
}
