"""What every LCP telegram shares: its types, sizes, status codes, errors and field codec.

Written from the protocol facts (LEGO's Bluetooth developer kit: "direct commands" and "system
commands"); every field is little-endian.

Telegram layout::

    byte 0   telegram type: 0x00 direct command, reply wanted; 0x80 direct command, no reply;
             0x01 / 0x81 system command (with / without reply); 0x02 a reply
    byte 1   opcode
    byte 2.. the command's fields; a reply carries its status at byte 2, then its fields

A command or reply is a frozen dataclass whose fields carry their wire form in their metadata
(:func:`wire_field`): a struct code and the allowed range. :func:`pack_fields` and
:func:`unpack_fields` turn them into bytes and back; :func:`check_fields` says which byte is wrong.
"""

from __future__ import annotations

import struct
from dataclasses import field, fields
from enum import IntEnum
from typing import Any

from nxtsim.errors import ProtocolError

__all__ = [
    "DIRECT_REPLY",
    "DIRECT_NO_REPLY",
    "SYSTEM_REPLY",
    "SYSTEM_NO_REPLY",
    "REPLY",
    "MAX_TELEGRAM",
    "MAX_SYSTEM_TELEGRAM",
    "FILENAME_BYTES",
    "Status",
    "status_name",
    "TelegramError",
    "wire_field",
    "filename_field",
    "tail_field",
    "check_fields",
    "pack_fields",
    "unpack_fields",
    "hex_preview",
    "as_bytes",
]

DIRECT_REPLY = 0x00  #: direct command, the brick answers with a reply telegram
DIRECT_NO_REPLY = 0x80  #: direct command, the brick answers nothing
SYSTEM_REPLY = 0x01  #: system command (files, programs' storage), the brick answers
SYSTEM_NO_REPLY = 0x81  #: system command without reply
REPLY = 0x02  #: a reply telegram: ``02, opcode, status, ...``

MAX_TELEGRAM = 64  # bytes: the largest direct-command telegram (without the length prefix)
#: bytes: the largest system telegram accepted. Over Bluetooth the brick moves file data in larger
#: packets than over USB (nxt-python reads and writes 118 data bytes at a time there, 124-byte
#: telegrams); this bound keeps every such telegram inside the firmware's 128-byte buffer.
MAX_SYSTEM_TELEGRAM = 128
FILENAME_BYTES = 20  # bytes: a file name field, ASCIIZ (15.3 characters and the NUL, padded)


class Status(IntEnum):
    """Reply status codes (byte 2 of a reply): direct commands (0x20..0xFF) and system commands
    (0x81..0x93)."""

    SUCCESS = 0x00
    PENDING = 0x20  # pending communication transaction in progress
    MAILBOX_EMPTY = 0x40  # specified mailbox queue is empty
    NO_MORE_HANDLES = 0x81
    NO_SPACE = 0x82
    NO_MORE_FILES = 0x83
    END_OF_FILE_EXPECTED = 0x84
    END_OF_FILE = 0x85
    NOT_A_LINEAR_FILE = 0x86
    FILE_NOT_FOUND = 0x87
    HANDLE_ALREADY_CLOSED = 0x88
    NO_LINEAR_SPACE = 0x89
    UNDEFINED_ERROR = 0x8A
    FILE_BUSY = 0x8B
    NO_WRITE_BUFFERS = 0x8C
    APPEND_NOT_POSSIBLE = 0x8D
    FILE_FULL = 0x8E
    FILE_EXISTS = 0x8F
    MODULE_NOT_FOUND = 0x90
    OUT_OF_BOUNDARY = 0x91
    ILLEGAL_FILE_NAME = 0x92
    ILLEGAL_HANDLE = 0x93
    BT_BUSY = 0x94  # the Bluetooth chip is busy (SETBRICKNAME)
    REQUEST_FAILED = 0xBD  # request failed (e.g. the file was not found)
    UNKNOWN_OPCODE = 0xBE  # unknown command opcode
    INSANE_PACKET = 0xBF  # insane packet
    OUT_OF_RANGE = 0xC0  # data contains out-of-range values
    BUS_ERROR = 0xDD  # communication bus error
    CHANNEL_BUSY = 0xE0  # specified channel/connection is busy (I2C bus busy)
    NO_ACTIVE_PROGRAM = 0xEC  # no active program
    ILLEGAL_SIZE = 0xED  # illegal size specified
    INVALID_QUEUE = 0xEE  # illegal mailbox queue ID specified
    BAD_ARGUMENTS = 0xFF  # bad input or output specified


