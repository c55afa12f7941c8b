"""Property tests of the LCP codec: every command and reply round-trips; garbage raises
ProtocolError (TelegramError) and nothing else."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from nxtsim.errors import ProtocolError
from nxtsim.link import lcp

u8 = st.integers(0, 0xFF)
s8 = st.integers(-128, 127)
u16 = st.integers(0, 0xFFFF)
s16 = st.integers(-0x8000, 0x7FFF)
u32 = st.integers(0, 0xFFFFFFFF)
s32 = st.integers(-0x80000000, 0x7FFFFFFF)
out_port = st.sampled_from([0, 1, 2])
in_port = st.sampled_from([0, 1, 2, 3])

commands = st.one_of(
    st.builds(lcp.PlayTone, st.integers(200, 14000), u16),
    st.builds(
        lcp.SetOutputState,
        st.sampled_from([0, 1, 2, 0xFF]),
        st.integers(-100, 100),
        st.integers(0, 7),
        st.integers(0, 2),
        st.integers(-100, 100),
        st.sampled_from([0, 0x10, 0x20, 0x40]),
        u32,
    ),
    st.builds(lcp.SetInputMode, in_port, u8, u8),
    st.builds(lcp.GetOutputState, out_port),
    st.builds(lcp.GetInputValues, in_port),
    st.builds(lcp.ResetMotorPosition, out_port, st.booleans()),
    st.just(lcp.GetBatteryLevel()),
    st.just(lcp.KeepAlive()),
    st.builds(lcp.LsGetStatus, in_port),
    st.builds(lcp.LsWrite, in_port, st.integers(0, 16), st.binary(min_size=1, max_size=16)),
    st.builds(lcp.LsRead, in_port),
    st.builds(lcp.StartProgram, st.text("abcXYZ019_.-", max_size=19)),
    st.just(lcp.StopProgram()),
    st.just(lcp.GetCurrentProgramName()),
)
name = st.text("abcXYZ019_.-*", max_size=19)
system_commands = st.one_of(
    st.builds(lcp.OpenRead, name),
    st.builds(lcp.OpenWrite, name, u32),
    st.builds(lcp.Read, u8, st.integers(1, lcp.MAX_READ_CHUNK)),
    st.builds(lcp.Write, u8, st.binary(max_size=lcp.MAX_WRITE_CHUNK)),
    st.builds(lcp.Close, u8),
    st.builds(lcp.Delete, name),
    st.builds(lcp.FindFirst, name),
    st.builds(lcp.FindNext, u8),
)

status = st.one_of(st.sampled_from(list(lcp.Status)), u8)
replies = st.one_of(
    st.builds(
        lcp.StatusReply,
        status,
        st.sampled_from([o for o, c in lcp.REPLIES.items() if c is lcp.StatusReply]),
    ),
    st.builds(lcp.GetOutputStateReply, status, u8, s8, u8, u8, s8, u8, u32, s32, s32, s32),
    st.builds(
        lcp.GetInputValuesReply,
        status,
        u8,
        st.booleans(),
        st.booleans(),
        u8,
        u8,
        u16,
        u16,
        s16,
        s16,
    ),
    st.builds(lcp.GetBatteryLevelReply, status, u16),
    st.builds(lcp.KeepAliveReply, status, u32),
    st.builds(lcp.LsGetStatusReply, status, st.integers(0, 16)),
    st.builds(lcp.LsReadReply, status, st.binary(max_size=16)),
    st.builds(lcp.GetCurrentProgramNameReply, status, name),
    st.builds(lcp.OpenReadReply, status, u8, u32),
    st.builds(lcp.OpenWriteReply, status, u8),
    st.builds(lcp.ReadReply, status, u8, st.binary(max_size=lcp.MAX_READ_CHUNK)),
    st.builds(lcp.WriteReply, status, u8, u16),
    st.builds(lcp.CloseReply, status, u8),
    st.builds(lcp.DeleteReply, status, name),
    st.builds(lcp.FindFirstReply, status, u8, name, u32),
    st.builds(lcp.FindNextReply, status, u8, name, u32),
)


DIRECT = {**lcp.COMMANDS, **lcp.EXTRA_COMMANDS}  # every direct command of firmware 1.29
SYSTEM = {**lcp.SYSTEM_COMMANDS, **lcp.SYSTEM_EXTRA_COMMANDS}


def test_every_opcode_has_a_command_and_a_reply() -> None:
    direct_replies = {**lcp.DIRECT_REPLIES, **lcp.EXTRA_REPLIES}
    assert set(DIRECT) == set(direct_replies) == {int(o) for o in lcp.Opcode}
    system_replies = {**lcp.SYSTEM_REPLIES, **lcp.SYSTEM_EXTRA_REPLIES}
    assert set(SYSTEM) == set(system_replies) == {int(o) for o in lcp.SystemOpcode}
    assert set(lcp.ALL_COMMANDS) == set(lcp.REPLIES) == set(DIRECT) | set(SYSTEM)


@settings(deadline=None)  # no per-example deadline on a shared, loaded machine
@given(commands, st.booleans())
def test_command_round_trip(command: lcp.Command, reply: bool) -> None:
    telegram = lcp.encode_command(command, reply=reply)
    assert len(telegram) <= lcp.MAX_TELEGRAM
    assert telegram[0] == (lcp.DIRECT_REPLY if reply else lcp.DIRECT_NO_REPLY)
    assert telegram[1] == command.OPCODE
    assert lcp.decode_command(telegram) == (command, reply)
    assert lcp.unframe(lcp.frame(telegram)) == telegram


@settings(deadline=None)  # no per-example deadline on a shared, loaded machine
@given(system_commands, st.booleans())
def test_system_command_round_trip(command: lcp.Command, reply: bool) -> None:
    telegram = lcp.encode_command(command, reply=reply)
    assert len(telegram) <= lcp.MAX_SYSTEM_TELEGRAM
    assert telegram[0] == (lcp.SYSTEM_REPLY if reply else lcp.SYSTEM_NO_REPLY)
    assert lcp.decode_command(telegram) == (command, reply)
    assert lcp.unframe(lcp.frame(telegram)) == telegram


def test_known_system_telegram_bytes() -> None:
    # OPEN WRITE "a.rxe", 300 bytes: type 0x01, opcode 0x81, 20-byte ASCIIZ name, u32 size
    tg = lcp.encode_command(lcp.OpenWrite("a.rxe", 300))
    assert tg == bytes.fromhex("0181") + b"a.rxe".ljust(20, b"\0") + bytes.fromhex("2c010000")
    with pytest.raises(lcp.TelegramError, match="at most 19 characters"):
        lcp.encode_command(lcp.Delete("x" * 20))
    with pytest.raises(lcp.TelegramError, match="count"):
        lcp.decode_reply(bytes.fromhex("02820000") + b"\x05\x00ab")


@settings(deadline=None)  # no per-example deadline on a shared, loaded machine
@given(replies)
def test_reply_round_trip(reply: lcp.Reply) -> None:
    telegram = lcp.encode_reply(reply)
    assert telegram[0] == lcp.REPLY and telegram[2] == reply.status
    assert lcp.decode_reply(telegram) == reply


@settings(deadline=None)  # no per-example deadline on a shared, loaded machine
@given(st.lists(commands, min_size=1, max_size=8), st.data())
def test_frame_reader_reassembles_any_split(cmds: list[lcp.Command], data: st.DataObject) -> None:
    telegrams = [lcp.encode_command(c) for c in cmds]
    stream = b"".join(lcp.frame(t) for t in telegrams)
    cuts = sorted(data.draw(st.lists(st.integers(0, len(stream)), max_size=6)))
    reader = lcp.FrameReader()
    out: list[bytes] = []
    for a, b in zip([0, *cuts], [*cuts, len(stream)], strict=True):
        out += reader.feed(stream[a:b])
    assert out == telegrams and reader.pending == 0


def _only_protocol_errors(fn, data: bytes) -> None:
    try:
        fn(data)
    except ProtocolError as exc:
        assert str(exc)  # a message, never empty
    # anything else propagates and fails the test


@settings(max_examples=400, deadline=None)
@given(st.binary(max_size=80))
def test_random_bytes_raise_only_protocol_error(data: bytes) -> None:
    _only_protocol_errors(lcp.decode_command, data)
    _only_protocol_errors(lcp.decode_reply, data)
    _only_protocol_errors(lcp.unframe, data)
    _only_protocol_errors(lcp.FrameReader().feed, data)


@settings(max_examples=300, deadline=None)
@given(st.binary(min_size=1, max_size=20).map(lambda b: bytes([0x00]) + b))
def test_random_direct_commands_raise_only_protocol_error(data: bytes) -> None:
    # bias towards the real opcodes so that payload parsing is exercised
    data = data[:1] + bytes([list(DIRECT)[data[1] % len(DIRECT)]]) + data[2:]
    _only_protocol_errors(lcp.decode_command, data)
    system = bytes([0x01, list(SYSTEM)[data[1] % len(SYSTEM)]])
    _only_protocol_errors(lcp.decode_command, system + data[2:])


@settings(max_examples=300, deadline=None)
@given(st.binary(min_size=2, max_size=24).map(lambda b: bytes([0x02]) + b))
def test_random_replies_raise_only_protocol_error(data: bytes) -> None:
    data = data[:1] + bytes([list(lcp.REPLIES)[data[1] % len(lcp.REPLIES)]]) + data[2:]
    _only_protocol_errors(lcp.decode_reply, data)


@settings(deadline=None)  # no per-example deadline on a shared, loaded machine
@given(commands, st.data())
def test_truncated_commands_are_rejected(command: lcp.Command, data: st.DataObject) -> None:
    telegram = lcp.encode_command(command)
    cut = data.draw(st.integers(0, len(telegram) - 1))
    with pytest.raises(ProtocolError):
        lcp.decode_command(telegram[:cut])
    with pytest.raises(ProtocolError):
        lcp.unframe(lcp.frame(telegram)[: cut + 2])


@pytest.mark.slow
@settings(deadline=None)  # no per-example deadline on a shared, loaded machine
@given(replies.filter(lambda r: r.status == 0 and not isinstance(r, lcp.StatusReply)), st.data())
def test_truncated_replies_are_rejected(reply: lcp.Reply, data: st.DataObject) -> None:
    telegram = lcp.encode_reply(reply)
    cut = data.draw(st.integers(0, len(telegram) - 1))
    with pytest.raises(ProtocolError):
        lcp.decode_reply(telegram[:cut])


def test_short_error_reply_is_accepted() -> None:
    r = lcp.decode_reply(bytes([0x02, lcp.Opcode.LSREAD, lcp.Status.PENDING]))
    assert isinstance(r, lcp.LsReadReply) and r.status == lcp.Status.PENDING and r.data == b""


def test_messages_name_the_byte_the_field_and_what_is_allowed() -> None:
    bad_power = bytes([0x80, 0x04, 0x01, 0x78, 0x01, 0x00, 0x00, 0x20, 0, 0, 0, 0])
    with pytest.raises(lcp.TelegramError, match=r"byte 3 \(power\) is 120: allowed -100..100"):
        lcp.decode_command(bad_power)
    with pytest.raises(lcp.TelegramError, match=r"opcode\) is 0x42") as info:
        lcp.decode_command(bytes([0x00, 0x42]))
    assert info.value.status == lcp.Status.UNKNOWN_OPCODE
    with pytest.raises(lcp.TelegramError, match=r"byte 2 \(port\) is 0x07"):
        lcp.decode_command(bytes([0x00, 0x07, 0x07]))
    with pytest.raises(lcp.TelegramError, match="announces 300 bytes"):
        lcp.FrameReader().feed(b"\x2c\x01abc")
    with pytest.raises(lcp.TelegramError, match="expected 0x0B"):
        lcp.decode_reply(bytes([0x02, 0x07, 0x00]), expect=0x0B)
    with pytest.raises(lcp.TelegramError, match="power"):
        lcp.encode_command(lcp.SetOutputState(port=1, power=101))


def test_status_names() -> None:
    assert lcp.status_name(0x20).startswith("0x20 PENDING")
    assert lcp.status_name(0xE0).startswith("0xE0 CHANNEL_BUSY")
    assert "undocumented" in lcp.status_name(0x77)


def test_known_telegram_bytes() -> None:
    # OnFwd(OUT_B, 75) as a no-reply SETOUTPUTSTATE: ON|REGULATED, speed regulation, running
    cmd = lcp.SetOutputState(1, 75, 0x05, 1, 0, 0x20, 0)
    assert lcp.encode_command(cmd, reply=False).hex() == "800401" + "4b05010020" + "00000000"
    assert lcp.frame(lcp.encode_command(lcp.GetBatteryLevel())) == b"\x02\x00\x00\x0b"
    assert lcp.encode_command(lcp.LsWrite(3, 1, b"\x02\x42")) == bytes.fromhex("000f0302010242")
