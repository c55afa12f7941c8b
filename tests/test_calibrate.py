"""Calibration recovers the motor figures of a robot from its runs' logs."""

import pytest
from helpers import cli

from nxtsim.analysis.calibrate import calibrate
from nxtsim.errors import ModelError
from nxtsim.runner.run import RunOptions, run_task
from nxtsim.tasks.registry import load_task

ROBOT = {"motor_speed_per_volt_dps": 85.0, "motor_gain_right": 0.98}


@pytest.fixture(scope="module")
def logs(tmp_path_factory):
    base = tmp_path_factory.mktemp("cal")
    out = []
    for task in ("wander-1", "wander-2"):
        r = run_task(
            RunOptions(
                controller=task, steps=1500, seed=4, out=str(base / task), robot=dict(ROBOT)
            ),
            plots=False,
        )
        out.append((r.out / "steps.csv", load_task(task)))
    return out


def test_one_power_level_recovers_speed_and_drift(logs):
    cal = calibrate(logs[:1])
    fields = cal.robot_fields()
    assert fields["motor_speed_per_volt_dps"] == pytest.approx(85.0, rel=0.01)
    assert fields["motor_gain_right"] == pytest.approx(0.98, abs=0.004)
    assert not cal.left.deadband_fitted and cal.left.power_levels == [80]
    assert cal.drift_cm_per_m() < -5  # a 2 % weaker right motor: clearly right


def test_two_power_levels_fit_the_deadband_too(logs):
    cal = calibrate(logs)
    fields = cal.robot_fields()
    assert cal.left.power_levels == [50, 80]
    assert fields["motor_speed_per_volt_dps"] == pytest.approx(85.0, rel=0.02)
    assert fields["motor_deadband_v"] == pytest.approx(0.8, abs=0.08)
    assert fields["motor_gain_right"] == pytest.approx(0.98, abs=0.01)


def test_cli_writes_a_robot_file_run_accepts(logs, tmp_path):
    runs = [str(p.parent) for p, _ in logs]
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
    bad = tmp_path / "steps.csv"
    bad.write_text("step,time_ms,s,a\n1,250,s1,a4\n")
    with pytest.raises(ModelError, match=r"missing column\(s\) battery_mv, enc_left, enc_right"):
        calibrate([(bad, load_task("wander-1"))])
    short = run_task(
        RunOptions(controller="wander-1", steps=10, out=str(tmp_path / "s")), plots=False
    )
    with pytest.raises(ModelError, match="steady steps"):
        calibrate([(short.out / "steps.csv", load_task("wander-1"))])
    demo = load_task("bumper_demo")
    with pytest.raises(ModelError, match="declares no WHEEL_POWERS"):
        calibrate([(short.out / "steps.csv", demo)])
