"""Sound, mailboxes and the modules' I/O maps on the virtual NXT (issue 18, item 3): NXC
programs compiled by nbc call SoundPlayFile, MessageRead/MessageWrite and IOMapRead/IOMapWrite,
and the run logs or models each of them as firmware 1.29 does."""

import struct
import time
from pathlib import Path

import pytest

import nxtsim
from nxtsim.robot.mailboxes import (
    ERR_INVALID_QUEUE,
    ERR_INVALID_SIZE,
    MESSAGES_PER_QUEUE,
    STAT_MSG_EMPTY_MAILBOX,
    Mailboxes,
)
from nxtsim.runner.vm_run import BrickInputs, run_program
from nxtsim.vm import VM, load_rxe
from nxtsim.vm.iomap import LDR_MODULENOTFOUND, read_iomap, write_iomap
from nxtsim.vm.program import BrickProgram

NXC = Path(__file__).resolve().parents[1] / "nxc"


@pytest.fixture(scope="module", autouse=True)
def _first_world():
    """The process's first world runs the physics self-test (~0.8 s): in setup, not in a test."""
    nxtsim.Simulation(arena="A", seed=0)


def _lines(result, name):
    return result.files[name].decode().split("\r\n")[:-1]


def _rso(tmp_path, samples: int, rate_hz: int) -> Path:
    """An NXT sound file: format, data bytes, sample rate, play mode (big-endian u16s)."""
    path = tmp_path / "beep.rso"
    path.write_bytes(struct.pack(">4H", 0x0100, samples, rate_hz, 0) + bytes(samples))
    return path


def test_mailboxes_keep_five_messages_and_the_firmware_status_codes():
    boxes = Mailboxes()
    for i in range(7):
        assert boxes.write(3, f"{i}\0".encode()) == 0
    assert boxes.size(3) == MESSAGES_PER_QUEUE and boxes.dropped == 2 and boxes.size(20) == 0
    assert boxes.read(3, remove=False) == (0, b"2\0")  # the two oldest went
    assert [boxes.read(3)[1] for _ in range(5)] == [f"{i}\0".encode() for i in range(2, 7)]
    assert boxes.read(3) == (STAT_MSG_EMPTY_MAILBOX, b"")
    assert boxes.write(20, b"x\0") == ERR_INVALID_QUEUE
    assert boxes.write(0, b"x" * 59 + b"\0") == ERR_INVALID_SIZE  # 60 bytes with the NUL


def test_a_program_reads_its_inbox_answers_and_plays_a_sound_file(tmp_path):
    inputs = BrickInputs(messages=("0:hello",), files=(_rso(tmp_path, 4000, 8000),))
    r = run_program(NXC / "messages.rxe", out=tmp_path, plots=False, inputs=inputs)
    s = r.summary
    assert s["status"] == "finished"
    lines = _lines(r, "messages.txt")
    assert lines[:3] == ["0", "hello", "0"]  # the message was there at tick 0
    # box 3 took 7 messages: a peek at the oldest kept (3), then 3..7 and an empty queue
    assert lines[3:10] == ["3", "0:3", "0:4", "0:5", "0:6", "0:7", f"{STAT_MSG_EMPTY_MAILBOX}:"]
    assert lines[10] == str(ERR_INVALID_QUEUE)
    assert lines[11:13] == ["2", "2"]  # SoundFlags RUNNING, SoundState FILE
    assert 495 <= int(lines[13]) <= 501  # 4000 samples at 8 kHz: 500 ms
    assert lines[14] == "3"  # the tone plays: SOUND_STATE_TONE
    assert s["mailboxes_left"] == {"10": ["echo hello"]}  # the answer waits in outbox 10
    assert [f["file"] for f in s["sound_files"]] == ["beep.rso", "missing.rso"]
    assert s["sound_files"][0]["length_ms"] == 500 and s["sound_files"][1]["length_ms"] is None
    assert s["tones"][0]["frequency_hz"] == 440
    assert any("missing.rso" in w and "no such file" in w for w in s["warnings"])
    kinds = (tmp_path / "trace.csv").read_text()
    assert "sound_file,,beep.rso,500" in kinds and "message,,write box 10,echo hello" in kinds


def test_without_a_message_the_program_waits_and_gets_the_empty_mailbox_status(tmp_path):
    r = run_program(NXC / "messages.rxe", out=None, plots=False, time_limit_s=8)
    lines = _lines(r, "messages.txt")
    assert lines[0] == str(STAT_MSG_EMPTY_MAILBOX) and lines[1] == ""
    assert int(lines[2]) >= 5000  # it polled for 5 s


def test_the_emulated_brick_shares_its_mailboxes_with_the_program():
    """What ``nxtsim serve`` does: the brick's Mailboxes go to the program runner, LCP
    MESSAGEWRITE fills them, MESSAGEREAD empties the outbox."""
    sim = nxtsim.Simulation(arena="A", seed=0)
    boxes = Mailboxes()
    boxes.write(0, b"stale\0")  # from before the program: starting it empties the queues
    prog = BrickProgram(sim.brick, "messages.rxe", (NXC / "messages.rxe").read_bytes(), {},
                        mailboxes=boxes)  # fmt: skip
    assert boxes.pending() == {}
    prog.advance(50)
    assert boxes.read(10) == (STAT_MSG_EMPTY_MAILBOX, b"")  # still waiting for its message
    assert boxes.write(0, b"from the PC\0") == 0  # LCP MESSAGEWRITE
    while prog.running:
        prog.advance(20)
    assert boxes.read(10) == (0, b"echo from the PC\0")  # LCP MESSAGEREAD of outbox 10


