"""The emulated brick as any client meets it: files and programs over LCP through a real pty or
TCP, one client at a time, a client that never reads, truncated frames, fast reconnects, bad
options and fuzzed telegrams."""

from __future__ import annotations

import os
import select
import socket
import subprocess
import sys
import time

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import nxtsim
from nxtsim.cli import main
from nxtsim.errors import LinkError, RunError
from nxtsim.link import lcp
from nxtsim.link.brick_files import FLASH_BYTES
from nxtsim.link.emulator import EmulatedNxt, EmulatorServer, parse_fault
from nxtsim.link.serial_brick import SerialBrick
from nxtsim.link.serve import serve
from nxtsim.link.server import WRITTEN_KEPT

BATTERY = lcp.frame(lcp.encode_command(lcp.GetBatteryLevel()))


def _nxt(**kw) -> EmulatedNxt:
    sim = nxtsim.Simulation(arena="A", seed=0)
    return EmulatedNxt(sim, log=kw.pop("log", lambda text: None), **kw)


@pytest.fixture
def server():
    made: list[EmulatorServer] = []

    def make(pty: bool = True, **kw) -> EmulatorServer:
        nxt = _nxt(program_runner=kw.pop("program_runner", None), log=kw.pop("log", None))
        s = EmulatorServer(nxt, pty=pty, **kw).start()
        made.append(s)
        return s

    yield make
    for s in made:
        s.stop()
        assert s.error is None, s.error


def _read_reply(fd: int, timeout: float = 1.0) -> bytes:
    """One framed reply read from a raw fd (b"" if none comes in time)."""
    reader = lcp.FrameReader()
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if select.select([fd], [], [], max(0.0, end - time.monotonic()))[0]:
            done = reader.feed(os.read(fd, 256))
            if done:
                return done[0]
    return b""


def _raw_pty(device: str) -> int:
    import tty

    fd = os.open(device, os.O_RDWR | os.O_NOCTTY)
    tty.setraw(fd)
    return fd


# --- files and programs ------------------------------------------------------------------------
def test_upload_list_fetch_and_start_over_a_real_pty(server, tmp_path, capsys) -> None:
    started = []

    def runner(name: str, rxe: bytes, brick_files: dict) -> None:
        started.append((name, rxe))
        brick_files["prog.log"] = b"Q = [0 1; 2 3];\n"  # what a program writes

    s = server(program_runner=runner)
    prog = tmp_path / "prog.rxe"
    prog.write_bytes(bytes(range(256)) * 5 + b"end")  # 1283 bytes: 23 WRITE telegrams
    brick = f"serial:{s.device}"
    assert main(["upload", str(prog), "--brick", brick]) == 0
    assert "uploaded" in capsys.readouterr().out
    assert s.nxt.files.files["prog.rxe"] == prog.read_bytes()
    assert main(["upload", str(prog), "--brick", brick]) == 0  # again: replaces it
    assert "replacing" in capsys.readouterr().out
    assert main(["start", "prog.rxe", "--brick", brick]) == 0
    assert started == [("prog.rxe", prog.read_bytes())]
    assert main(["fetch", "--list", "--brick", brick]) == 0
    listing = capsys.readouterr().out
    assert "prog.rxe" in listing and "1283" in listing and "prog.log" in listing
    out = tmp_path / "back.log"
    assert main(["fetch", "prog.log", "--brick", brick, "--out", str(out)]) == 0
    assert out.read_bytes() == b"Q = [0 1; 2 3];\n"
    assert main(["fetch", "prog.log", "--brick", brick, "--out", str(out)]) == 2
    assert "give --force" in capsys.readouterr().err  # an existing file is never overwritten
    assert main(["fetch", "absent.log", "--brick", brick]) == 2
    assert "0x87 FILE_NOT_FOUND" in capsys.readouterr().err


