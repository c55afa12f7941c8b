"""Every direct and system command firmware 1.29 answers: its codec round trip, and what the
emulated brick answers, status codes as the firmware's (``c_cmd.c``, ``c_comm.c``)."""

from __future__ import annotations

import struct

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import nxtsim
from nxtsim.link import lcp
from nxtsim.link.emulator import EmulatedNxt
from nxtsim.link.iomap import MODULES, SCREEN_OFFSET
from nxtsim.link.lcp import Status
from nxtsim.robot.mailboxes import MESSAGES_PER_QUEUE as QUEUE_DEPTH
from nxtsim.robot.mailboxes import Mailboxes

u8 = st.integers(0, 0xFF)
u16 = st.integers(0, 0xFFFF)
u32 = st.integers(0, 0xFFFFFFFF)
status = st.one_of(st.sampled_from(list(Status)), u8)
fname = st.text("abcXYZ019_.-*", max_size=19)

NEW_COMMANDS = st.one_of(
    st.builds(lcp.PlaySoundFile, st.booleans(), fname),
    st.builds(lcp.ResetInputScaledValue, st.sampled_from([0, 1, 2, 3])),
    st.builds(lcp.MessageWrite, u8, st.binary(max_size=59)),
    st.just(lcp.StopSoundPlayback()),
    st.builds(lcp.MessageRead, u8, u8, st.booleans()),
    st.builds(lcp.DatalogRead, st.booleans()),
    st.builds(lcp.DatalogSetTimes, u32),
    st.just(lcp.BtGetContactCount()),
    st.builds(lcp.BtGetContactName, u8),
    st.just(lcp.BtGetConnCount()),
    st.builds(lcp.BtGetConnName, u8),
    st.builds(lcp.SetProperty, st.sampled_from([0, 1]), st.binary(min_size=1, max_size=1)),
    st.builds(lcp.SetProperty, st.just(2), st.binary(min_size=4, max_size=4)),
    st.builds(lcp.GetProperty, u8),
    st.builds(lcp.UpdateResetCount, st.sampled_from([0, 1, 2])),
    st.just(lcp.GetFirmwareVersion()),
    st.builds(lcp.OpenWriteLinear, fname, u32),
    st.builds(lcp.OpenWriteData, fname, u32),
    st.builds(lcp.OpenAppendData, fname),
    st.builds(lcp.CropDataFile, u8),
    st.builds(lcp.FindFirstModule, fname),
    st.builds(lcp.FindNextModule, u8),
    st.builds(lcp.CloseModuleHandle, u8),
    st.builds(lcp.ReadIoMap, u32, u16, u16),
    st.builds(lcp.WriteIoMap, u32, u16, st.binary(max_size=100)),
    st.builds(lcp.BootCommand, st.binary(max_size=30)),
    st.builds(lcp.SetBrickName, st.binary(max_size=15).map(lambda b: b.split(b"\0")[0])),
    st.just(lcp.BtGetAddress()),
    st.just(lcp.GetDeviceInfo()),
    st.just(lcp.DeleteUserFlash()),
    st.builds(lcp.PollCommandLength, u8),
    st.builds(lcp.PollCommand, u8, u8),
    st.just(lcp.BtFactoryReset()),
)
NEW_REPLIES = st.one_of(
    st.builds(lcp.MessageReadReply, status, u8, st.binary(max_size=59)),
    st.builds(lcp.DatalogReadReply, status, st.binary(max_size=60)),
    st.builds(lcp.BtGetContactCountReply, status, u8),
    st.builds(lcp.BtGetConnCountReply, status, u8),
    st.builds(lcp.BtGetContactNameReply, status, u8, st.binary(max_size=17).map(lambda b: b.split(b"\0")[0])),
    st.builds(lcp.BtGetConnNameReply, status, u8, st.binary(max_size=17).map(lambda b: b.split(b"\0")[0])),
    st.builds(lcp.GetPropertyReply, status, st.sampled_from([b"", b"\x01", b"\x10\x27\x00\x00"])),
    st.builds(lcp.GetFirmwareVersionReply, status, u8, u8, u8, u8),
    st.builds(lcp.OpenWriteLinearReply, status, u8),
    st.builds(lcp.OpenWriteDataReply, status, u8),
    st.builds(lcp.OpenAppendDataReply, status, u8, u32),
    st.builds(lcp.CropDataFileReply, status, u8),
    st.builds(lcp.FindFirstModuleReply, status, u8, fname, u32, u32, u16),
    st.builds(lcp.FindNextModuleReply, status, u8, fname, u32, u32, u16),
    st.builds(lcp.CloseModuleHandleReply, status, u8),
    st.builds(lcp.ReadIoMapReply, status, u32, st.binary(max_size=lcp.MAX_IOMAP_CHUNK)),
    st.builds(lcp.WriteIoMapReply, status, u32, u16),
    st.builds(lcp.BootCommandReply, status, st.binary(min_size=4, max_size=4)),
    st.builds(lcp.BtGetAddressReply, status, st.binary(min_size=7, max_size=7)),
    st.builds(
        lcp.GetDeviceInfoReply,
        status,
        st.binary(max_size=15).map(lambda b: b.split(b"\0")[0]),
        st.binary(min_size=7, max_size=7),
        st.tuples(u8, u8, u8, u8),
        u32,
    ),
    st.builds(lcp.PollCommandLengthReply, status, u8, u8),
    st.builds(lambda s, b, d: lcp.PollCommandReply(s, b, d, len(d)), status, u8, st.binary(max_size=100)),
    st.builds(lcp.StatusReply, status, st.sampled_from([0x02, 0x08, 0x09, 0x0C, 0x1A, 0x1F, 0x21, 0x98, 0xA0, 0xA4])),
)  # fmt: skip


