"""Reading a run folder never runs its controller's code: replay and calibrate read the data."""

from __future__ import annotations

import json
import shutil

import pytest
from helpers import cli

from nxtsim.controller.recorded import RecordedController, controller_of_run
from nxtsim.runner.run import RunOptions, run_controller
from nxtsim.ui.replay import RunLog

MARKER = "ran.txt"


@pytest.fixture(scope="module")
def student_run(tmp_path_factory):
    """A run of a user's controller (a copy of wander-1 that leaves a file when imported)."""
    from nxtsim.controller.registry import builtin_controllers

    d = tmp_path_factory.mktemp("student")
    shipped = builtin_controllers()["wander-1"]
    code = shipped.read_text()
    src = d / "my_wander.py"
    src.write_text(
        "import pathlib\n"
        f"pathlib.Path(__file__).with_name({MARKER!r}).write_text('imported')\n"
        + code.replace("from __future__ import annotations\n", "")
    )
    out = d / "run"
    run_controller(
        RunOptions(controller=str(src), arena="A", steps=300, seed=1, out=str(out)), plots=False
    )
    (d / MARKER).unlink()  # the run itself imported it, as it must
    return src, out


@pytest.mark.slow
def test_replay_reads_names_and_policy_without_importing_the_controller(student_run, tmp_path):
    src, out = student_run
    log = RunLog.load(out)
    assert not (src.parent / MARKER).exists()
    assert isinstance(log.controller_cls, RecordedController)
    assert log.controller_cls.ACTION_NAMES == ("stop", "left-turn", "right-turn", "move forward")
    assert log.controller_cls.EXPECTED_POLICY[0] == frozenset({4})
    proc = cli("replay", str(out), "--record", str(tmp_path / "r.png"), "--no-window")
    assert proc.returncode == 0, proc.stderr
    assert not (src.parent / MARKER).exists()


@pytest.mark.slow
def test_calibrate_reads_the_wheel_powers_from_the_summary(student_run, tmp_path):
    src, out = student_run
    summary = json.loads((out / "summary.json").read_text())
    assert summary["wheel_powers"]["4"] == [80, 80]  # wander-1's move forward at speed 80
    proc = cli("calibrate", str(out))
    assert proc.returncode == 0, proc.stderr
    assert "motor_speed_per_volt_dps" in proc.stdout
    assert not (src.parent / MARKER).exists()


def test_shipped_controllers_are_still_loaded_by_name(student_run, tmp_path):
    from nxtsim.controller.registry import load_controller

    assert controller_of_run({"controller": "wander-2"}) is load_controller("wander-2")
    _, out = student_run
    moved = tmp_path / "moved"
    shutil.copytree(out, moved)
    summary = json.loads((moved / "summary.json").read_text())
    del summary["wheel_powers"]
    (moved / "summary.json").write_text(json.dumps(summary))
    proc = cli("calibrate", str(moved))
    assert proc.returncode == 2 and "declares no WHEEL_POWERS" in proc.stderr


def test_resume_says_which_controller_file_it_executes(student_run, tmp_path):
    src, out = student_run
    moved = tmp_path / "again"
    shutil.copytree(out, moved)
    proc = cli("run", "--resume", str(moved), "--no-plots")
    assert f"executing the controller file {src.resolve()}" in proc.stderr
    proc = cli("run", "--resume", str(tmp_path / "missing"))
    assert "executing" not in proc.stderr and proc.returncode == 2


def test_solve_labels_the_states_and_actions_of_a_user_controller(student_run, tmp_path):
    _, out = student_run
    model = tmp_path / "m.npz"
    proc = cli("model", str(out / "steps.csv"), "--n-states", "4", "--n-actions", "4",
               "--out", str(model))  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    proc = cli("solve", str(model))
    assert proc.returncode == 0, proc.stderr
    assert "s1 (no bumper pressed)" in proc.stdout and "(move forward)" in proc.stdout


def test_solve_says_what_bare_labels_mean_when_no_names_are_known(tmp_path):
    from nxtsim.analysis.examples import random_model

    path = random_model(3, 2).save(tmp_path / "r.npz")
    proc = cli("solve", str(path))
    assert "s1..s3 are the model's states and a1..a2 its actions" in proc.stdout


def test_replay_refuses_odd_run_files_without_hanging(student_run, tmp_path):
    import os

    from nxtsim.errors import RunError

    _, out = student_run
    odd = tmp_path / "odd"
    shutil.copytree(out, odd)
    (odd / "summary.json").unlink()
    os.mkfifo(odd / "summary.json")
    with pytest.raises(RunError, match="not a regular file"):
        RunLog.load(odd)
    (odd / "summary.json").unlink()
    (odd / "summary.json").write_text("[1, 2]")
    with pytest.raises(RunError, match="expected a JSON object"):
        RunLog.load(odd)
