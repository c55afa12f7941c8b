"""The LEGO Communication Protocol (LCP): encode and decode the NXT's telegrams.

Written from the protocol facts alone (LEGO's Bluetooth developer kit, "direct commands" and
"system commands"). The pieces, one job each:

- :mod:`nxtsim.link.telegram`: telegram types, sizes, status codes, the field codec;
- :mod:`nxtsim.link.direct` and :mod:`nxtsim.link.direct_replies`: the direct commands (motors,
  sensors, I2C, programs) and their replies;
- :mod:`nxtsim.link.direct_extra`: the other direct commands of firmware 1.29 (sound files,
  mailboxes, datalog, Bluetooth tables, properties);
- :mod:`nxtsim.link.system`: the system commands (the brick's files) and their replies;
- :mod:`nxtsim.link.system_extra`: the other system commands (versions, data files, modules and
  I/O maps, name and address, poll buffers);
- :mod:`nxtsim.link.framing`: the 2-byte length prefix.

This module holds :func:`encode_command` / :func:`decode_command` and :func:`encode_reply` /
:func:`decode_reply`, and re-exports the names above, so ``from nxtsim.link import lcp`` gives the
whole protocol. Malformed input raises :class:`TelegramError` (a
:class:`~nxtsim.errors.ProtocolError`) naming the byte, the field, the value and what is allowed,
and carrying the status a brick would answer; nothing else.
"""

from __future__ import annotations

from nxtsim.link import (
    direct,
    direct_extra,
    direct_replies,
    system,
    system_extra,
    system_extra_replies,
)
from nxtsim.link.direct import *  # noqa: F403 - the protocol's names, re-exported
from nxtsim.link.direct_extra import *  # noqa: F403
from nxtsim.link.direct_replies import *  # noqa: F403
from nxtsim.link.framing import LENGTH_PREFIX_BYTES, FrameReader, check_length, frame, unframe
from nxtsim.link.system import *  # noqa: F403
from nxtsim.link.system_extra import *  # noqa: F403
from nxtsim.link.system_extra_replies import *  # noqa: F403
from nxtsim.link.telegram import (
    DIRECT_NO_REPLY,
    DIRECT_REPLY,
    FILENAME_BYTES,
    MAX_SYSTEM_TELEGRAM,
    MAX_TELEGRAM,
    REPLY,
    SYSTEM_NO_REPLY,
    SYSTEM_REPLY,
    Status,
    TelegramError,
    as_bytes,
    check_fields,
    hex_preview,
    status_name,
)

__all__ = [
    *direct.__all__,
    *direct_extra.__all__,
    *direct_replies.__all__,
    *system.__all__,
    *system_extra.__all__,
    *system_extra_replies.__all__,
    "DIRECT_REPLY",
    "DIRECT_NO_REPLY",
    "SYSTEM_REPLY",
    "SYSTEM_NO_REPLY",
    "REPLY",
    "MAX_TELEGRAM",
    "MAX_SYSTEM_TELEGRAM",
    "FILENAME_BYTES",
    "LENGTH_PREFIX_BYTES",
    "Status",
    "status_name",
    "TelegramError",
    "REPLIES",
    "ALL_COMMANDS",
    "opcode_name",
    "reply_class",
    "encode_command",
    "decode_command",
    "encode_reply",
    "decode_reply",
    "frame",
    "unframe",
    "check_length",
    "FrameReader",
]

_COMMANDS = {**direct.COMMANDS, **direct_extra.EXTRA_COMMANDS}
_SYSTEM = {**system.SYSTEM_COMMANDS, **system_extra.SYSTEM_EXTRA_COMMANDS}
#: every command, direct (opcodes < 0x80) and system (0x80 and up), by opcode
ALL_COMMANDS: dict[int, type[direct.Command]] = {**_COMMANDS, **_SYSTEM}
#: the reply class of each opcode, direct and system
REPLIES: dict[int, type[direct_replies.Reply]] = {
    **direct_replies.DIRECT_REPLIES,
    **direct_extra.EXTRA_REPLIES,
    **system.SYSTEM_REPLIES,
    **system_extra_replies.SYSTEM_EXTRA_REPLIES,
}


def opcode_name(opcode: int) -> str:
    """``"SETOUTPUTSTATE"``, ``"OPEN_WRITE"``, or ``"0x42"`` for an unknown opcode."""
    cls = ALL_COMMANDS.get(opcode)
    return cls.OPCODE.name if cls is not None else f"0x{opcode:02X}"


def reply_class(opcode: int) -> type[direct_replies.Reply]:
    """The reply class answering ``opcode``; TelegramError (UNKNOWN_OPCODE) if there is none."""
    try:
        return REPLIES[opcode]
    except KeyError:
        raise TelegramError(
            f"opcode 0x{opcode:02X} is not a command this brick knows: "
            f"known {', '.join(f'0x{o:02X}' for o in sorted(REPLIES))}",
            Status.UNKNOWN_OPCODE,
            opcode,
        ) from None


