"""What a user feels: whole processes, timed against the minimal pymunk script in the same call.

Each round runs, one after the other, the minimal script (:mod:`minimal_wander`, 2000 wander
steps and a CSV row each), ``nxtsim run --no-plots``, ``nxtsim run`` (with its two plots) and
``nxtsim --help``, each as a fresh ``python`` process in a fresh output folder. Alternating them
shares the machine's load between them; the median of the rounds is reported, and the ratios are
taken to the minimal script's median (docs/design.md, "Rules": within 2x without plots, 4x with
them; ``--help`` under 0.3 s).
"""

from __future__ import annotations

import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

__all__ = ["startup_times"]

MINIMAL = Path(__file__).with_name("minimal_wander.py")


def _timed(argv: list[str]) -> float:
    # as a user's machine runs it: Python's compiled modules cached (the first round writes them)
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    t0 = time.perf_counter()
    done = subprocess.run(argv, capture_output=True, text=True, env=env)
    wall = time.perf_counter() - t0
    if done.returncode != 0:
        raise RuntimeError(f"{' '.join(argv)} failed: {done.stderr.strip()[-400:]}")
    return wall


def startup_times(rounds: int = 5) -> dict[str, float]:
    """Median whole-process seconds of the minimal script, ``nxtsim run --no-plots``,
    ``nxtsim run`` and ``nxtsim --help`` over ``rounds`` alternated rounds, and the ratios."""
    py = sys.executable
    samples: dict[str, list[float]] = {"minimal_script_s": [], "default_run_s": [],
                                       "default_run_plots_s": [], "startup_s": []}  # fmt: skip
    with tempfile.TemporaryDirectory(prefix="nxtsim-startup-") as tmp:
        for k in range(rounds + 1):  # the first round warms the disk cache and is not counted
            times = {
                "minimal_script_s": _timed([py, str(MINIMAL), f"{tmp}/minimal-{k}.csv"]),
                "default_run_s": _timed(
                    [py, "-m", "nxtsim", "run", "--no-plots", "--out", f"{tmp}/run-{k}"]
                ),  # fmt: skip
                "default_run_plots_s": _timed(
                    [py, "-m", "nxtsim", "run", "--out", f"{tmp}/plots-{k}"]
                ),  # fmt: skip
                "startup_s": _timed([py, "-m", "nxtsim", "--help"]),
            }
            if k:
                for key, value in times.items():
                    samples[key].append(value)
    out = {key: statistics.median(values) for key, values in samples.items()}
    minimal = out["minimal_script_s"]
    out["default_run_over_minimal"] = out["default_run_s"] / minimal
    out["default_run_plots_over_minimal"] = out["default_run_plots_s"] / minimal
    return out