def test_io_maps_of_the_modelled_modules(tmp_path):
    r = run_program(NXC / "iomap.rxe", out=tmp_path, plots=False, buttons="1:enter")
    s = r.summary
    name, volume, rot_map, rot, presses, lit, mv, free, ls_len = _lines(r, "iomap.txt")
    assert name == "ROBO" and s["brick_name"] == "ROBO"  # SetBrickDataName, Comm.mod
    assert volume == "3"  # SetSoundVolume then SoundVolume (Sound.mod Volume)
    assert rot_map == rot and int(rot) > 150  # Output.mod RotationCount = GETOUT's
    assert presses == "1"  # Button.mod PressedCnt of the centre button
    assert int(lit) > 5  # Display.mod Normal: the text's columns are lit
    assert 6000 < int(mv) < 10000 and int(free) > 100_000
    lcd = r.vm.sys.lcd.buf
    assert lcd[4 * 100 + 50] == 0xFF and lcd[4 * 100 + 51] == 0x81  # SetDisplayNormal
    assert ls_len == "4"  # the unmodelled read gave zeros, and said so:
    assert any("Low Speed.mod bytes 0..3 is not modelled" in w for w in s["warnings"])


@pytest.fixture(scope="module")
def vm():
    sim = nxtsim.Simulation(arena="A", seed=0)
    return VM(load_rxe(NXC / "arith.rxe"), sim.brick)


def test_unknown_modules_and_unmodelled_bytes_are_never_silent(vm):
    assert read_iomap(vm, "Nothing.mod", 0, 4) == (LDR_MODULENOTFOUND, b"")
    assert any("'Nothing.mod': firmware 1.29 has no such module" in w for w in vm.sys.warnings)
    status, data = read_iomap(vm, "Display.mod", 0, 4)  # the draw function's pointer
    assert status == -17 and data == bytes(4)
    assert any("Display.mod bytes 0..3 is not modelled" in w for w in vm.sys.warnings)
    assert write_iomap(vm, "Output.mod", 0, b"\0\0\0\0") == -17  # TachoCount is read-only
    assert any("TachoCount[0]: read-only" in w for w in vm.sys.warnings)
    assert read_iomap(vm, "Ui.mod", 0, 65)[0] == -19  # more than 64 bytes at once


def test_io_map_fields_read_the_state_behind_them(vm):
    status, data = read_iomap(vm, "command.mod", 20, 4)  # names are case-insensitive
    assert status == 0 and struct.unpack("<I", data)[0] == vm.tick_now()
    assert read_iomap(vm, "Command.mod", 32, 20)[1].rstrip(b"\0") == b"arith.rxe"
    assert write_iomap(vm, "Sound.mod", 0, struct.pack("<HH", 880, 300)) == 0  # Freq, Duration
    assert write_iomap(vm, "Sound.mod", 28, b"\x02") == 0  # Mode: tone
    assert write_iomap(vm, "Sound.mod", 26, b"\x01") == 0  # Flags: UPDATE plays it
    assert vm.sys.sound.tones[-1]["frequency_hz"] == 880
    assert read_iomap(vm, "Sound.mod", 26, 2)[1] == bytes([0x02, 0x03])  # RUNNING, TONE
    assert write_iomap(vm, "Input.mod", 8, b"\x01") == 0  # SensorType of S1: a switch
    assert vm.io.inp[0][0] == 1


def test_the_emulated_brick_can_read_a_running_programs_screen():
    """LCP READIOMAP of the display module (what nxt-screenshot asks) by module id."""
    sim = nxtsim.Simulation(arena="A", seed=0)
    prog = BrickProgram(sim.brick, "iomap.rxe", (NXC / "iomap.rxe").read_bytes(), {})
    while prog.running:
        prog.advance(100)
    display_id, normal = 0x000A0001, 119  # Display.mod, its normal screen (8 lines x 100)
    assert prog.read_iomap(display_id, normal + 4 * 100 + 50, 2) == (0, b"\xff\x81")
    assert prog.read_iomap(display_id, normal, 64)[1] == bytes(prog.vm.sys.lcd.buf[:64])
    assert prog.write_iomap("Display.mod", normal, b"\x0f") == 0
    assert prog.vm.sys.lcd.buf[0] == 0x0F


def test_nxt_python_talks_to_a_real_program_on_the_emulated_brick():
    """nxt-python's message_write reaches the NXC program's ReceiveMessage on ``nxtsim serve``'s
    brick (the VM as its program runner), and its SendResponseString comes back through
    message_read: the brick's mailboxes, the VM's and the LCP side's, are one object."""
    devfile = pytest.importorskip("nxt.backend.devfile")
    nxt_error = pytest.importorskip("nxt.error")
    from nxtsim.link.emulator import EmulatedNxt, EmulatorServer
    from nxtsim.vm.program import make_program_runner

    sim = nxtsim.Simulation(arena="A", seed=0)
    nxt = EmulatedNxt(sim, log=lambda text: None, program_runner=make_program_runner(sim.brick))
    nxt.files.files["messages.rxe"] = (NXC / "messages.rxe").read_bytes()
    server = EmulatorServer(nxt).start()
    try:
        brick = next(devfile.get_backend().find(filename=server.device))
        try:
            brick.start_program("messages.rxe")
            brick.message_write(0, b"hi brick")  # nxt-python adds the NUL
            deadline = time.monotonic() + 10
            while True:  # the program polls its inbox every 10 ms of brick time
                try:
                    answer = brick.message_read(10, 0, True)
                    break
                except nxt_error.EmptyMailboxError:
                    assert time.monotonic() < deadline, "the program never answered"
                    time.sleep(0.02)
            assert answer == (0, b"echo hi brick\0")
        finally:
            brick.close()
    finally:
        server.stop()