@settings(deadline=None)
@given(NEW_COMMANDS, st.booleans())
def test_every_new_command_round_trips(command: lcp.Command, reply: bool) -> None:
    telegram = lcp.encode_command(command, reply=reply)
    assert telegram[1] == command.OPCODE
    assert lcp.decode_command(telegram) == (command, reply)


@settings(deadline=None)
@given(NEW_REPLIES)
def test_every_new_reply_round_trips(reply: lcp.Reply) -> None:
    telegram = lcp.encode_reply(reply)
    assert telegram[0] == lcp.REPLY and telegram[2] == reply.status
    assert lcp.decode_reply(telegram) == reply


def test_known_bytes_of_the_new_telegrams() -> None:
    # nxt-python's message_write(3, b"hi"): inbox, size with the NUL, the bytes, the NUL
    assert (
        lcp.encode_command(lcp.MessageWrite(3, b"hi\0")) == bytes.fromhex("0009030368690000")[:-1]
    )
    # nxt-screenshot's first READIOMAP: Display.mod 0x000A0001, offset 119, 32 bytes
    tg = lcp.encode_command(lcp.ReadIoMap(0x000A0001, 119, 32))
    assert tg == bytes.fromhex("019401000a0077002000")
    r = lcp.encode_reply(lcp.GetFirmwareVersionReply(0, 124, 1, 29, 1))
    assert r == bytes.fromhex("0288007c011d01")
    assert len(lcp.encode_reply(lcp.GetDeviceInfoReply(0))) == 33
    assert len(lcp.encode_reply(lcp.MessageReadReply(0, 0, b"x\0"))) == 64
    assert len(lcp.encode_reply(lcp.FindFirstModuleReply(0))) == 34


# --- the emulated brick's answers --------------------------------------------------------------
class _Program:
    """A program runner's handle: runs until stopped; may show a screen."""

    def __init__(self, screen: bytes | None = None) -> None:
        self.running = True
        if screen is not None:
            self.screen = screen

    def stop(self) -> None:
        self.running = False


@pytest.fixture
def nxt():
    logged: list[str] = []
    now = [0.0]  # wall seconds: time moves only when a test says so
    n = EmulatedNxt(nxtsim.Simulation(arena="A", seed=1), log=logged.append, clock=lambda: now[0])
    n.logged, n.now = logged, now
    return n


