"""NXC programs compiled by nbc run on the virtual NXT: C arithmetic, threads, devices, files,
the CPU-time model, and the bad programs (index out of range, full flash, never ending)."""

import csv
import json
import struct
from pathlib import Path

import pytest
from helpers import cli

import nxtsim
from nxtsim.runner.vm_run import run_program
from nxtsim.vm import VM, load_rxe
from nxtsim.vm.program import BrickProgram

NXC = Path(__file__).resolve().parents[1] / "nxc"


def _lines(result, name):
    return result.files[name].decode().split("\r\n")[:-1]


def _c_div(x, y):
    q = abs(x) // abs(y)
    return q if (x < 0) == (y < 0) else -q


def _wrap(x, bits, signed=True):
    x &= (1 << bits) - 1
    return x - (1 << bits) if signed and x >> (bits - 1) else x


def _f32(x):
    return struct.unpack("<f", struct.pack("<f", x))[0]


def test_c_arithmetic_types_strings_arrays_and_structs(tmp_path):
    r = run_program(NXC / "arith.rxe", out=tmp_path, plots=False)
    assert r.summary["status"] == "finished"
    a, b, u = -7, 2, 7
    f = _f32(1.5)
    expected = [
        _c_div(a, b), a - b * _c_div(a, b), 0, a,  # C division, x/0 = 0, x%0 = x
        u // b, 700000, _wrap(2147483647 + b, 32),
        _wrap(250 + 10, 8, signed=False), _wrap(-300 * 200, 16),
        int((a & 0xFFFFFFFF) < u), int(a < b),  # a long against an unsigned long: unsigned
        f"{_f32(f * _f32(-2.25)):.2f}", "3", f"{_f32(f / 4):.2f}",
        f"{_f32(_f32(0.1) * 3):.2f}".rstrip("0"),
        23 + 10, -7, "abcde", "bcd", 5, 42, 7, 3,
    ]  # fmt: skip
    assert _lines(r, "arith.txt") == [str(e) for e in expected]


def test_polymorphic_opcodes_on_arrays_and_clusters():
    """poly.nbc (NBC assembly) checks ten results itself; the score comes out as a tone."""
    r = run_program(NXC / "poly.rxe", out=None, plots=False)
    assert r.summary["status"] == "finished"
    assert [t["frequency_hz"] for t in r.summary["tones"]] == [1000 + 10]


def test_threads_mutex_subroutine_precedes(tmp_path):
    r = run_program(NXC / "threads.rxe", out=tmp_path, plots=False)
    counter, calls, order, tick = (int(x) for x in _lines(r, "threads.txt"))
    assert r.summary["status"] == "stopped"
    assert counter == 50 * 1 + 50 * 2  # no update lost: the mutex held across the Wait(1)
    assert calls == 100
    assert order in (12, 21)
    # 100 critical sections of Wait(1) each, one at a time: at least 100 ms of brick time
    assert 100 <= tick <= r.summary["brick_time_ms"]


