"""``nxtsim calibrate``: fit the robot's motors and contacts to run logs (real or simulated)."""

from __future__ import annotations

import argparse
from pathlib import Path

NAME = "calibrate"
HELP = (
    "fit the motors and the contact numbers to run logs (a real brick's too); writes a robot "
    "file, a report and calibration.png"
)


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "runs",
        nargs="+",
        metavar="RUN_DIR",
        help="run folders (their steps.csv and summary.json; an interrupted run's steps.csv "
        "will do), e.g. nxtsim run random_walk --brick serial:DEV --steps 2500; several power "
        "levels also fit the deadband",
    )
    p.add_argument("--out", help="robot file to write (default: print it)")
    p.add_argument(
        "--report-dir",
        metavar="DIR",
        help="where calibration.txt, calibration.json and calibration.png go (default: the "
        "folder of --out, else the first RUN_DIR)",
    )
    p.add_argument(
        "--arena", help="arena the contacts are simulated in (default: the one the log names)"
    )
    p.add_argument("--seed", type=int, default=0, help="seed of the simulations (default 0)")
    p.add_argument("--jobs", type=int, default=2, help="worker processes (default 2)")
    p.add_argument(
        "--design",
        type=int,
        default=48,
        help="simulations per stage of the contact fit (default 48; two stages)",
    )
    p.add_argument(
        "--sim-steps", type=int, default=5000, help="steps per simulation (default 5000)"
    )
    p.add_argument(
        "--check-steps",
        type=int,
        default=20000,
        help="steps of the fitted robot's own contact table (default 20000)",
    )
    p.add_argument(
        "--motors-only", action="store_true", help="fit the motors only (seconds, no simulation)"
    )
    p.add_argument("--json", action="store_true", help="print the result as JSON")


def _check(args: argparse.Namespace) -> None:
    from nxtsim.errors import RunError

    for flag, value, low in (
        ("--jobs", args.jobs, 1),
        ("--design", args.design, 16),
        ("--sim-steps", args.sim_steps, 1000),
        ("--check-steps", args.check_steps, 1000),
    ):
        if value < low:
            raise RunError(f"{flag} {value}: give at least {low}")


def run(args: argparse.Namespace) -> int:
    import json
    import sys

    from nxtsim.analysis.calibration import CalibrationOptions, calibrate_runs, summary_json
    from nxtsim.analysis.calibration_report import plot_calibration, report_text, robot_toml
    from nxtsim.atomic import check_output_file, write_atomic

    _check(args)
    if args.out:
        check_output_file(args.out, "--out")
    opts = CalibrationOptions(
        arena=args.arena,
        seed=args.seed,
        design=args.design,
        sim_steps=args.sim_steps,
        check_steps=args.check_steps,
        jobs=args.jobs,
        motors_only=args.motors_only,
        progress=sys.stderr.isatty(),
    )
    cal = calibrate_runs(args.runs, opts)
    toml = robot_toml(cal)
    report = report_text(cal)
    where = Path(args.report_dir) if args.report_dir else (
        Path(args.out).parent if args.out else Path(args.runs[0])
    )  # fmt: skip
    if args.out:
        write_atomic(args.out, toml)  # first: the robot file is what the user asked for
    where.mkdir(parents=True, exist_ok=True)
    write_atomic(where / "calibration.txt", report)
    write_atomic(where / "calibration.json", json.dumps(summary_json(cal), indent=1) + "\n")
    png = plot_calibration(cal, where / "calibration.png")
    if args.json:
        print(json.dumps(summary_json(cal), indent=1))
        return 0
    print(report)
    if not args.out:
        print(toml, end="")
    print(f"report: {where / 'calibration.txt'}, {png}")
    print(
        f"drift: {cal.motors.drift_cm_per_m():+.1f} cm sideways per metre at power 80 "
        "(negative = to the right)"
    )
    if args.out:
        print(
            f"robot file: {args.out}; predict what this robot learns with "
            f"nxtsim reproduce --robot {args.out}"
        )
    return 0