def ask(nxt: EmulatedNxt, command: lcp.Command) -> lcp.Reply:
    return lcp.decode_reply(nxt.handle(lcp.encode_command(command)), expect=command.OPCODE)


def start(nxt: EmulatedNxt, handle: _Program | None = None) -> _Program:
    handle = handle or _Program()
    nxt.program_runner = lambda name, rxe, files: handle
    nxt.files.files["p.rxe"] = b"MindstormsNXT"
    assert ask(nxt, lcp.StartProgram("p.rxe")).status == Status.SUCCESS
    return handle


def test_versions_address_and_device_info(nxt) -> None:
    v = ask(nxt, lcp.GetFirmwareVersion())
    assert (v.protocol_major, v.protocol_minor, v.firmware_major, v.firmware_minor) == (
        1,
        124,
        1,
        29,
    )
    info = ask(nxt, lcp.GetDeviceInfo())
    assert info.name == b"NXT" and info.address[:3] == bytes.fromhex("001653")
    assert info.free_flash == nxt.files.capacity
    nxt.files.files["a.rxe"] = bytes(1000)
    assert ask(nxt, lcp.GetDeviceInfo()).free_flash == nxt.files.capacity - 1000
    assert ask(nxt, lcp.BtGetAddress()).address == info.address


def test_set_brick_name_shows_in_device_info_and_comm_iomap(nxt) -> None:
    assert ask(nxt, lcp.SetBrickName(b"Robo7")).status == Status.SUCCESS
    assert ask(nxt, lcp.GetDeviceInfo()).name == b"Robo7"
    comm = ask(nxt, lcp.ReadIoMap(0x00050001, 1126, 16))
    assert comm.status == 0 and comm.data == b"Robo7".ljust(16, b"\0")
    # a program's SetBrickDataName writes the same bytes
    assert ask(nxt, lcp.WriteIoMap(0x00050001, 1126, b"Zed\0")).written == 4
    assert ask(nxt, lcp.GetDeviceInfo()).name == b"Zed"


def test_mailboxes_need_a_program_and_keep_the_firmwares_queues(nxt) -> None:
    assert ask(nxt, lcp.MessageWrite(0, b"hi\0")).status == Status.NO_ACTIVE_PROGRAM
    assert ask(nxt, lcp.MessageRead(10, 0, True)).status == Status.NO_ACTIVE_PROGRAM
    start(nxt)
    assert ask(nxt, lcp.MessageWrite(0, b"hi")).status == Status.OUT_OF_RANGE  # no NUL
    assert ask(nxt, lcp.MessageWrite(0, b"")).status == Status.OUT_OF_RANGE
    assert ask(nxt, lcp.MessageWrite(20, b"x\0")).status == Status.INVALID_QUEUE
    for k in range(QUEUE_DEPTH + 1):  # one more than the queue holds: the oldest goes
        assert ask(nxt, lcp.MessageWrite(2, f"m{k}\0".encode())).status == Status.SUCCESS
    assert nxt.mailboxes.read(2, remove=False) == (Status.SUCCESS, b"m1\0")
    assert [nxt.mailboxes.read(2)[1] for _ in range(QUEUE_DEPTH)][-1] == b"m5\0"
    assert nxt.mailboxes.read(2) == (Status.MAILBOX_EMPTY, b"")
    # the program answers in its outbox 10 + k; the PC reads it
    assert nxt.mailboxes.write(11, b"ack\0") == Status.SUCCESS
    keep = ask(nxt, lcp.MessageRead(11, 4, False))
    assert (keep.status, keep.local_inbox, keep.data) == (0, 4, b"ack\0")
    assert ask(nxt, lcp.MessageRead(11, 4, True)).data == b"ack\0"
    assert ask(nxt, lcp.MessageRead(11, 4, True)).status == Status.MAILBOX_EMPTY
    assert ask(nxt, lcp.MessageRead(25, 0, True)).status == Status.INVALID_QUEUE
    ask(nxt, lcp.MessageWrite(0, b"left\0"))
    assert ask(nxt, lcp.StopProgram()).status == Status.SUCCESS
    assert nxt.mailboxes.size(0) == 0  # the queues went with the program