def encode_command(command: direct.Command, *, reply: bool = True) -> bytes:
    """The telegram (without length prefix) of ``command``: a direct command is type 0x00 if
    ``reply`` else 0x80; a system command 0x01 / 0x81."""
    if not isinstance(command, direct.Command) or type(command) not in ALL_COMMANDS.values():
        raise TelegramError(f"cannot encode {command!r}: not an LCP command")
    check_fields(command, command.OPCODE.name)
    if command.SYSTEM:
        kind = SYSTEM_REPLY if reply else SYSTEM_NO_REPLY
    else:
        kind = DIRECT_REPLY if reply else DIRECT_NO_REPLY
    return bytes((kind, command.OPCODE)) + command.payload()


def _sized(telegram: bytes, minimum: int, maximum: int, what: str, names: str) -> bytes:
    telegram = as_bytes(telegram)
    if len(telegram) < minimum:
        raise TelegramError(
            f"{what} needs at least {minimum} bytes ({names}), got "
            f"{len(telegram)}: {hex_preview(telegram)}"
        )
    if len(telegram) > maximum:
        raise TelegramError(
            f"{what} is at most {maximum} bytes, got {len(telegram)}", Status.ILLEGAL_SIZE
        )
    return telegram


def decode_command(telegram: bytes) -> tuple[direct.Command, bool]:
    """``(command, reply_wanted)`` from a command telegram (without length prefix)."""
    telegram = _sized(telegram, 2, MAX_SYSTEM_TELEGRAM, "a command telegram", "type, opcode")
    kind, opcode = telegram[0], telegram[1]
    if kind in (DIRECT_REPLY, DIRECT_NO_REPLY):
        table, what = _COMMANDS, "direct"
        if len(telegram) > MAX_TELEGRAM:
            raise TelegramError(
                f"a direct command is at most {MAX_TELEGRAM} bytes, got {len(telegram)}",
                Status.ILLEGAL_SIZE,
                opcode,
            )
    elif kind in (SYSTEM_REPLY, SYSTEM_NO_REPLY):
        table, what = _SYSTEM, "system"
    else:
        raise TelegramError(
            f"byte 0 (telegram type) is 0x{kind:02X}: a command is 0x00 / 0x80 (direct, "
            f"with / without reply) or 0x01 / 0x81 (system)",
            Status.INSANE_PACKET,
            opcode,
        )
    cls = table.get(opcode)
    if cls is None:
        raise TelegramError(
            f"byte 1 (opcode) is 0x{opcode:02X}: not a {what} command this "
            f"brick knows ({', '.join(f'0x{o:02X}' for o in sorted(table))})",
            Status.UNKNOWN_OPCODE,
            opcode,
        )
    try:
        command = cls.from_payload(telegram[2:], telegram)
        check_fields(command, cls.OPCODE.name)
    except TelegramError as exc:
        exc.opcode = opcode
        raise
    return command, kind in (DIRECT_REPLY, SYSTEM_REPLY)


def encode_reply(reply: direct_replies.Reply) -> bytes:
    """The reply telegram (without length prefix): ``02, opcode, status, fields``."""
    if not isinstance(reply, direct_replies.Reply) or type(reply) not in set(REPLIES.values()):
        raise TelegramError(f"cannot encode {reply!r}: not an LCP reply")
    opcode = reply.opcode_answered
    if isinstance(reply, direct_replies.StatusReply) and REPLIES.get(opcode) is not type(reply):
        raise TelegramError(
            f"StatusReply opcode is {opcode!r}: allowed "
            f"{', '.join(hex(o) for o, c in REPLIES.items() if c is direct_replies.StatusReply)}"
        )
    check_fields(reply, f"{opcode_name(opcode)} reply")
    return bytes((REPLY, opcode, reply.status)) + reply.payload()


def decode_reply(telegram: bytes, expect: int | None = None) -> direct_replies.Reply:
    """The reply in ``telegram`` (without length prefix); with ``expect``, its opcode must be it."""
    telegram = _sized(telegram, 3, MAX_SYSTEM_TELEGRAM, "a reply telegram", "0x02, opcode, status")
    if telegram[0] != REPLY:
        raise TelegramError(f"byte 0 (telegram type) is 0x{telegram[0]:02X}: a reply is 0x02")
    opcode, status = telegram[1], telegram[2]
    if expect is not None and opcode != expect:
        raise TelegramError(
            f"byte 1 (opcode) of the reply is 0x{opcode:02X}, expected "
            f"0x{expect:02X} (a stale or foreign reply)",
            opcode=opcode,
        )
    cls = reply_class(opcode)
    if opcode < 0x80 and len(telegram) > MAX_TELEGRAM:
        raise TelegramError(
            f"a direct reply is at most {MAX_TELEGRAM} bytes, got {len(telegram)}",
            Status.ILLEGAL_SIZE,
            opcode,
        )
    if cls is direct_replies.StatusReply:
        if len(telegram) != 3:
            raise TelegramError(
                f"{opcode_name(opcode)} reply has {len(telegram)} bytes, "
                f"expected 3: {hex_preview(telegram)}",
                opcode=opcode,
            )
        return direct_replies.StatusReply(status, opcode)
    reply = cls.from_payload(status, telegram[3:], telegram)
    check_fields(reply, f"{opcode_name(opcode)} reply")
    return reply
