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
    run.json, saying so on stderr. Read through the safe run-folder reader (a link out of the
    folder is refused); ModelError names the folder otherwise."""
    import json
    import sys

    from nxtsim.errors import ModelError
    from nxtsim.files import read_run_folder_text, short_path

    shown = short_path(folder)
    name = "summary.json"
    text = read_run_folder_text(folder, name, "run summary", ModelError)
    if text is None:
        name = "run.json"
        text = read_run_folder_text(folder, name, "run options", ModelError)
        if text is None:
            raise ModelError(
                f"{shown}: not a run folder (no summary.json): give the folder a run wrote"
            )
        print(f"{shown}: an interrupted run (steps.csv but no summary.json): calibrating from "
              "the steps it logged", file=sys.stderr)  # fmt: skip
    try:
        summary = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ModelError(f"{shown}: not a run folder with a readable {name} ({exc})") from None
    if not isinstance(summary, dict):
        raise ModelError(f"{shown}/{name}: expected a JSON object")
    return summary


def run(args: argparse.Namespace) -> int:
    from nxtsim.analysis.calibrate import calibrate
    from nxtsim.atomic import check_output_file, write_atomic
    from nxtsim.errors import ModelError
    from nxtsim.files import run_folder_file, short_path
    from nxtsim.tasks.recorded import task_of_run

    if args.out:
        check_output_file(args.out, "--out")
    logs = []
    for d in args.runs:
        folder = Path(d)
        steps = run_folder_file(folder, "steps.csv", ModelError)  # a link out of it is refused
        if steps is None:
            raise ModelError(
                f"{short_path(folder)}: not a run folder (no steps.csv): give the folder a run "
                "wrote"
            )
        logs.append((steps, task_of_run(_run_summary(folder))))  # the data only, no code
    cal = calibrate(logs)
    text = cal.to_toml()
    print(text, end="")
    print(
        f"# drift: {cal.drift_cm_per_m():+.1f} cm sideways per metre at power 80 "
        "(negative = to the right)"
    )
    if args.out:
        write_atomic(args.out, text)
        print(f"written to {args.out}; use it with nxtsim run --robot {args.out}")
    return 0