def test_the_mailbox_api_the_vm_uses() -> None:
    """One model for the VM and LCP: the firmware's signed statuses are LCP's bytes."""
    boxes = Mailboxes()
    assert boxes.write(0, b"x" * 60) & 0xFF == Status.ILLEGAL_SIZE
    assert boxes.write(-1, b"x\0") & 0xFF == Status.INVALID_QUEUE
    assert boxes.read(19) == (Status.MAILBOX_EMPTY, b"")
    assert boxes.write(19, b"a\0") == 0 and boxes.size(19) == 1
    boxes.clear()
    assert boxes.size(19) == 0


def test_sound_commands_and_the_sound_iomap(nxt) -> None:
    assert ask(nxt, lcp.PlayTone(440, 500)).status == Status.SUCCESS
    snd = ask(nxt, lcp.ReadIoMap(0x00080001, 0, 30)).data
    assert struct.unpack_from("<HH", snd) == (440, 500) and snd[27] == 0x03  # State: TONE
    assert ask(nxt, lcp.StopSoundPlayback()).status == Status.SUCCESS
    assert ask(nxt, lcp.ReadIoMap(0x00080001, 27, 1)).data == b"\0"  # idle
    assert ask(nxt, lcp.PlaySoundFile(False, "! Click.rso")).status == Status.OUT_OF_RANGE
    nxt.files.files["Click.rso"] = bytes(20)
    assert ask(nxt, lcp.PlaySoundFile(True, "Click.rso")).status == Status.SUCCESS
    assert nxt.sound.filename == "Click.rso" and any("silently" in t for t in nxt.warnings)
    assert ask(nxt, lcp.ReadIoMap(0x00080001, 27, 1)).data == b"\x02"  # a file, in a loop


def test_reset_input_scaled_value_and_update_reset_count(nxt) -> None:
    assert ask(nxt, lcp.ResetInputScaledValue(2)).status == Status.SUCCESS
    bad = nxt.handle(bytes((0x00, 0x08, 0x04)))  # port 4: the firmware's ERR_RC_ILLEGAL_VAL
    assert bad == bytes((0x02, 0x08, Status.OUT_OF_RANGE))
    nxt.handle(lcp.encode_command(lcp.SetOutputState(1, 80, 1, 0, 0, 0x20, 0), reply=False))
    nxt.brick.wait(500)
    assert ask(nxt, lcp.GetOutputState(1)).tacho_count > 100
    assert ask(nxt, lcp.UpdateResetCount(1)).status == Status.SUCCESS
    after = ask(nxt, lcp.GetOutputState(1))
    assert after.tacho_count < 20 and after.rotation_count > 100


def test_data_files_linear_files_and_delete_user_flash(nxt) -> None:
    assert ask(nxt, lcp.OpenWriteData("prog.rxe", 10)).status == Status.ILLEGAL_FILE_NAME
    h = ask(nxt, lcp.OpenWriteData("log.dat", 10)).handle
    assert ask(nxt, lcp.Write(h, b"abc")).written == 3
    assert ask(nxt, lcp.Close(h)).status == 0
    app = ask(nxt, lcp.OpenAppendData("log.dat"))
    assert (app.status, app.available) == (0, 7)
    assert ask(nxt, lcp.OpenAppendData("log.dat")).status == Status.FILE_BUSY
    ask(nxt, lcp.Write(app.handle, b"defghij"))
    ask(nxt, lcp.Close(app.handle))
    assert nxt.files.files["log.dat"] == b"abcdefghij"
    assert ask(nxt, lcp.OpenAppendData("log.dat")).status == Status.FILE_FULL
    lin = ask(nxt, lcp.OpenWriteLinear("prog.rxe", 4))
    ask(nxt, lcp.Write(lin.handle, b"MIND"))
    ask(nxt, lcp.Close(lin.handle))
    assert ask(nxt, lcp.OpenAppendData("prog.rxe")).status == Status.APPEND_NOT_POSSIBLE
    assert ask(nxt, lcp.OpenAppendData("none.dat")).status == Status.FILE_NOT_FOUND
    h = ask(nxt, lcp.OpenWriteData("crop.dat", 100)).handle
    ask(nxt, lcp.Write(h, b"12"))
    assert ask(nxt, lcp.CropDataFile(h)).status == 0
    ask(nxt, lcp.Close(h))
    assert ask(nxt, lcp.OpenAppendData("crop.dat")).status == Status.FILE_FULL
    assert ask(nxt, lcp.CropDataFile(99)).status == Status.ILLEGAL_HANDLE
    assert ask(nxt, lcp.DeleteUserFlash()).status == Status.SUCCESS
    assert nxt.files.files == {} and ask(nxt, lcp.GetDeviceInfo()).free_flash == nxt.files.capacity


