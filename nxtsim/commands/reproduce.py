"""``nxtsim reproduce``: the paper's results next to the simulator's, as a markdown table."""

from __future__ import annotations

import argparse
import sys

NAME = "reproduce"
HELP = "run the paper's experiments over many seeds and compare with its tables"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--seeds", type=int, default=20, help="seeds per experiment (default 20)")
    p.add_argument(
        "--first-seed", type=int, default=0, help="the first seed (default 0: seeds 0..N-1)"
    )
    p.add_argument("--workers", type=int, help="processes (default: all cores)")
    p.add_argument(
        "--out", default="reproduce.md", help="markdown file to write (default reproduce.md)"
    )
    p.add_argument("--robot", metavar="FILE", help="a robot file (e.g. from nxtsim calibrate)")
    p.add_argument(
        "--command-latency-ms",
        type=float,
        metavar="MS",
        help="motor commands take effect MS ms late, as over a Bluetooth link",
    )


def run(args: argparse.Namespace) -> int:
    from nxtsim.analysis.reproduce import format_report, reproduce
    from nxtsim.atomic import check_output_file, write_atomic
    from nxtsim.commands.run import robot_overrides
    from nxtsim.errors import RunError

    if args.seeds < 1:
        raise RunError(f"--seeds must be at least 1, got {args.seeds}")
    check_output_file(args.out, "--out")  # before the experiments, not after

    robot = robot_overrides(args.robot, args.command_latency_ms)
    results = reproduce(
        args.seeds, args.workers, progress=sys.stderr.isatty(), robot=robot,
        first_seed=args.first_seed,
    )  # fmt: skip
    report = format_report(results, args.seeds, args.first_seed)
    if robot:
        report = f"Robot overrides: {robot}\n\n" + report
    write_atomic(args.out, report)
    print(report)
    print(f"written to {args.out}")
    return 0
