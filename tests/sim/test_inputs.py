"""User inputs that must be refused cleanly: robot files, run options, odd files, closed pipes."""

import dataclasses
import math
import os
import subprocess
import sys

import pytest
from helpers import cli

from nxtsim.arena.model import Arena
from nxtsim.errors import ArenaError, RobotConfigError, RunError
from nxtsim.robot.spec import FIELD_RANGES, MOTOR_PORT_FIELDS, SENSOR_PORT_FIELDS, RobotSpec
from nxtsim.sim.simulation import Simulation, child_rng

NUMERIC_FIELDS = [
    f.name
    for f in dataclasses.fields(RobotSpec)
    if type(f.default) in (int, float) and f.name not in MOTOR_PORT_FIELDS + SENSOR_PORT_FIELDS
]


def test_every_numeric_robot_field_has_a_range_holding_its_default():
    assert sorted(FIELD_RANGES) == sorted(NUMERIC_FIELDS)
    default = RobotSpec()
    for name, allowed in FIELD_RANGES.items():
        assert allowed.low <= getattr(default, name) <= allowed.high, name
        assert allowed.why


@pytest.mark.parametrize("name", NUMERIC_FIELDS)
@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf, 1e308])
def test_robot_file_refuses_non_finite_and_huge_numbers(tmp_path, name, bad):
    with pytest.raises(RobotConfigError, match=f"'{name}'"):
        RobotSpec.from_dict({name: bad}, source="r.toml")


def test_robot_file_message_names_file_field_value_and_range(tmp_path):
    path = tmp_path / "wide.toml"
    path.write_text("chassis_back_cm = nan\n")
    with pytest.raises(RobotConfigError) as err:
        RobotSpec.load(path)
    assert str(err.value).startswith(f"{path}: robot parameter 'chassis_back_cm' = nan")
    assert "allowed -40 to -1" in str(err.value)


@pytest.mark.parametrize("field", MOTOR_PORT_FIELDS)
@pytest.mark.parametrize("port", [-1, 3, 7])
def test_motor_ports_outside_out_a_to_out_c_are_refused(field, port):
    with pytest.raises(RobotConfigError, match=f"'{field}' = {port} is not a port"):
        RobotSpec.from_dict({field: port})


@pytest.mark.parametrize("field", SENSOR_PORT_FIELDS)
@pytest.mark.parametrize("port", [-1, 4, 7])
def test_sensor_ports_outside_s1_to_s4_are_refused(field, port):
    with pytest.raises(RobotConfigError, match=f"'{field}' = {port} is not a port"):
        RobotSpec.from_dict({field: port})


def test_two_devices_on_one_port_are_refused():
    with pytest.raises(RobotConfigError, match="both wired to port"):
        RobotSpec.from_dict({"left_motor": 1, "right_motor": 1})
    with pytest.raises(RobotConfigError, match="both wired to port"):
        RobotSpec(ultrasonic=2, left_bumper=2)


def test_a_robot_that_does_not_fit_at_the_start_is_refused_when_loaded():
    with pytest.raises(
        RobotConfigError, match="does not fit inside arena A.*outside the enclosure"
    ):
        Simulation("A", robot={"bumper_x_cm": 40.0})
    small = Arena.box(30, 30)
    with pytest.raises(RobotConfigError, match="does not fit"):
        Simulation(small, robot={"chassis_half_width_cm": 20.0, "bumper_half_width_cm": 25.0})
    Simulation("A")  # the course's robot fits


def test_seeds_beyond_32_bits_are_refused_not_wrapped():
    with pytest.raises(RunError, match="2\\*\\*32 - 1"):
        child_rng(2**64, "physics")
    with pytest.raises(RunError):
        Simulation("A", seed=-1)
    proc = cli("run", "--seed", str(2**64), "--steps", "1")
    assert proc.returncode == 2 and "seed 18446744073709551616 is out of range" in proc.stderr


@pytest.mark.parametrize(
    "option, value",
    [
        ("--battery", "inf"),
        ("--battery", "1e308"),
        ("--battery", "nan"),
        ("--battery", "-5"),
        ("--battery", "0"),
        ("--command-latency-ms", "nan"),
        ("--command-latency-ms", "-1"),
    ],
)
def test_non_physical_run_options_are_refused(option, value):
    proc = cli("run", option, value, "--steps", "1", timeout=60)
    assert proc.returncode == 2
    assert f"argument {option}: {value} is out of range" in proc.stderr
    assert "Traceback" not in proc.stderr


def test_set_battery_refuses_what_the_robot_file_refuses():
    sim = Simulation("A")
    with pytest.raises(RobotConfigError, match="battery_v"):
        sim.set_battery(math.nan)


@pytest.mark.slow
@pytest.mark.parametrize("option", ["--arena", "--robot"])
def test_devices_pipes_and_folders_are_refused_before_reading(tmp_path, option):
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    for target in ["/dev/zero", str(fifo), str(tmp_path)]:
        proc = cli("run", option, target, "--steps", "1", timeout=30)  # a hang fails here
        assert proc.returncode == 2, proc.stderr
        assert "not a regular file" in proc.stderr and "Traceback" not in proc.stderr


def test_files_too_large_or_not_utf8_are_refused(tmp_path):
    big = tmp_path / "big.toml"
    with open(big, "wb") as f:
        f.truncate(5 * 1024 * 1024)
    with pytest.raises(ArenaError, match="larger than"):
        Arena.load(big)
    latin = tmp_path / "latin.toml"
    latin.write_bytes(b"name = '\xe9'\n")
    with pytest.raises(RobotConfigError, match="not UTF-8"):
        RobotSpec.load(latin)


def test_deeply_nested_toml_is_a_clean_error(tmp_path):
    deep = tmp_path / "deep.toml"
    deep.write_text("a = " + "[" * 1000 + "]" * 1000 + "\n")
    with pytest.raises(ArenaError, match="nested too deeply"):
        Arena.load(deep)
    with pytest.raises(RobotConfigError, match="nested too deeply"):
        RobotSpec.load(deep)


def test_built_in_arena_names_win_over_files_in_the_working_folder(tmp_path):
    (tmp_path / "A").write_text('name = "impostor"\n[enclosure]\nrectangle = [300, 300]\n')
    code = (
        "from nxtsim.arena.model import Arena; print(Arena.load('A').size, Arena.load('./A').size)"
    )
    proc = subprocess.run(
        [sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, timeout=60
    )
    assert proc.stdout.strip() == "(70.0, 70.0) (300.0, 300.0)", proc.stderr


@pytest.mark.slow
@pytest.mark.parametrize("command", [["arenas"], ["controllers"], ["run", "--steps", "3"]])
def test_a_closed_output_pipe_ends_quietly(command, tmp_path):
    proc = subprocess.Popen(
        [sys.executable, "-m", "nxtsim", *command],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        cwd=tmp_path,
    )
    proc.stdout.close()  # like `| head -0`: the reader is gone before the first line
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=120) == 141
    assert "Traceback" not in err and "BrokenPipe" not in err, err


def test_built_in_controller_names_win_over_files_in_the_working_folder(tmp_path):
    (tmp_path / "wander-1").write_text("raise SystemExit('this file ran')\n")
    proc = subprocess.run(
        [sys.executable, "-m", "nxtsim", "run", "wander-1", "--steps", "2", "--no-plots",
         "--out", str(tmp_path / "r")],
        cwd=tmp_path, capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert proc.returncode == 0 and "this file ran" not in proc.stderr, proc.stderr