def test_module_search_lists_the_firmwares_modules_one_search_at_a_time(nxt) -> None:
    first = ask(nxt, lcp.FindFirstModule("*.*"))
    names = [first.name]
    assert ask(nxt, lcp.FindFirstModule("*.*")).status == Status.NO_MORE_HANDLES
    while (r := ask(nxt, lcp.FindNextModule(0))).status == Status.SUCCESS:
        names.append(r.name)
    assert r.status == Status.MODULE_NOT_FOUND
    assert names == [m.name for m in MODULES] and names[0] == "Comm.mod" and len(names) == 11
    assert ask(nxt, lcp.CloseModuleHandle(0)).status == Status.SUCCESS
    disp = ask(nxt, lcp.FindFirstModule("Display.mod"))
    assert (disp.module_id, disp.iomap_size) == (0x000A0001, 1720)
    ask(nxt, lcp.CloseModuleHandle(0))
    assert ask(nxt, lcp.FindFirstModule("Nothing.mod")).status == Status.MODULE_NOT_FOUND


def test_iomaps_show_the_live_brick(nxt) -> None:
    assert ask(nxt, lcp.ReadIoMap(0x00990001, 0, 4)).status == Status.MODULE_NOT_FOUND
    assert ask(nxt, lcp.ReadIoMap(0x000C0001, 38, 4)).status == Status.OUT_OF_BOUNDARY
    mv = ask(nxt, lcp.GetBatteryLevel()).millivolts
    assert abs(struct.unpack("<H", ask(nxt, lcp.ReadIoMap(0x000C0001, 4, 2)).data)[0] - mv) < 50
    nxt.handle(lcp.encode_command(lcp.SetOutputState(2, 75, 1, 0, 0, 0x20, 0), reply=False))
    nxt.brick.wait(300)
    out = ask(nxt, lcp.ReadIoMap(0x00020001, 64, 32)).data  # port C
    state = ask(nxt, lcp.GetOutputState(2))
    assert struct.unpack_from("<i", out, 8)[0] == state.rotation_count > 50
    assert struct.unpack_from("<b", out, 20)[0] == 75 and out[25] == 0x20
    ask(nxt, lcp.SetInputMode(0, 0x01, 0x20))
    inp = ask(nxt, lcp.ReadIoMap(0x00030001, 0, 20)).data
    vals = ask(nxt, lcp.GetInputValues(0))
    assert struct.unpack_from("<HHh", inp, 2) == (vals.raw, vals.normalized, vals.scaled)
    assert inp[8:10] == b"\x01\x20"
    free = ask(nxt, lcp.ReadIoMap(0x00090001, 4, 4)).data
    assert struct.unpack("<I", free)[0] == ask(nxt, lcp.GetDeviceInfo()).free_flash
    tick0 = struct.unpack("<I", ask(nxt, lcp.ReadIoMap(0x00010001, 20, 4)).data)[0]
    nxt.now[0] += 0.5  # half a second of wall time later
    tick1 = struct.unpack("<I", ask(nxt, lcp.ReadIoMap(0x00010001, 20, 4)).data)[0]
    assert tick1 - tick0 == 500
    assert len(ask(nxt, lcp.ReadIoMap(0x00010001, 0, 500)).data) == lcp.MAX_IOMAP_CHUNK  # cut
    # an unmodelled region: bytes back as written, and said once in the log
    assert ask(nxt, lcp.WriteIoMap(0x000B0001, 0, b"\x07")).written == 1
    assert ask(nxt, lcp.ReadIoMap(0x000B0001, 0, 1)).data == b"\x07"
    ask(nxt, lcp.ReadIoMap(0x000B0001, 0, 1))
    said = [t for t in nxt.warnings if "Low Speed.mod" in t]
    assert len(said) == 2 and "not modelled" in said[0]  # one for reads, one for writes
    # a write the brick does not act on (a motor's speed) is said, and the live value stays
    assert ask(nxt, lcp.WriteIoMap(0x00020001, 20, b"\x10")).written == 1
    assert any("Output.mod" in t and "writing" in t for t in nxt.warnings)
    assert ask(nxt, lcp.ReadIoMap(0x00020001, 20, 1)).data == b"\x00"  # port A: still 0


