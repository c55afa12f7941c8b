"""The files a run writes as it ends: summary.json, timing.json, the Octave log and the plots."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from nxtsim.runner.outfiles import write_atomic

__all__ = ["RunResult", "write_run_files"]


@dataclass
class RunResult:
    """What a run produced: the summary dict and where its files went."""

    summary: dict[str, Any]
    out: Path | None
    steps_per_s: float
    status: str
    message: str | None = None
    learner: Any = field(default=None, repr=False)
    files: list[str] = field(default_factory=list)  # the files of the run folder written


def write_run_files(run, summary: dict, learner, timing: dict, arena, plots: bool) -> list[str]:
    """Write the finished ``run``'s files into its folder (``run.out``); returns the names of
    the files the folder now holds. ``timing`` goes to timing.json (its ``link`` only from a real
    brick), ``arena`` is the simulated one the trajectory is drawn over (None on a real brick)."""
    out = run.out
    files = ["steps.csv", "summary.json"]
    write_atomic(out / "summary.json", json.dumps(summary, indent=1) + "\n")
    timing = {k: v for k, v in timing.items() if not (k == "link" and v is None)}
    write_atomic(out / "timing.json", json.dumps(timing, indent=1) + "\n", durable=False)
    if run.learning:
        from nxtsim.runner.octave_log import write_run_log

        files.append(write_run_log(out, run.cls, learner, run.opts, run.n_steps).name)
    if plots:
        from nxtsim.runner.plot_worker import draw_plots

        drawn = draw_plots(out, summary, arena, run.learning, run.plot_worker)
        files += [p.name for p in drawn]
    return files