_STATUS_TEXT = {
    Status.SUCCESS: "success",
    Status.PENDING: "pending communication transaction in progress",
    Status.MAILBOX_EMPTY: "mailbox queue is empty",
    Status.NO_MORE_HANDLES: "no more handles",
    Status.NO_SPACE: "no space left in the brick's flash",
    Status.NO_MORE_FILES: "no more files",
    Status.END_OF_FILE_EXPECTED: "end of file expected",
    Status.END_OF_FILE: "end of file",
    Status.NOT_A_LINEAR_FILE: "not a linear file",
    Status.FILE_NOT_FOUND: "file not found",
    Status.HANDLE_ALREADY_CLOSED: "handle already closed",
    Status.NO_LINEAR_SPACE: "no linear space",
    Status.UNDEFINED_ERROR: "undefined error",
    Status.FILE_BUSY: "file is busy",
    Status.NO_WRITE_BUFFERS: "no write buffers",
    Status.APPEND_NOT_POSSIBLE: "append not possible",
    Status.FILE_FULL: "file is full",
    Status.FILE_EXISTS: "file exists",
    Status.MODULE_NOT_FOUND: "module not found",
    Status.OUT_OF_BOUNDARY: "out of boundary",
    Status.ILLEGAL_FILE_NAME: "illegal file name",
    Status.ILLEGAL_HANDLE: "illegal handle",
    Status.BT_BUSY: "Bluetooth busy",
    Status.REQUEST_FAILED: "request failed",
    Status.UNKNOWN_OPCODE: "unknown command opcode",
    Status.INSANE_PACKET: "insane packet",
    Status.OUT_OF_RANGE: "data contains out-of-range values",
    Status.BUS_ERROR: "communication bus error",
    Status.CHANNEL_BUSY: "channel busy",
    Status.NO_ACTIVE_PROGRAM: "no active program",
    Status.ILLEGAL_SIZE: "illegal size specified",
    Status.INVALID_QUEUE: "illegal mailbox queue ID",
    Status.BAD_ARGUMENTS: "bad input or output specified",
}


def status_name(code: int) -> str:
    """``"0x20 PENDING (pending communication transaction in progress)"`` for 0x20, etc."""
    try:
        st = Status(code)
    except ValueError:
        return f"0x{code:02X} (an undocumented status)"
    return f"0x{code:02X} {st.name} ({_STATUS_TEXT[st]})"


class TelegramError(ProtocolError):
    """A malformed telegram; ``status`` is what a brick would answer, ``opcode`` if known."""

    def __init__(
        self, message: str, status: int = Status.INSANE_PACKET, opcode: int | None = None
    ) -> None:
        super().__init__(message)
        self.status = int(status)
        self.opcode = opcode


def hex_preview(data: bytes) -> str:
    """The first 24 bytes of ``data`` in hex, for messages."""
    return data[:24].hex(" ") + (" ..." if len(data) > 24 else "")


def as_bytes(data: object) -> bytes:
    """``data`` as bytes; TelegramError if it is not bytes-like."""
    if isinstance(data, bytes | bytearray | memoryview):
        return bytes(data)
    raise TelegramError(f"a telegram is bytes, got {type(data).__name__}")


# --- field specifications ----------------------------------------------------------------------
_RANGES = {
    "B": (0, 0xFF),
    "b": (-128, 127),
    "H": (0, 0xFFFF),
    "h": (-0x8000, 0x7FFF),
    "I": (0, 0xFFFFFFFF),
    "i": (-0x80000000, 0x7FFFFFFF),
    "?": (0, 1),
}
_NAME_CODE = f"{FILENAME_BYTES}s"
_TAIL = "*"  # the telegram's remaining bytes


def wire_field(
    code: str,
    default: Any = 0,
    *,
    lo: int | None = None,
    hi: int | None = None,
    allowed: tuple[int, ...] | None = None,
) -> Any:
    """A dataclass field sent as struct ``code`` ("B", "h", "I", "?" ...), within lo..hi or one of
    ``allowed``."""
    dlo, dhi = _RANGES[code]
    spec = {
        "code": code,
        "lo": dlo if lo is None else lo,
        "hi": dhi if hi is None else hi,
        "allowed": allowed,
    }
    return field(default=default, metadata=spec)