def test_the_display_iomap_is_the_programs_screen_or_the_bricks_own(nxt) -> None:
    drawn = bytes(range(200)) * 4
    assert ask(nxt, lcp.WriteIoMap(0x000A0001, SCREEN_OFFSET, b"\xff" * 16)).written == 16
    assert ask(nxt, lcp.ReadIoMap(0x000A0001, SCREEN_OFFSET, 20)).data == b"\xff" * 16 + bytes(4)
    start(nxt, _Program(screen=drawn))
    got = b"".join(
        ask(nxt, lcp.ReadIoMap(0x000A0001, SCREEN_OFFSET + i, 100)).data for i in range(0, 800, 100)
    )
    assert got == drawn
    assert ask(nxt, lcp.ReadIoMap(0x000A0001, 117, 1)).data == b"\x03"  # DISPLAY_ON | REFRESH


def test_refused_and_bluetooth_only_commands(nxt) -> None:
    boot = ask(nxt, lcp.BootCommand(b"Let's dance: SAMBA\0"))
    assert (boot.status, boot.answer) == (Status.UNDEFINED_ERROR, bytes(4))
    assert any("never erases" in t for t in nxt.logged)
    assert ask(nxt, lcp.BtFactoryReset()).status == Status.UNDEFINED_ERROR  # over Bluetooth
    usb = EmulatedNxt(nxt.sim, link="usb", log=lambda t: None)
    assert ask(usb, lcp.BtFactoryReset()).status == Status.SUCCESS
    assert ask(nxt, lcp.PollCommandLength(0)).length == 0
    poll = ask(nxt, lcp.PollCommand(1, 10))
    assert (poll.status, poll.data) == (0, b"")
    assert ask(nxt, lcp.PollCommand(1, 122)).status == Status.UNDEFINED_ERROR
    assert ask(usb, lcp.PollCommand(0, 58)).status == Status.UNDEFINED_ERROR
    assert len(ask(usb, lcp.ReadIoMap(0x000A0001, 0, 100)).data) == 55  # USB's smaller buffer
    for op in (0x12, 0x14):  # GETBUTTONSTATE and a reserved opcode
        assert nxt.handle(bytes((0x00, op))) == bytes((0x02, op, Status.UNKNOWN_OPCODE))
    for op in (0x8A, 0xA3):  # OPENREADLINEAR (internal), RENAMEFILE (not in 1.29's table)
        assert nxt.handle(bytes((0x01, op)) + bytes(20))[2] == Status.UNKNOWN_OPCODE


