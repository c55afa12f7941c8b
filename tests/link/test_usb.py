"""The whole USB path but libusb: nxtsim -> pyusb -> a stand-in backend (tests/link/usb_standin.py)
that carries bulk transfers to a real emulated brick in front of a real Simulation.

nxtsim finds the stand-in only through ``NXTSIM_USB_BACKEND`` (its documented injection point for
tests). A real brick's test is in test_usb_real.py.
"""

from __future__ import annotations

import csv
import json
import sys

import pytest
import usb_standin
from usb_standin import StandInBackend, standin_nxt

from nxtsim import OUT_B, OUT_C
from nxtsim.cli import main
from nxtsim.commands.bricks import NOTHING_FOUND, report, serial_ports
from nxtsim.errors import LinkError, ProtocolError, RunError
from nxtsim.link import lcp
from nxtsim.link.device_info import parse_device_info
from nxtsim.link.remote_files import CHUNK_BYTES
from nxtsim.link.serial_brick import SerialBrick, connect
from nxtsim.link.transport import parse_brick_spec
from nxtsim.link.usb import USB_PACKET_BYTES, UsbTransport, choose_brick, find_bricks

SERIAL_1 = "001653010203"
SERIAL_2 = "0016530A0B0C"
SCALE = 100.0  # the emulated brick runs 100 x real time; SerialBrick paces to match
_COMMAND_TYPES = {lcp.DIRECT_REPLY, lcp.DIRECT_NO_REPLY, lcp.SYSTEM_REPLY, lcp.SYSTEM_NO_REPLY}


@pytest.fixture
def bus(monkeypatch):
    """``bus(*nxts)``: those stand-in NXTs on the bus nxtsim searches (through its variable)."""

    def plug(*nxts):
        usb_standin.BACKEND = StandInBackend(*nxts)
        monkeypatch.setenv("NXTSIM_USB_BACKEND", "usb_standin:BACKEND")
        return usb_standin.BACKEND

    yield plug
    usb_standin.BACKEND = None


def _telegrams_only(nxt) -> None:
    """Every bulk write was one LCP telegram: a command type first, no length prefix, <= 64."""
    assert nxt.writes
    assert all(1 <= len(w) <= USB_PACKET_BYTES for w in nxt.writes)
    assert all(w[0] in _COMMAND_TYPES for w in nxt.writes), [w.hex() for w in nxt.writes[:5]]


def test_brick_spec_usb_forms() -> None:
    assert parse_brick_spec("usb") == "usb"
    assert parse_brick_spec("usb:001653010203") == "usb:001653010203"
    assert parse_brick_spec("usb:00:16:53:0a:0b:0c") == "usb:0016530A0B0C"
    for bad in ("usb:", "usb:a b", "usb:é1"):
        with pytest.raises(RunError, match="usb or usb:SERIAL"):
            parse_brick_spec(bad)


