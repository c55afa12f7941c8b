"""One physics, whichever way Chipmunk is called: the same seed gives the same steps.csv on both
paths (:mod:`nxtsim.sim.stepper`) and for any run length; a failed self-test falls back with one
warning; a run records its path and versions, and a resume that replays differently names what
changed."""

from __future__ import annotations

import csv
import io
import json
import os
import subprocess
import sys
import warnings

import pymunk
import pytest

from nxtsim.sim import stepper
from nxtsim.sim.provenance import physics_record


def _run(tmp_path, name: str, *args: str, env: dict | None = None) -> subprocess.CompletedProcess:
    out = tmp_path / name
    return subprocess.run(
        [sys.executable, "-m", "nxtsim", "run", *args, "--no-plots", "--out", str(out)],
        capture_output=True, text=True, timeout=300, env={**os.environ, **(env or {})},
    )  # fmt: skip


@pytest.mark.slow
@pytest.mark.parametrize("task", ["wander-1", "wander-2"])
def test_both_physics_paths_give_the_same_steps_csv(tmp_path, task):
    runs = {}
    for path in stepper.PATHS:
        done = _run(tmp_path, path, task, "--steps", "400", "--seed", "3",
                    env={"NXTSIM_PHYSICS": path})  # fmt: skip
        assert done.returncode == 0, done.stderr
        summary = json.loads((tmp_path / path / "summary.json").read_text())
        assert summary["physics"]["path"] == path
        runs[path] = (tmp_path / path / "steps.csv").read_bytes()
    assert runs["cffi"] == runs["pymunk"]
    rows = list(csv.DictReader(io.StringIO(runs["cffi"].decode())))
    assert len(rows) == 400
    assert any(r["sensor_S2"] == "1" or r["sensor_S3"] == "1" for r in rows)  # walls were hit


@pytest.mark.slow
def test_a_shorter_run_is_the_start_of_a_longer_one(tmp_path):
    for steps in ("150", "300"):
        done = _run(tmp_path, steps, "wander-3", "--steps", steps, "--seed", "5")
        assert done.returncode == 0, done.stderr
    short = (tmp_path / "150" / "steps.csv").read_bytes()
    long = (tmp_path / "300" / "steps.csv").read_bytes()
    assert long.startswith(short) and len(long) > len(short)


def test_the_cffi_path_passes_its_self_test_here():
    assert stepper._cffi_agrees()


def test_a_failed_self_test_falls_back_with_one_warning(monkeypatch):
    monkeypatch.setattr(stepper, "_chosen", None)
    monkeypatch.delenv("NXTSIM_PHYSICS", raising=False)

    def drifting_tick(self, speed, spin, substeps, substep_s):  # a C path that drifts
        stepper.PublicStepper.tick(self, speed * (1 + 1e-12), spin, substeps, substep_s)

    monkeypatch.setattr(stepper.CffiStepper, "tick", drifting_tick)
    with pytest.warns(RuntimeWarning, match="self-test"):
        assert stepper.physics_path() == "pymunk"
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert stepper.physics_path() == "pymunk"  # settled: no second warning
    world_stepper = stepper.make_stepper(*stepper._probe_system())
    assert type(world_stepper) is stepper.PublicStepper


def test_a_run_records_its_path_and_versions(tmp_path):
    done = _run(tmp_path, "run", "--steps", "20")
    assert done.returncode == 0, done.stderr
    for name in ("run.json", "summary.json", "timing.json"):
        physics = json.loads((tmp_path / "run" / name).read_text())["physics"]
        assert physics["pymunk"] == pymunk.version
        assert physics["chipmunk"] == pymunk.chipmunk_version
        assert physics["path"] in stepper.PATHS
        assert set(physics) == {"path", "pymunk", "chipmunk", "numpy", "numba"}
    assert "numba" not in physics_record()["path"]


@pytest.mark.slow
def test_a_resume_that_replays_differently_names_the_changed_versions(tmp_path):
    done = _run(tmp_path, "run", "--steps", "30")
    assert done.returncode == 0, done.stderr
    folder = tmp_path / "run"
    run_json = json.loads((folder / "run.json").read_text())
    run_json["physics"]["pymunk"] = "7.0.0"  # as if the run began on another pymunk
    run_json["steps"] = 60
    (folder / "run.json").write_text(json.dumps(run_json))
    rows = (folder / "steps.csv").read_text().splitlines()
    cells = rows[5].split(",")
    cells[-1] = f"{float(cells[-1]) + 0.01:.2f}"  # what another Chipmunk would have logged
    rows[5] = ",".join(cells)
    (folder / "steps.csv").write_text("\n".join(rows) + "\n")
    (folder / "summary.json").unlink()
    resumed = subprocess.run(
        [sys.executable, "-m", "nxtsim", "run", "--resume", str(folder), "--no-plots"],
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert resumed.returncode != 0
    assert f"pymunk 7.0.0 -> {pymunk.version}" in resumed.stderr, resumed.stderr
    assert "Traceback" not in resumed.stderr


def test_waits_shorter_than_a_substep_keep_the_bumpers_pressed():
    """Pressed against a wall and polled every few ms (as the emulated brick does): a tick with
    no substep moves nothing, so it leaves the contacts, and the bumpers, as they were.

    Which buttons a square push presses depends on where Chipmunk puts the contact points of a
    flat bar on a flat wall: both on pymunk 7.4 (Munk2D 2.4.1), the left one only on 7.3 (2.0.1);
    this test asserts only that the reading holds."""
    import nxtsim
    from nxtsim import OUT_BC, S2, S3
    from nxtsim.arena.model import Arena

    sim = nxtsim.Simulation(arena=Arena.box(300, 300), seed=0)
    sim.place_robot(150, 260, 90.0)
    b = sim.brick
    b.on_fwd(OUT_BC, 80)
    b.wait(2000)
    before = (b.sensor(S3), b.sensor(S2))
    assert any(before)  # against the wall
    for k in range(300):
        b.wait(1 + k % 4)
        assert (b.sensor(S3), b.sensor(S2)) == before, k
