"""Resuming a simulated run: a refused resume changes nothing, a torn last row is repaired, run.json
is checked field by field, a finished run says so, and ``--steps`` extends it."""

from __future__ import annotations

import json
import subprocess
import sys
import time

import pytest
from helpers import cli

from nxtsim.errors import RunError
from nxtsim.runner.loop import StopRun
from nxtsim.runner.resume import RunAlreadyComplete
from nxtsim.runner.run import RunOptions, run_controller

STEPS = 300


def snapshot(folder) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


def stop_at(step):
    def hook(info):
        if info["step"] == step:
            raise StopRun("test")

    return hook


@pytest.fixture(scope="module")
def whole(tmp_path_factory):
    """An uninterrupted run, the reference every resumed one must equal byte for byte."""
    out = tmp_path_factory.mktemp("whole") / "run"
    run_controller(RunOptions(steps=STEPS, out=str(out), checkpoint_every=100), plots=False)
    return out


def interrupted(tmp_path, at=200):
    out = tmp_path / "part"
    opts = RunOptions(steps=STEPS, out=str(out), checkpoint_every=100)
    assert run_controller(opts, plots=False, on_step=stop_at(at)).status == "interrupted"
    return out


def assert_same_as(out, whole):
    for name in ("steps.csv", "summary.json"):
        assert (out / name).read_bytes() == (whole / name).read_bytes(), name


@pytest.mark.slow
def test_a_refused_resume_leaves_every_file_as_it_was(tmp_path, whole):
    out = interrupted(tmp_path)
    good = (out / "run.json").read_text()
    changed = json.loads(good)
    changed["epsilon"] = 0.5  # the steps now replay differently
    (out / "run.json").write_text(json.dumps(changed))
    before = snapshot(out)
    with pytest.raises(RunError, match="replays differently.*left as it was"):
        run_controller(resume=out, plots=False)
    assert snapshot(out) == before
    proc = cli("run", "--resume", str(out), "--no-plots", timeout=120)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr, proc.stderr
    assert snapshot(out) == before
    (out / "run.json").write_text(good)  # put it back: the log was kept, the resume completes
    assert run_controller(resume=out, plots=False).status == "complete"
    assert_same_as(out, whole)


def test_a_torn_last_row_is_repaired(tmp_path, whole):
    out = interrupted(tmp_path)
    with open(out / "steps.csv", "a", encoding="utf-8") as f:
        f.write("201,50250,s1,a4,s1,1,explo")  # the disk filled up in the middle of a row
    assert run_controller(resume=out, plots=False).status == "complete"
    assert_same_as(out, whole)


@pytest.mark.slow
@pytest.mark.parametrize(
    "content, shown",
    [
        ("[1, 2]", "JSON object"),
        ('"wander-1"', "JSON object"),
        ({"fp": "x"}, "fp must be a positive integer, got 'x'"),
        ({"seed": None}, "seed must be an integer, got None"),
        ({"start": [1]}, "start must be three finite numbers"),
        ({"controller": 7}, "controller must be a text"),
        ({"robot": [1]}, "robot must be a table"),
        ({"steps": 100}, "steps.csv holds 200 steps but run.json says the run has 100"),
        ({"steps": "many"}, "steps must be a positive integer"),
    ],
)
def test_run_json_is_checked_and_a_bad_one_changes_nothing(tmp_path, content, shown):
    out = interrupted(tmp_path)
    if isinstance(content, dict):
        d = json.loads((out / "run.json").read_text())
        d.update(content)
        content = json.dumps(d)
    (out / "run.json").write_text(content)
    before = snapshot(out)
    with pytest.raises(RunError) as info:
        run_controller(resume=out, plots=False)
    assert shown in str(info.value) and "\n" not in str(info.value), info.value
    proc = cli("run", "--resume", str(out), "--no-plots", timeout=120)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr, proc.stderr
    assert shown in proc.stderr
    assert snapshot(out) == before


def test_a_gap_in_the_log_is_refused(tmp_path):
    out = interrupted(tmp_path)
    lines = (out / "steps.csv").read_text().splitlines(keepends=True)
    (out / "steps.csv").write_text("".join(lines[:11] + lines[21:]))  # rows 11-20 gone
    before = snapshot(out)
    with pytest.raises(RunError, match="line 12 should be step 11"):
        run_controller(resume=out, plots=False)
    assert snapshot(out) == before


@pytest.mark.slow
def test_a_finished_run_says_so_and_steps_extends_it(tmp_path, whole):
    out = tmp_path / "done"
    run_controller(RunOptions(steps=200, out=str(out), checkpoint_every=100), plots=False)
    before = snapshot(out)
    with pytest.raises(RunAlreadyComplete, match="complete: 200 of 200 steps"):
        run_controller(resume=out, plots=False)
    proc = cli("run", "--resume", str(out), "--no-plots", timeout=120)
    assert proc.returncode == 0 and "is complete: 200 of 200 steps" in proc.stdout, proc
    assert "steps/s" not in proc.stdout  # nothing was simulated again
    with pytest.raises(RunError, match="holds 200 steps but --steps asks for 150"):
        run_controller(resume=out, steps=150, plots=False)
    assert snapshot(out) == before
    proc = cli("run", "--resume", str(out), "--steps", str(STEPS), "--no-plots", timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert json.loads((out / "run.json").read_text())["steps"] == STEPS
    assert_same_as(out, whole)  # extended to 300 steps: the 300-step run, byte for byte


def test_two_runs_in_one_folder_at_once_are_refused(tmp_path):
    out = tmp_path / "busy"
    cmd = [sys.executable, "-m", "nxtsim", "run", "--steps", "20000", "--out", str(out),
           "--no-plots"]  # fmt: skip
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.time() + 60
        while not (out / "steps.csv").exists():
            assert time.time() < deadline and proc.poll() is None
            time.sleep(0.05)
        before = (out / "run.json").read_bytes()
        with pytest.raises(RunError, match="another nxtsim is running in this folder"):
            run_controller(resume=out, plots=False)
        assert (out / "run.json").read_bytes() == before
    finally:
        proc.kill()
        proc.communicate(timeout=30)


def test_no_temporary_file_is_left_and_another_writers_is_not_touched(tmp_path):
    """Checkpoints and summaries are written through temporary files of unique names: a file
    called checkpoint.json.tmp (another writer's, in the old scheme) is neither used nor removed.
    It appears once the run has started: a run refuses a folder that holds files already."""
    out = tmp_path / "r"

    def another_writer(info: dict) -> None:
        if info["step"] == 1:
            (out / "checkpoint.json.tmp").write_text("someone else's")

    run_controller(RunOptions(steps=120, out=str(out), checkpoint_every=50), plots=False,
             on_step=another_writer)  # fmt: skip
    assert (out / "checkpoint.json.tmp").read_text() == "someone else's"
    assert sorted(p.name for p in out.iterdir() if p.name.endswith(".tmp")) == [
        "checkpoint.json.tmp"
    ]
    assert json.loads((out / "checkpoint.json").read_text())["step"] == 120
    assert all(p.stat().st_size > 0 for p in out.iterdir())


def test_stopping_a_resume_while_it_replays_the_log_changes_nothing(tmp_path, whole):
    out = interrupted(tmp_path)
    before = snapshot(out)
    result = run_controller(resume=out, plots=False, on_step=stop_at(50))  # the log holds 200
    assert result.status == "interrupted" and result.summary["task"] == "wander-1"
    assert snapshot(out) == before
    assert run_controller(resume=out, plots=False).status == "complete"
    assert_same_as(out, whole)