def filename_field(default: str = "") -> Any:
    """A 20-byte ASCIIZ file name field (a str of at most 19 ASCII characters)."""
    return field(default=default, metadata={"code": _NAME_CODE})


def tail_field(max_bytes: int) -> Any:
    """The telegram's remaining bytes (at most ``max_bytes``), e.g. a file chunk."""
    return field(default=b"", metadata={"code": _TAIL, "hi": max_bytes})


def _wire(cls_or_obj: Any) -> list:
    return [f for f in fields(cls_or_obj) if f.metadata]


def _format(specs: list) -> str:
    return "<" + "".join(f.metadata["code"] for f in specs if f.metadata["code"] != _TAIL)


def _problem(f: Any, value: Any) -> str | None:
    spec, code = f.metadata, f.metadata["code"]
    if code == _NAME_CODE:
        ok = isinstance(value, str) and value.isascii() and "\0" not in value
        if not ok or len(value) > FILENAME_BYTES - 1:
            return f"must be an ASCII name of at most {FILENAME_BYTES - 1} characters"
        return None
    if code == _TAIL:
        if not isinstance(value, bytes) or len(value) > spec["hi"]:
            return f"must be at most {spec['hi']} bytes"
        return None
    if code == "?":
        return None if isinstance(value, bool) else "must be a bool"
    if not isinstance(value, int) or isinstance(value, bool):
        return "must be an integer"
    if spec["allowed"] is not None and value not in spec["allowed"]:
        return "allowed " + ", ".join(f"0x{a:02X}" for a in spec["allowed"])
    if not spec["lo"] <= value <= spec["hi"]:
        return f"allowed {spec['lo']}..{spec['hi']}"
    return None


def check_fields(obj: Any, what: str, first_byte: int = 2) -> None:
    """TelegramError (OUT_OF_RANGE) naming the first field of ``obj`` outside its range."""
    offset = first_byte
    for f in _wire(obj):
        value = getattr(obj, f.name)
        problem = _problem(f, value)
        if problem is not None:
            shown = f"0x{value:02X}" if problem.startswith("allowed 0x") else repr(value)
            raise TelegramError(
                f"{what} byte {offset} ({f.name}) is {shown}: {problem}",
                Status.OUT_OF_RANGE,
                getattr(obj, "OPCODE", None),
            )
        code = f.metadata["code"]
        if code != _TAIL:
            offset += struct.calcsize("<" + code)


def pack_fields(obj: Any, skip: int = 0) -> bytes:
    """The wire bytes of ``obj``'s fields after the first ``skip`` of them."""
    specs = _wire(obj)[skip:]
    values, tail = [], b""
    for f in specs:
        value = getattr(obj, f.name)
        code = f.metadata["code"]
        if code == _TAIL:
            tail = value
        else:
            values.append(value.encode("ascii") if code == _NAME_CODE else value)
    return struct.pack(_format(specs), *values) + tail


def unpack_fields(cls: type, payload: bytes, what: str, telegram: bytes, skip: int = 0) -> list:
    """The values of ``cls``'s fields (after the first ``skip``) decoded from ``payload``;
    TelegramError (INSANE_PACKET) if its length is wrong."""
    specs = _wire(cls)[skip:]
    fmt = _format(specs)
    size = struct.calcsize(fmt)
    has_tail = any(f.metadata["code"] == _TAIL for f in specs)
    if len(payload) < size or (not has_tail and len(payload) != size):
        head = len(telegram) - len(payload)
        raise TelegramError(
            f"{what} telegram has {len(telegram)} bytes, expected {size + head}"
            + (" or more" if has_tail else "")
            + f": {hex_preview(telegram)}",
            Status.INSANE_PACKET,
        )
    raw = iter(struct.unpack(fmt, payload[:size]))
    values = []
    for f in specs:
        code = f.metadata["code"]
        if code == _TAIL:
            values.append(bytes(payload[size:]))
        elif code == _NAME_CODE:
            name = next(raw).split(b"\0", 1)[0]
            values.append(name.decode("latin-1"))
        elif code == "?":
            value = next(raw)
            if value > 1:
                raise TelegramError(
                    f"{what} field {f.name} must be 0 or 1, got {value}: {hex_preview(telegram)}",
                    Status.INSANE_PACKET,
                )
            values.append(bool(value))
        else:
            values.append(next(raw))
    return values