def test_run_random_walk_over_usb_logs_a_run(bus, tmp_path, capsys) -> None:
    nxt = standin_nxt(SERIAL_1, time_scale=SCALE)
    bus(nxt)
    out = tmp_path / "walk"
    argv = ["run", "random_walk", "--brick", "usb", "--steps", "50", "--time-scale", str(SCALE),
            "--out", str(out), "--no-plots"]  # fmt: skip
    assert main(argv) == 0, capsys.readouterr().err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["brick"] == "usb" and summary["steps"] == 50 and summary["status"] == "complete"
    with open(out / "steps.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert [int(r["step"]) for r in rows] == list(range(1, 51))
    assert all(r["x_cm"] == "" for r in rows)  # a real brick's log: no pose
    # the encoders logged are the emulated wheels' (they turned), and the run drove the robot
    # (a step that reads no encoder logs none, as on any real brick)
    left = [int(r["enc_left"]) for r in rows if r["enc_left"]]
    right = [int(r["enc_right"]) for r in rows if r["enc_right"]]
    assert len(left) > 25 and any(left) and any(right)
    x, y, _ = nxt.nxt.sim.robot_pose()
    assert (x, y) != (35.0, 35.0)
    assert nxt.nxt.counts["GETOUTPUTSTATE"] >= 50 and nxt.nxt.counts["SETOUTPUTSTATE"] >= 1
    assert nxt.resets == 1 and nxt.configuration == 1  # reset, configured, interface 0 claimed
    _telegrams_only(nxt)


def test_upload_start_fetch_and_list_over_usb(bus, tmp_path, capsys) -> None:
    started = []

    def runner(name: str, rxe: bytes, brick_files: dict) -> None:
        started.append((name, rxe))
        brick_files["prog.log"] = b"V = [1 2 3];\n"

    nxt = standin_nxt(SERIAL_1, program_runner=runner)
    bus(nxt)
    prog = tmp_path / "prog.rxe"
    prog.write_bytes(bytes(range(256)) * 3 + b"tail")  # 772 bytes: 14 WRITE telegrams of 64
    assert main(["upload", str(prog), "--brick", "usb"]) == 0
    assert "uploaded" in capsys.readouterr().out
    assert nxt.nxt.files.files["prog.rxe"] == prog.read_bytes()
    assert main(["start", "prog.rxe", "--brick", f"usb:{SERIAL_1}"]) == 0
    assert started == [("prog.rxe", prog.read_bytes())]
    assert main(["fetch", "--list", "--brick", "usb:00:16:53:01:02:03"]) == 0
    listing = capsys.readouterr().out
    assert "prog.rxe" in listing and "772" in listing and "prog.log" in listing
    back = tmp_path / "back.log"
    assert main(["fetch", "prog.log", "--brick", "usb", "--out", str(back)]) == 0
    assert back.read_bytes() == b"V = [1 2 3];\n"
    assert main(["fetch", "absent.log", "--brick", "usb"]) == 2
    assert "0x87 FILE_NOT_FOUND" in capsys.readouterr().err
    _telegrams_only(nxt)
    assert max(len(w) for w in nxt.writes) == 3 + CHUNK_BYTES  # a WRITE: 01 83 handle, data


def test_bricks_lists_the_brick_on_usb(bus, capsys) -> None:
    nxt = standin_nxt(SERIAL_1)
    bus(nxt)
    assert main(["bricks"]) == 0
    out = capsys.readouterr().out
    lines = [line for line in out.splitlines() if f"usb:{SERIAL_1}" in line]
    assert len(lines) == 1 and "bus 1 device 5" in lines[0], out
    answer = nxt.nxt.handle(bytes((lcp.SYSTEM_REPLY, 0x9B)))
    info = parse_device_info(answer)
    if info is None:  # the emulator does not model GETDEVICEINFO: the serial alone is shown
        assert "did not answer GETDEVICEINFO" in lines[0]
    else:
        assert repr(info.name) in lines[0]
    assert "Serial ports:" in out
    assert nxt.resets == 0  # a listing asks the name, it never resets a brick
    assert main(["bricks", "--no-names"]) == 0
    assert "GETDEVICEINFO" not in capsys.readouterr().out


def test_a_device_info_reply_is_read_as_the_firmware_lays_it_out() -> None:
    # 02 9B status, name (15 bytes, NUL-padded), address (7), signal (u32), free flash (u32)
    reply = bytes((0x02, 0x9B, 0x00)) + b"CastorBot".ljust(15, b"\0")
    reply += bytes((0x00, 0x16, 0x53, 0x01, 0x02, 0x03, 0x00)) + (0).to_bytes(4, "little")
    reply += (81234).to_bytes(4, "little")
    info = parse_device_info(reply)
    assert info is not None
    assert (info.name, info.bluetooth_address, info.free_flash_bytes) == (
        "CastorBot",
        "00:16:53:01:02:03",
        81234,
    )
    assert parse_device_info(bytes((0x02, 0x9B, 0xBD))) is None  # "unknown command opcode"
    assert parse_device_info(reply[:2] + b"\x87" + reply[3:]) is None  # a refusal


def test_bricks_says_in_one_line_when_there_is_none(bus, capsys) -> None:
    bus()  # an empty bus
    assert report([], None, []) == [NOTHING_FOUND]
    assert main(["bricks"]) == 0
    out = capsys.readouterr().out.splitlines()
    if not serial_ports():  # this machine has no Bluetooth serial port either
        assert out == [NOTHING_FOUND]
    else:
        assert "  none" in out[:3]


def test_bricks_all_lists_every_serial_port_pyserial_finds(bus, capsys) -> None:
    from serial.tools import list_ports

    bus()
    assert main(["bricks", "--all"]) == 0
    out = capsys.readouterr().out
    for port in list_ports.comports():
        assert f"serial:{port.device}" in out
    assert {d for d, _ in serial_ports()} <= {d for d, _ in serial_ports(all_ports=True)}


def test_two_bricks_without_a_serial_are_named(bus, tmp_path, capsys) -> None:
    bus(standin_nxt(SERIAL_1), standin_nxt(SERIAL_2, address=6))
    f = tmp_path / "a.txt"
    f.write_text("x")
    assert main(["upload", str(f), "--brick", "usb"]) == 2
    err = capsys.readouterr().err
    assert "2 NXTs on USB" in err and SERIAL_1 in err and SERIAL_2 in err
    assert "--brick usb:SERIAL" in err
    assert main(["run", "random_walk", "--brick", "usb", "--steps", "2",
                 "--out", str(tmp_path / "r")]) == 2  # fmt: skip
    assert "2 NXTs on USB" in capsys.readouterr().err
    # a serial chooses one of them
    assert main(["upload", str(f), "--brick", f"usb:{SERIAL_2.lower()}"]) == 0
    assert "a.txt" in usb_standin.BACKEND.devices[1].nxt.files.files
    assert "a.txt" not in usb_standin.BACKEND.devices[0].nxt.files.files


def test_a_wrong_serial_names_the_serials_found(bus, tmp_path, capsys) -> None:
    bus(standin_nxt(SERIAL_1), standin_nxt(SERIAL_2, address=6))
    assert main(["fetch", "--list", "--brick", "usb:WRONG"]) == 2
    err = capsys.readouterr().err
    assert "no NXT on USB with serial number WRONG" in err
    assert f"found {SERIAL_1}, {SERIAL_2}" in err


def test_no_brick_and_permission_denied_are_clear(bus, capsys) -> None:
    bus()
    with pytest.raises(LinkError, match="no NXT on USB: switch the brick on"):
        connect("usb")
    bus(standin_nxt(SERIAL_1, permitted=False))
    assert main(["fetch", "--list", "--brick", "usb"]) == 2
    err = capsys.readouterr().err
    assert "permission denied" in err and "udev rule of docs/real-robot.md" in err
    assert "Traceback" not in err
    assert main(["bricks"]) == 0
    out = capsys.readouterr().out
    assert "bus 1 device 5" in out and "permission denied" in out


def test_a_brick_another_program_holds_is_busy_and_not_reset(bus, capsys) -> None:
    nxt = standin_nxt(SERIAL_1)
    bus(nxt)
    nxt.held_elsewhere = True
    assert main(["fetch", "--list", "--brick", "usb"]) == 2
    assert "the brick is busy" in capsys.readouterr().err
    assert main(["bricks"]) == 0
    assert "busy" in capsys.readouterr().out
    assert nxt.resets == 0 and not nxt.writes


@pytest.mark.slow
def test_the_variable_reaches_nxtsim_in_another_process(tmp_path) -> None:
    import os
    import subprocess
    from pathlib import Path

    here = Path(__file__).resolve().parent  # the stand-in's folder; the repository two up
    env = dict(os.environ, NXTSIM_USB_BACKEND="usb_standin:one_brick")
    env["PYTHONPATH"] = os.pathsep.join(
        [str(here.parents[1]), str(here), env.get("PYTHONPATH", "")]
    )
    argv = [sys.executable, "-m", "nxtsim", "run", "random_walk", "--brick", "usb", "--steps",
            "20", "--time-scale", "100", "--out", str(tmp_path / "r"), "--no-plots"]  # fmt: skip
    r = subprocess.run(argv, capture_output=True, text=True, timeout=120, env=env)
    assert r.returncode == 0, r.stderr
    assert json.loads((tmp_path / "r" / "summary.json").read_text())["steps"] == 20
    env.pop("NXTSIM_USB_BACKEND")  # without it, nxtsim never finds the stand-in
    r = subprocess.run([sys.executable, "-m", "nxtsim", "bricks"], capture_output=True,
                       text=True, timeout=120, env=env)  # fmt: skip
    assert r.returncode == 0 and "001653010203" not in r.stdout


def test_without_pyusb_the_error_says_to_install_it(bus, monkeypatch) -> None:
    bus(standin_nxt(SERIAL_1))
    for name in ("usb", "usb.core", "usb.util"):
        monkeypatch.setitem(sys.modules, name, None)  # Python's own "not installed"
    with pytest.raises(LinkError, match="needs pyusb.*pip install pyusb"):
        find_bricks()


def test_a_bad_backend_variable_is_a_clear_error(monkeypatch) -> None:
    monkeypatch.setenv("NXTSIM_USB_BACKEND", "usb_standin:NOPE")
    with pytest.raises(LinkError, match="NXTSIM_USB_BACKEND='usb_standin:NOPE' names no object"):
        find_bricks()
    monkeypatch.setenv("NXTSIM_USB_BACKEND", "usb_standin:PACKET")
    with pytest.raises(LinkError, match="is not a pyusb backend"):
        find_bricks()


def test_serial_brick_over_usb_and_an_unplugged_cable(bus) -> None:
    nxt = standin_nxt(SERIAL_1)
    bus(nxt)
    brick = SerialBrick("usb", time_scale=SCALE, timeout=0.2, retries=1, warn=lambda t: None)
    try:
        brick.on_fwd(OUT_B, 60)
        brick.on_fwd(OUT_C, 60)
        for _ in range(4):
            brick.wait(250)
        turned = brick.motor_rotation_count(OUT_B)
        brick_s = nxt.nxt.sim_ms / 1000.0  # the brick time that passed, however loaded the host
        assert 100 < turned < 1000 * brick_s  # >= 1 s at power 60; never beyond 1000 deg/s
        assert 6000 < brick.battery_level() < 10000
        nxt.plugged = False
        with pytest.raises(LinkError, match=f"usb:{SERIAL_1}.*USB cable plugged in"):
            for _ in range(4):
                brick.wait(250)
                brick.motor_rotation_count(OUT_B)
    finally:
        brick.close()


def test_the_transport_refuses_a_telegram_larger_than_a_packet(bus) -> None:
    bus(standin_nxt(SERIAL_1))
    transport = UsbTransport(choose_brick(find_bricks(), None))
    try:
        with pytest.raises(ProtocolError, match="65 bytes does not fit the NXT's USB packet"):
            transport.send([bytes(65)])
    finally:
        transport.close()