def test_an_uploaded_program_runs_in_the_vm_and_its_log_comes_back(tmp_path, capsys) -> None:
    """The whole round trip of a course program over a real pty: upload the nbc-compiled file,
    STARTPROGRAM, the VM drives the simulated robot in the emulator's brick time, fetch its log."""
    from pathlib import Path

    from nxtsim.vm.program import make_program_runner

    prog = Path(__file__).resolve().parents[1] / "nxc" / "drive_log.rxe"
    sim = nxtsim.Simulation(arena="A", seed=0)
    sim.place_robot(35.0, 15.0, 90.0)  # facing 55 cm of open floor: one second at power 80 fits
    nxt = EmulatedNxt(sim, time_scale=20.0, log=lambda text: None,
                      program_runner=make_program_runner(sim.brick, seed=0))  # fmt: skip
    s = EmulatorServer(nxt, pty=True).start()
    try:
        brick = f"serial:{s.device}"
        assert main(["start", str(prog), "--upload", "--brick", brick]) == 0
        out = tmp_path / "drive.txt"
        deadline = time.monotonic() + 20.0
        while time.monotonic() < deadline and "drive.txt" not in nxt.files.files:
            time.sleep(0.05)  # 1 s of brick time at 20x real time, and the VM's own time
        assert main(["fetch", "drive.txt", "--brick", brick, "--out", str(out)]) == 0
    finally:
        s.stop()
    assert s.error is None, s.error
    rotation = int(out.read_text().split()[0])
    assert 500 < rotation < 900  # one second at power 80 turns a wheel ~560-720 degrees
    x, y, heading = sim.robot_pose()
    assert y > 15.0 + 8.0  # the robot drove forward under the program's own motor commands


def test_without_a_program_runner_start_is_refused_and_logged(server, tmp_path, capsys) -> None:
    logged: list[str] = []
    s = server(log=logged.append)
    prog = tmp_path / "prog.rxe"
    prog.write_bytes(b"MindstormsNXT\0\0\x06")
    assert main(["start", str(prog), "--upload", "--brick", f"serial:{s.device}"]) == 2
    assert "0xEC NO_ACTIVE_PROGRAM" in capsys.readouterr().err
    assert any("no program runner" in line for line in logged)
    assert main(["start", "other.rxe", "--brick", f"serial:{s.device}"]) == 2
    assert "upload it first" in capsys.readouterr().err


def test_bad_names_and_a_full_flash_get_clear_errors(server, tmp_path, capsys) -> None:
    s = server()
    long_name = tmp_path / "a_name_far_too_long.rxe"
    long_name.write_bytes(b"x")
    assert main(["upload", str(long_name), "--brick", f"serial:{s.device}"]) == 2
    assert "at most 15 characters" in capsys.readouterr().err
    big = tmp_path / "big.rxe"
    big.write_bytes(b"\0" * (FLASH_BYTES + 1))
    assert main(["upload", str(big), "--brick", f"serial:{s.device}"]) == 2
    assert "0x82 NO_SPACE" in capsys.readouterr().err
    assert main(["fetch", "x.log", "--brick", "tcp:127.0.0.1:1"]) == 2
    assert "nxtsim serve --tcp" in capsys.readouterr().err  # the CLI says what to do


# --- one client at a time, and a client that stops reading -------------------------------------
def test_a_second_tcp_client_is_told_busy_and_a_reconnect_right_after_close_works(server) -> None:
    s = server(pty=False)
    host, port = s.tcp_address
    with SerialBrick(s.url, ultrasonic=None, timeout=1.0):
        with pytest.raises(LinkError, match="one client at a time"):
            SerialBrick(s.url, ultrasonic=None, timeout=1.0)
    assert s.refused == 1
    for _ in range(20):  # close, then connect at once
        with socket.create_connection((host, port), timeout=2.0) as c:
            c.sendall(BATTERY)
            assert _read_reply(c.fileno(), 2.0)[:2] == bytes(
                (lcp.REPLY, lcp.Opcode.GETBATTERYLEVEL)
            )
    assert s.refused == 1


@pytest.mark.slow
def test_a_client_that_never_reads_is_dropped_and_the_next_one_served(server) -> None:
    logged: list[str] = []
    s = server(stall_timeout_s=0.5, log=logged.append)
    fd = _raw_pty(s.device)
    try:
        tacho = lcp.frame(lcp.encode_command(lcp.GetOutputState(1)))
        os.write(fd, tacho * 1100)  # ~30 KB of replies: more than a pty holds (~20 KB); unread
        end = time.monotonic() + 10
        while s.dropped == 0 and time.monotonic() < end:
            time.sleep(0.05)
        assert s.dropped == 1 and any("read no reply" in line for line in logged)
    finally:
        os.close(fd)
    with SerialBrick(s.url, ultrasonic=None, timeout=1.0) as b:  # the next client is served
        assert 8500 <= b.battery_level() <= 9600
    assert s.alive


