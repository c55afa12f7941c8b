"""nxt-python's socket protocol (``nxt.backend.socket`` and ``nxt-server``), read on a TCP link.

What nxt-python 3.5's socket backend sends, from its published behaviour:

- on connecting, one byte 0x98; the server answers the link type as ASCII (this server answers
  ``bluetooth``: the emulated brick is paced like one), and the client calls the link
  ``"ip" + answer``;
- then each telegram as it is, without the 2-byte length prefix of Bluetooth; a reply comes back
  the same way, one telegram per reply;
- on closing, one byte 0x99.

A TCP stream may join two telegrams that were sent back to back (two no-reply SETOUTPUTSTATEs),
so :class:`RawTelegramReader` cuts the stream by each command's own length: fixed for most,
given by a count byte for LSWRITE, MESSAGEWRITE and WRITEIOMAP, and the rest of what arrived for
WRITE and BOOTCOMMAND (nxt-python sends those whole, and waits for their reply).
"""

from __future__ import annotations

import struct

from nxtsim.link import lcp

__all__ = ["HELLO", "GOODBYE", "LINK_TYPE", "RawTelegramReader", "telegram_length"]

HELLO = 0x98  # the client asks the link type
GOODBYE = 0x99  # the client closes
LINK_TYPE = b"bluetooth"
_REST = -1  # the telegram is the rest of the chunk


def _fixed_lengths() -> dict[int, int]:
    variable = {
        lcp.Opcode.LSWRITE,
        lcp.Opcode.MESSAGEWRITE,
        lcp.Opcode.SETPROPERTY,
        lcp.SystemOpcode.WRITE,
        lcp.SystemOpcode.WRITEIOMAP,
        lcp.SystemOpcode.BOOTCOMMAND,
    }
    return {
        op: len(lcp.encode_command(cls()))
        for op, cls in lcp.ALL_COMMANDS.items()
        if op not in variable
    }


_FIXED = _fixed_lengths()


def telegram_length(buf: bytes) -> int | None:
    """The length of the telegram at the start of ``buf``; None if more bytes are needed to
    tell, ``len(buf)`` when only the rest of the chunk can say (WRITE, unknown opcodes)."""
    if len(buf) < 2:
        return None
    opcode = buf[1]
    if buf[0] in (lcp.DIRECT_REPLY, lcp.DIRECT_NO_REPLY):
        if opcode == lcp.Opcode.LSWRITE:
            return 5 + buf[3] if len(buf) >= 4 else None
        if opcode == lcp.Opcode.MESSAGEWRITE:
            return 4 + buf[3] if len(buf) >= 4 else None
        if opcode == lcp.Opcode.SETPROPERTY:
            size = lcp.Property.SIZES.get(buf[2], 0) if len(buf) >= 3 else None
            return None if size is None else 3 + size
    elif buf[0] in (lcp.SYSTEM_REPLY, lcp.SYSTEM_NO_REPLY):
        if opcode == lcp.SystemOpcode.WRITEIOMAP:
            return 10 + struct.unpack_from("<H", buf, 8)[0] if len(buf) >= 10 else None
    else:
        return len(buf)  # not a command: the brick ignores it whole
    fixed = _FIXED.get(opcode)
    return len(buf) if fixed is None else fixed


class RawTelegramReader:
    """Cuts a byte stream of unframed telegrams; HELLO and GOODBYE come out as one-byte items."""

    def __init__(self) -> None:
        self._buf = bytearray()

    @property
    def pending(self) -> bool:
        """True while a partial telegram waits for its other bytes."""
        return bool(self._buf)

    def clear(self) -> None:
        """Drop a partial telegram."""
        self._buf.clear()

    def feed(self, data: bytes) -> list[bytes]:
        """The whole telegrams (and HELLO / GOODBYE bytes) ``data`` completes."""
        self._buf += data
        out: list[bytes] = []
        while self._buf:
            if self._buf[0] in (HELLO, GOODBYE):
                out.append(bytes(self._buf[:1]))
                del self._buf[:1]
                continue
            n = telegram_length(bytes(self._buf))
            if n is None or n > len(self._buf):
                break
            out.append(bytes(self._buf[:n]))
            del self._buf[:n]
        return out