def test_datalog_properties_and_bluetooth_tables(nxt) -> None:
    assert ask(nxt, lcp.DatalogRead(True)).status == Status.NO_ACTIVE_PROGRAM
    assert ask(nxt, lcp.DatalogSetTimes(1234)).status == 0 and nxt.datalog_sync_time == 1234
    start(nxt)
    assert ask(nxt, lcp.DatalogRead(True)).status == Status.MAILBOX_EMPTY
    sleep = ask(nxt, lcp.GetProperty(lcp.Property.SLEEP_TIMEOUT))
    assert int.from_bytes(sleep.value, "little") == 10 * 60 * 1000
    two_min = (2 * 60000).to_bytes(4, "little")
    assert ask(nxt, lcp.SetProperty(lcp.Property.SLEEP_TIMEOUT, two_min)).status == 0
    assert nxt.sleep_limit_ms == 120000 and ask(nxt, lcp.KeepAlive()).sleep_limit == 120000
    assert ask(nxt, lcp.SetProperty(lcp.Property.SOUND_LEVEL, b"\x09")).status == 0
    assert ask(nxt, lcp.GetProperty(lcp.Property.SOUND_LEVEL)).value == b"\x04"
    assert ask(nxt, lcp.GetProperty(7)).status == Status.UNKNOWN_OPCODE
    assert ask(nxt, lcp.SetProperty(7, b"\0")).status == Status.UNKNOWN_OPCODE
    ask(nxt, lcp.SetProperty(lcp.Property.BT_ON_OFF, b"\0"))
    assert any("Bluetooth off" in t for t in nxt.warnings)
    assert ask(nxt, lcp.BtGetContactCount()).count == 30
    assert ask(nxt, lcp.BtGetConnCount()).count == 4
    assert ask(nxt, lcp.BtGetConnName(0)).name == b""


def test_a_missing_program_is_refused_as_the_firmware_does(nxt) -> None:
    assert ask(nxt, lcp.StartProgram("none.rxe")).status == Status.OUT_OF_RANGE  # 0xC0


def test_sleep_limit_zero_means_never(nxt) -> None:
    nxt.sleep_limit_ms = 0
    nxt.now[0] += 1.0  # a second without KEEPALIVE: over any limit but 0
    nxt.advance()
    assert not nxt.asleep


# --- nxt-python's socket protocol: unframed telegrams cut by their own lengths -----------------
_JOINABLE = (
    NEW_COMMANDS.filter(lambda c: not isinstance(c, lcp.BootCommand))
    | st.builds(
        lcp.LsWrite, st.sampled_from([0, 3]), st.integers(0, 16), st.binary(min_size=1, max_size=16)
    )
    | st.builds(lcp.SetOutputState, st.sampled_from([0, 1, 2]), st.integers(-100, 100))
)


@settings(deadline=None)
@given(st.lists(_JOINABLE, min_size=1, max_size=6), st.data())
def test_the_raw_reader_cuts_joined_and_split_telegrams(cmds, data) -> None:
    from nxtsim.link.socket_framing import HELLO, RawTelegramReader

    telegrams = [lcp.encode_command(c, reply=data.draw(st.booleans())) for c in cmds]
    stream = bytes((HELLO,)) + b"".join(telegrams)
    cuts = sorted(data.draw(st.lists(st.integers(0, len(stream)), max_size=5)))
    reader, out = RawTelegramReader(), []
    for a, b in zip([0, *cuts], [*cuts, len(stream)], strict=True):
        out += reader.feed(stream[a:b])
    assert out == [bytes((HELLO,)), *telegrams] and not reader.pending


def test_a_runner_that_takes_mailboxes_gets_the_bricks(nxt) -> None:
    got = {}

    def runner(name, rxe, files, mailboxes=None):
        got["boxes"] = mailboxes
        return _Program()

    nxt.program_runner = runner
    nxt.files.files["p.rxe"] = b"MindstormsNXT"
    assert ask(nxt, lcp.StartProgram("p.rxe")).status == Status.SUCCESS
    assert got["boxes"] is nxt.mailboxes
    ask(nxt, lcp.MessageWrite(1, b"go\0"))
    assert got["boxes"].read(1) == (Status.SUCCESS, b"go\0")  # what the program's VM reads


_BRICK = EmulatedNxt(nxtsim.Simulation(arena="A", seed=2), log=lambda text: None)


@settings(deadline=None, max_examples=150)
@given(NEW_COMMANDS)
def test_the_brick_answers_every_new_command_with_a_reply_of_its_opcode(command) -> None:
    reply = _BRICK.handle(lcp.encode_command(command))
    decoded = lcp.decode_reply(reply, expect=command.OPCODE)  # well formed, the right opcode
    assert decoded.status != Status.BAD_ARGUMENTS  # no handler fell over