def test_a_truncated_frame_does_not_desync_the_link(server) -> None:
    s = server()
    fd = _raw_pty(s.device)
    try:
        os.write(fd, b"\x05\x00\x00\x0b")  # announces 5 bytes, 2 come
        time.sleep(0.3)
        os.write(fd, BATTERY)
        reply = _read_reply(fd)
    finally:
        os.close(fd)
    assert reply[:3] == bytes((lcp.REPLY, lcp.Opcode.GETBATTERYLEVEL, 0)) and s.truncated == 1


def test_the_record_of_replies_stays_bounded(server) -> None:
    s = server()
    fd = _raw_pty(s.device)
    try:
        for _ in range(3 * WRITTEN_KEPT):
            os.write(fd, BATTERY)
            assert _read_reply(fd)
    finally:
        os.close(fd)
    assert len(s.written) == WRITTEN_KEPT


# --- bad options -------------------------------------------------------------------------------
def test_bad_options_are_clear_errors() -> None:
    with pytest.raises(RunError, match="time_scale"):
        _nxt(time_scale=float("inf"))
    for bad in ("low-battery:100000", "delay:3:inf", "delay:3:nan", "drop:0"):
        with pytest.raises(RunError, match="fault"):
            parse_fault(bad)
    for latency in (float("nan"), float("inf"), -1.0):
        with pytest.raises(RunError, match="latency_ms"):
            EmulatorServer(_nxt(), latency_ms=latency)
    with pytest.raises(RunError, match="place"):
        serve(place=(float("nan"), 30.0, 90.0))


@pytest.mark.slow
@pytest.mark.parametrize(
    ("flags", "says"),
    [
        (["--time-scale", "inf"], "--time-scale"),
        (["--fault", "low-battery:100000"], "--fault"),
        (["--latency-ms", "nan"], "--latency-ms"),
        (["--fault", "delay:2:inf"], "--fault"),
        (["--place", "nan", "30", "90"], "--place"),
    ],
)
def test_nxtsim_serve_refuses_bad_flags_at_once(flags: list[str], says: str) -> None:
    proc = subprocess.run(
        [sys.executable, "-m", "nxtsim", "serve", "--pty", *flags],
        capture_output=True,
        text=True,
        timeout=30,
    )
    assert proc.returncode == 2 and says in proc.stderr and "Traceback" not in proc.stderr


# --- fuzzed telegrams --------------------------------------------------------------------------
_FUZZ_NXT = _nxt()
_opcodes = st.sampled_from(sorted(lcp.ALL_COMMANDS) + [0x42, 0xFF])


@pytest.mark.slow
@settings(max_examples=400, deadline=None)
@given(st.sampled_from([0x00, 0x80, 0x01, 0x81, 0x02, 0x55]), _opcodes, st.binary(max_size=130))
def test_the_emulated_brick_answers_any_telegram(kind: int, opcode: int, body: bytes) -> None:
    reply = _FUZZ_NXT.handle(bytes((kind, opcode)) + body)
    if kind in (0x00, 0x01):
        assert reply is not None and reply[0] == lcp.REPLY and reply[1] == opcode
    else:
        assert reply is None


@pytest.mark.slow
def test_the_server_survives_random_bytes_on_the_line(server) -> None:
    import random

    rng = random.Random(7)
    s = server()
    fd = _raw_pty(s.device)
    try:
        for _ in range(40):  # garbage of every length, some of it framed like telegrams
            junk = bytes(rng.randrange(256) for _ in range(rng.randrange(1, 200)))
            if rng.random() < 0.5:
                junk = lcp.frame(junk[: lcp.MAX_SYSTEM_TELEGRAM])
            os.write(fd, junk)
        time.sleep(0.3)  # past the inter-byte timeout: any partial frame is forgotten
        while select.select([fd], [], [], 0.2)[0]:
            os.read(fd, 4096)  # the brick's answers to the garbage
        os.write(fd, BATTERY)
        reply = _read_reply(fd)
    finally:
        os.close(fd)
    assert reply[:3] == bytes((lcp.REPLY, lcp.Opcode.GETBATTERYLEVEL, 0))
    assert s.alive and s.error is None
