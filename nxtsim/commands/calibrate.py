"""``nxtsim calibrate``: fit the robot model's motors to runs' logs (simulated or real)."""

from __future__ import annotations

import argparse
from pathlib import Path

NAME = "calibrate"
HELP = "fit the motor model (speed per volt, drift, deadband) to run logs; writes a robot file"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "runs",
        nargs="+",
        metavar="RUN_DIR",
        help="run folders (their steps.csv and summary.json; an interrupted run's steps.csv will do); several power levels "
        "(e.g. a wander-1 and a wander-2 run) also fit the deadband",
    )
    p.add_argument("--out", help="robot file to write (default: print it)")


def _run_summary(folder: Path) -> dict:
    """The run's summary.json; for an interrupted run (steps.csv but no summary.json) its
    run.json, saying so on stderr. ModelError names the folder otherwise."""
    import json
    import sys

    from nxtsim.errors import ModelError
    from nxtsim.files import read_text_file

    path = folder / "summary.json"
    if not path.exists() and (folder / "steps.csv").is_file():
        print(
            f"{folder}: an interrupted run (steps.csv but no summary.json): calibrating from "
            "the steps it logged",
            file=sys.stderr,
        )
        path = folder / "run.json"
        if not path.exists():
            return {}
    try:
        summary = json.loads(read_text_file(path, "run summary", ModelError))
    except json.JSONDecodeError as exc:
        raise ModelError(
            f"{folder}: not a run folder with a readable {path.name} ({exc})"
        ) from None
    if not isinstance(summary, dict):
        raise ModelError(f"{path}: expected a JSON object")
    return summary


def run(args: argparse.Namespace) -> int:
    from nxtsim.analysis.calibrate import calibrate
    from nxtsim.tasks.recorded import task_of_run

    logs = []
    for d in args.runs:
        folder = Path(d)
        summary = _run_summary(folder)
        logs.append((folder / "steps.csv", task_of_run(summary)))  # the data only, no code
    cal = calibrate(logs)
    text = cal.to_toml()
    print(text, end="")
    print(
        f"# drift: {cal.drift_cm_per_m():+.1f} cm sideways per metre at power 80 "
        "(negative = to the right)"
    )
    if args.out:
        Path(args.out).write_text(text, encoding="utf-8")
        print(f"written to {args.out}; use it with nxtsim run --robot {args.out}")
    return 0
