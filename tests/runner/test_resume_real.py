"""Resuming a run on a real brick (the emulated brick over a real pseudo-terminal): every logged
row is kept and learned from, and checkpoint.json is checked against the task and the log."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time

import pytest

import nxtsim
from nxtsim.errors import RunError
from nxtsim.link.emulator import EmulatedNxt, EmulatorServer
from nxtsim.runner.loop import StopRun
from nxtsim.runner.run import RunOptions, run_controller

SCALE = 20.0  # the emulated brick runs 20 x real time, the run paces to match


@pytest.fixture
def device():
    """The pty device of an emulated brick on a Simulation of arena A."""
    sim = nxtsim.Simulation(arena="A", seed=0)
    nxt = EmulatedNxt(sim, time_scale=SCALE)
    server = EmulatorServer(nxt, pty=True).start()
    yield server.device
    server.stop()
    assert server.error is None, server.error


def rows(out) -> list[str]:
    return (out / "steps.csv").read_text().splitlines()[1:]


def snapshot(folder) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


@pytest.mark.slow
@pytest.mark.parametrize("checkpoint_every", [1000, 50])
def test_sigkill_keeps_every_logged_row_and_learns_from_it(device, tmp_path, checkpoint_every):
    """Killed before its first checkpoint (1000) or after some (50): the resumed run keeps every
    row the robot logged, continues after the last, and its learner has learned from all."""
    out = tmp_path / "real"
    cmd = [sys.executable, "-m", "nxtsim", "run", "wander-1", "--steps", "400", "--out", str(out),
           "--brick", f"serial:{device}", "--time-scale", str(SCALE), "--no-plots",
           "--checkpoint-every", str(checkpoint_every)]  # fmt: skip
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    ck = out / "checkpoint.json"

    def checkpointed() -> int:
        return json.loads(ck.read_text())["step"] if ck.exists() else 0

    deadline = time.time() + 120
    # kill once more than 100 rows are on disk, some past the checkpoint (a real brick's log is
    # flushed every row, the checkpoint written every 50 steps)
    while not (out / "steps.csv").exists() or not (100 < len(rows(out)) > checkpointed()):
        assert time.time() < deadline and proc.poll() is None, proc.stderr and proc.stderr.read()
        time.sleep(0.01)
    proc.send_signal(signal.SIGKILL)
    proc.communicate(timeout=30)
    data = (out / "steps.csv").read_text()
    logged = data[: data.rfind("\n") + 1].splitlines()[1:]  # a torn last row is not logged
    ck_step = checkpointed()
    assert ck_step <= len(logged)
    if checkpoint_every > 400:
        assert ck_step == 0  # no checkpoint: every logged row is past it
    result = run_controller(resume=out, plots=False)
    assert result.status == "complete" and result.summary["steps"] == 400
    now = rows(out)
    assert now[: len(logged)] == logged  # every row the robot logged is kept as it was
    assert [int(r.split(",")[0]) for r in now] == list(range(1, 401))
    assert sum(map(sum, result.summary["exploration"])) == 400  # learned from every step
    assert result.learner.step == 400


@pytest.fixture
def real_run(device, tmp_path):
    """A real-brick wander-2 run stopped at step 60 (its checkpoint there), 120 planned."""
    out = tmp_path / "real"

    def stop(info):
        if info["step"] == 60:
            raise StopRun("test")

    opts = RunOptions(controller="wander-2", steps=120, out=str(out), checkpoint_every=50,
                      brick=f"serial:{device}", time_scale=SCALE)  # fmt: skip
    assert run_controller(opts, plots=False, on_step=stop).status == "interrupted"
    return out


def _wander3_learner(tmp_path) -> dict:
    w3 = tmp_path / "w3"
    run_controller(RunOptions(controller="wander-3", steps=5, out=str(w3)), plots=False)
    return json.loads((w3 / "checkpoint.json").read_text())["learner"]


@pytest.mark.slow
def test_a_checkpoint_that_does_not_fit_the_run_is_refused(real_run, tmp_path):
    ck_path = real_run / "checkpoint.json"
    good = json.loads(ck_path.read_text())
    w3 = _wander3_learner(tmp_path)
    cases = [
        ({**good, "learner": w3}, "learner is 16 x 9, but wander-2 has 5 states x 4 actions"),
        ({**good, "learner": None}, "holds no learner (None)"),
        ({**good, "learner": {}}, "holds no learner ({})"),
        ({**good, "step": 9999}, "at step 9999, but steps.csv holds only 60 steps"),
        ({**good, "step": "60"}, "'step' must be a whole number"),
        ([1, 2], "'step' must be a whole number"),
    ]
    for content, shown in cases:
        ck_path.write_text(json.dumps(content))
        before = snapshot(real_run)
        with pytest.raises(RunError) as info:
            run_controller(resume=real_run, plots=False)
        assert shown in str(info.value), (shown, info.value)
        assert snapshot(real_run) == before
    ck_path.write_text(json.dumps({**good, "step": 0}))  # every row to be learned from
    lines = (real_run / "steps.csv").read_text().splitlines(keepends=True)
    broken = lines[55].replace(",s", ",s9", 1)  # step 55's state: s9..., wander-2 has 5
    (real_run / "steps.csv").write_text("".join(lines[:55] + [broken] + lines[56:]))
    before = snapshot(real_run)
    with pytest.raises(RunError, match="step 55: cannot learn from this row"):
        run_controller(resume=real_run, plots=False)
    assert snapshot(real_run) == before
    (real_run / "steps.csv").write_text("".join(lines))
    ck_path.write_text(json.dumps(good))
    (real_run / "steps.csv").write_text("".join(lines[:11]))  # shortened to 10 steps
    before = snapshot(real_run)
    with pytest.raises(RunError, match="at step 60, but steps.csv holds only 10 steps"):
        run_controller(resume=real_run, plots=False)
    assert snapshot(real_run) == before


@pytest.mark.slow
def test_a_resumed_real_run_continues_from_its_checkpoint(real_run):
    before = rows(real_run)
    result = run_controller(resume=real_run, plots=False)
    assert result.status == "complete" and rows(real_run)[:60] == before
    assert [int(r.split(",")[0]) for r in rows(real_run)] == list(range(1, 121))
    assert result.learner.step == 120


@pytest.mark.slow
def test_a_serial_run_lists_no_trajectory_it_cannot_draw(device, tmp_path):
    from helpers import cli

    out = tmp_path / "serial"
    proc = cli("run", "--steps", "40", "--out", str(out), "--brick", f"serial:{device}",
               "--time-scale", str(SCALE), timeout=120)  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert f"files: {out}/ (steps.csv, summary.json, wander1.log, learning.png)" in proc.stdout
    assert sorted(p.name for p in out.glob("*.png")) == ["learning.png"]
