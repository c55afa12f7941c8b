"""A run's two plots drawn by a second process that loads Matplotlib while the run learns.

Importing Matplotlib costs more than the 2000 steps of a default run (about half a second). On a
machine with two cores or more, ``nxtsim run`` starts this worker as the run begins, so that the
import overlaps the learning, and hands it the finished run to draw
(:func:`nxtsim.runner.plots.write_run_plots`, the same function either way). If the worker
cannot start, dies, or reports a failure, the run draws the plots itself: the same pictures, and
the same error where drawing them fails.

The worker reads one pickled job from its standard input and writes the names of the files it
wrote, as JSON, to its standard output; a closed input (the run ended early) ends it.
"""

from __future__ import annotations

import json
import os
import pickle
import subprocess
import sys
from pathlib import Path

__all__ = ["PlotWorker", "draw_plots"]

WAIT_S = 300.0  # the most the run waits for the worker's pictures


def _cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


class PlotWorker:
    """The worker process, or None of it where it would not pay (one core) or cannot start."""

    def __init__(self) -> None:
        self.proc: subprocess.Popen | None = None
        if _cores() < 2:
            return
        try:
            self.proc = subprocess.Popen(
                [sys.executable, "-m", "nxtsim.runner.plot_worker"],
                stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL,
            )  # fmt: skip
        except OSError:
            self.proc = None

    def draw(self, out: Path, summary: dict, arena, learning: bool) -> list[Path] | None:
        """The files the worker drew for the run in ``out``; None if it could not."""
        proc, self.proc = self.proc, None
        if proc is None:
            return None
        try:
            job = pickle.dumps((str(out), summary, arena, learning))
            written, _ = proc.communicate(job, timeout=WAIT_S)
            if proc.returncode != 0:
                return None
            return [Path(name) for name in json.loads(written)]
        except (OSError, ValueError, subprocess.TimeoutExpired, pickle.PicklingError):
            proc.kill()
            proc.wait()
            return None

    def close(self) -> None:
        """End the worker if it is still waiting (the run stopped before its plots)."""
        if self.proc is not None:
            self.proc.kill()
            self.proc.wait()
            self.proc = None


def draw_plots(out: Path, summary: dict, arena, learning: bool, worker: PlotWorker | None):
    """``learning.png`` and ``trajectory.png`` of the run in ``out``: by ``worker`` when it
    has one running, else here."""
    drawn = worker.draw(out, summary, arena, learning) if worker is not None else None
    if drawn is not None:
        return drawn
    from nxtsim.runner.plots import write_run_plots

    return write_run_plots(out, summary, arena, learning)


def main() -> int:
    """The worker: load Matplotlib, then draw the job that arrives on standard input."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot  # noqa: F401 - loaded now, while the run learns

    from nxtsim.runner.plots import write_run_plots

    data = sys.stdin.buffer.read()
    if not data:  # the run ended without plots
        return 0
    out, summary, arena, learning = pickle.loads(data)
    written = write_run_plots(Path(out), summary, arena, learning)
    sys.stdout.write(json.dumps([str(p) for p in written]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
