"""The plots drawn by the worker process are the plots drawn in the run's own process, and a
worker that cannot draw leaves the run to draw them itself."""

from __future__ import annotations

import subprocess
import sys

import pytest

from nxtsim.runner import plot_worker
from nxtsim.runner.run import RunOptions, run_controller

pytestmark = pytest.mark.skipif(plot_worker._cores() < 2, reason="the worker needs two cores")


def _run(tmp_path, name, plots):
    out = tmp_path / name
    run_controller(RunOptions(steps=120, seed=4, out=str(out)), plots=plots)
    return {p: (out / p).read_bytes() for p in ("learning.png", "trajectory.png")}


@pytest.mark.slow
def test_the_worker_draws_the_same_pictures_as_the_run(tmp_path, monkeypatch):
    drawn_by = []
    original = plot_worker.PlotWorker.draw

    def spy(self, *args):
        result = original(self, *args)
        drawn_by.append(result is not None)
        return result

    monkeypatch.setattr(plot_worker.PlotWorker, "draw", spy)
    by_worker = _run(tmp_path, "worker", "worker")
    assert drawn_by == [True]  # the worker drew them, not the fallback
    assert by_worker == _run(tmp_path, "here", True)


@pytest.mark.slow
def test_a_worker_that_dies_leaves_the_drawing_to_the_run(tmp_path, monkeypatch):
    def dying(self):
        self.proc = subprocess.Popen([sys.executable, "-c", "import sys; sys.exit(3)"],
                                     stdin=subprocess.PIPE, stdout=subprocess.PIPE)  # fmt: skip

    monkeypatch.setattr(plot_worker.PlotWorker, "__init__", dying)
    pictures = _run(tmp_path, "fallback", "worker")
    assert all(data.startswith(b"\x89PNG") for data in pictures.values())


def test_a_run_that_fails_ends_its_worker(tmp_path, monkeypatch):
    started = []
    original = plot_worker.PlotWorker.__init__

    def remember(self):
        original(self)
        started.append(self.proc)

    monkeypatch.setattr(plot_worker.PlotWorker, "__init__", remember)

    def fail(info):
        raise RuntimeError("a hook that fails at the first step")

    with pytest.raises(RuntimeError, match="hook that fails"):
        run_controller(RunOptions(steps=10, out=str(tmp_path / "x")), plots="worker", on_step=fail)
    assert len(started) == 1 and started[0].poll() is not None  # started, and ended