def test_devices_motors_sonar_touch_buttons_tone_lcd(tmp_path):
    r = run_program(NXC / "devices.rxe", out=tmp_path, buttons="3:enter", seed=1)
    d0, t_us, rot, tacho, tacho2, rot2, d1, touch, t_press, mv = (
        int(x) for x in _lines(r, "devices.txt"))  # fmt: skip
    with open(tmp_path / "trace.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    sonar = [int(x["value"]) for x in rows if x["kind"] == "ultrasonic"]
    assert sonar == [d0, d1]  # SensorUS returns what the I2C read fetched
    assert 15 + 15 <= t_us <= 60  # NXC waits 15 ms, writes, polls every 15 ms, reads
    assert rot == tacho > 300  # one second at power 80
    assert abs(tacho2) < 40 and rot2 >= rot  # ResetTachoCount leaves the rotation count
    assert d1 < d0  # driven towards the wall it faces
    assert t_press == 3000  # the scripted press at 3 s
    assert 6000 < mv < 10000
    assert touch in (0, 1, 2)
    motors = [x for x in rows if x["kind"] == "motor"]
    assert [(m["port"], m["what"], m["value"]) for m in motors[:4]] == [
        ("B", "fwd", "80"),
        ("C", "fwd", "80"),
        ("B", "off", "0"),
        ("C", "off", "0"),
    ]
    assert float(motors[2]["y_cm"]) > float(motors[0]["y_cm"]) + 10  # the pose moved
    assert r.summary["tones"][0]["frequency_hz"] == 880
    lcd = r.vm.sys.lcd
    assert lcd.pixel(50, 52) and lcd.pixel(30, 32)  # circle top and left
    assert lcd.pixel(10, 10) and lcd.pixel(30, 20)  # rectangle corners
    assert all(lcd.pixel(x, 0) for x in range(100))  # the bottom line
    assert not lcd.pixel(50, 32)  # the circle is hollow, and the text was cleared
    for name in ("lcd.png", "trajectory.png", "summary.json", "brick/devices.txt"):
        assert (tmp_path / name).is_file()


def test_file_system_create_read_append_rename_delete(tmp_path):
    r = run_program(NXC / "files.rxe", out=tmp_path, plots=False)
    report = dict(x.split("=") for x in _lines(r, "report.txt")[:-1])
    assert report == {"again": str(0x8F00), "line": "5", "append": "0", "rename": "0",
                      "gone": str(0x8700), "delete": "0"}  # fmt: skip
    assert _lines(r, "report.txt")[-1] == "hello"
    assert sorted(p.name for p in (tmp_path / "brick").iterdir()) == ["b.txt", "report.txt"]
    assert (tmp_path / "brick/b.txt").read_bytes() == b"hello world"


def test_rotate_motor_stops_at_its_tacho_limit(tmp_path):
    r = run_program(NXC / "rotate.rxe", out=tmp_path, plots=False)
    assert r.summary["status"] == "finished"
    turned = r.vm.brick.motor_rotation_count(1)
    assert 360 <= turned < 400  # the limit ends the move (run state idle), then RotateMotor brakes
    motors = [(m[1], m[3]) for m in _trace_rows(tmp_path) if m[1] == "motor"]
    assert motors[0] == ("motor", "fwd")
    assert motors[1][1].startswith("limit reached at 36")  # TachoCount 360..369 at the end
    assert motors[2] == ("motor", "off")  # NXC RotateMotor's own brake after the limit


def _trace_rows(folder):
    with open(folder / "trace.csv", newline="") as fh:
        return [
            (row["time_ms"], row["kind"], row["port"], row["what"]) for row in csv.DictReader(fh)
        ]


@pytest.mark.slow
def test_same_seed_same_trace(tmp_path):
    for k in (1, 2):
        run_program(NXC / "devices.rxe", out=tmp_path / str(k), buttons="1:enter", seed=5,
                    plots=False)  # fmt: skip
    assert (tmp_path / "1/trace.csv").read_bytes() == (tmp_path / "2/trace.csv").read_bytes()


@pytest.mark.slow
def test_cpu_time_model_counts_instructions():
    sim = nxtsim.Simulation(arena="A", seed=0)
    for ips in (120_000, 60_000):
        vm = VM(load_rxe(NXC / "loop.rxe"), sim.brick, instructions_per_s=ips)
        assert vm.run(10**9) == "finished"
        assert vm.instructions > 100_000 * 9  # 100,000 iterations, 9+ instructions each
        assert abs(vm.tick - vm.instructions * 1000 / ips) <= 1


def test_program_that_never_ends_is_stopped_by_the_time_limit(tmp_path):
    r = cli("run", str(NXC / "forever.rxe"), "--time-limit", "2", "--out", str(tmp_path),
            "--no-plots")  # fmt: skip
    assert r.returncode == 0
    assert "time limit: stopped after 2 s of brick time" in r.stdout
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["status"] == "time-limit" and s["brick_time_ms"] == 2000
    assert s["instructions"] == 2000 * 120


def test_index_out_of_range_stops_the_program(tmp_path):
    r = cli("run", str(NXC / "index_oob.rxe"), "--out", str(tmp_path), "--no-plots")
    assert r.returncode == 2
    assert "index 5 out of range for an array of 5 elements" in r.stderr
    assert "ERR_ARG" in r.stderr and "Traceback" not in r.stderr


def test_full_file_system_is_reported(tmp_path):
    r = run_program(NXC / "fsfull.rxe", out=tmp_path, plots=False)
    assert r.summary["status"] == "finished"
    assert "file system is full" in r.summary["warnings"][0]
    assert "NOSPACE, 0x8200" in r.summary["warnings"][0]
    assert "huge.log" not in r.files and (tmp_path / "brick/small.log").is_file()
    assert r.vm.sys.lcd.rows() != ["." * 100] * 64  # NumOut showed the status code


def test_enhanced_program_gets_one_clear_error(tmp_path):
    r = cli("run", str(NXC / "enhanced.rxe"), "--out", str(tmp_path))
    assert r.returncode == 2
    assert "standard firmware 1.29 only" in r.stderr and "Traceback" not in r.stderr


def test_nxc_source_is_compiled_first(tmp_path):
    if not __import__("shutil").which("nbc"):
        pytest.skip("nbc is not installed")
    src = tmp_path / "arith.nxc"
    src.write_bytes((NXC / "arith.nxc").read_bytes())
    r = run_program(src, out=tmp_path / "run", plots=False)
    assert (tmp_path / "run/arith.rxe").read_bytes() == (NXC / "arith.rxe").read_bytes()
    assert _lines(r, "arith.txt")[0] == "-3"


def test_nxc_without_nbc_says_how_to_install_it(tmp_path):
    import subprocess
    import sys

    env = {"PATH": str(tmp_path / "no-bin"), "HOME": str(tmp_path)}  # no nbc on this PATH
    r = subprocess.run([sys.executable, "-m", "nxtsim", "run", str(NXC / "arith.nxc"), "--out",
                        str(tmp_path / "run")], capture_output=True, text=True, env=env,
                       timeout=120)  # fmt: skip
    assert r.returncode == 2
    assert "nbc is not installed" in r.stderr and "apt-get install nbc" in r.stderr
    assert "Traceback" not in r.stderr


def test_brick_program_on_a_clock_driven_from_outside():
    """The emulated brick's way: shared files, time moved on in small steps by the caller."""
    sim = nxtsim.Simulation(arena="A", seed=0)
    files = {}
    prog = BrickProgram(sim.brick, "threads.rxe", (NXC / "threads.rxe").read_bytes(), files)
    steps = 0
    while prog.running and steps < 1000:
        prog.advance(7)
        steps += 1
    assert prog.stop_reason == "stopped" and prog.error is None
    assert files["threads.txt"].split(b"\r\n")[:2] == [b"150", b"100"]
    assert sim.brick.current_tick() == 7 * steps  # the world kept the caller's time
