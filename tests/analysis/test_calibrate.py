"""Calibration recovers the motor figures of a robot from its runs' logs."""

import pytest
from helpers import cli

from nxtsim.analysis.motor_fit import fit_motors
from nxtsim.analysis.real_log import read_run
from nxtsim.errors import ModelError
from nxtsim.robot.spec import RobotSpec
from nxtsim.runner.run import RunOptions, run_controller

ROBOT = {"motor_speed_per_volt_dps": 85.0, "motor_gain_right": 0.98}


@pytest.fixture(scope="module")
def logs(tmp_path_factory):
    base = tmp_path_factory.mktemp("cal")
    out = []
    for task in ("wander-1", "wander-2"):
        r = run_controller(
            RunOptions(
                controller=task, steps=1500, seed=4, out=str(base / task), robot=dict(ROBOT)
            ),
            plots=False,
        )
        out.append(r.out)
    return out


def calibrate(folders):
    """The motor fit of ``nxtsim calibrate`` on the runs in ``folders``."""
    return fit_motors([read_run(f) for f in folders], RobotSpec())


def test_one_power_level_recovers_speed_and_drift(logs):
    cal = calibrate(logs[:1])
    fields = cal.robot_fields(RobotSpec())
    assert fields["motor_speed_per_volt_dps"] == pytest.approx(85.0, rel=0.01)
    assert fields["motor_gain_right"] == pytest.approx(0.98, abs=0.004)
    assert not cal.pinned["motor_deadband_v"] and "motor_deadband_v" not in fields  # one level
    assert cal.drift_cm_per_m() < -5  # a 2 % weaker right motor: clearly right


def test_two_power_levels_fit_the_deadband_too(logs):
    cal = calibrate(logs)
    fields = cal.robot_fields(RobotSpec())
    assert cal.pinned["motor_deadband_v"]  # wander-1 drives at 80, wander-2 at 50
    assert fields["motor_speed_per_volt_dps"] == pytest.approx(85.0, rel=0.02)
    assert fields["motor_deadband_v"] == pytest.approx(0.8, abs=0.08)
    assert fields["motor_gain_right"] == pytest.approx(0.98, abs=0.01)


@pytest.mark.slow
def test_cli_writes_a_robot_file_run_accepts(logs, tmp_path):
    runs = [str(p) for p in logs]
    robot = tmp_path / "robot.toml"
    proc = cli("calibrate", *runs, "--out", str(robot), "--motors-only", timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert "motor_gain_right" in robot.read_text()
    proc = cli(
        "run",
        "--steps",
        "20",
        "--robot",
        str(robot),
        "--out",
        str(tmp_path / "r"),
        "--no-plots",
        timeout=120,
    )
    assert proc.returncode == 0, proc.stderr


def test_logs_that_cannot_calibrate_say_why(tmp_path):
    short = run_controller(
        RunOptions(controller="wander-1", steps=10, out=str(tmp_path / "s")), plots=False
    )
    with pytest.raises(ModelError, match="calibration needs at least"):
        calibrate([short.out])
    (short.out / "steps.csv").write_text("step,time_ms,s,a\n1,250,s1,a4\n")
    with pytest.raises(ModelError, match=r"battery_mv, enc_left, enc_right"):
        calibrate([short.out])
    demo = run_controller(
        RunOptions(controller="bumper_demo", steps=10, out=str(tmp_path / "d")), plots=False
    )
    with pytest.raises(ModelError, match="declares no WHEEL_POWERS"):
        calibrate([demo.out])
