"""``nxtsim reproduce``: the paper's results next to the simulator's, as a markdown table.

``--vary`` gives each run a robot of its own, every estimated parameter drawn from its range
(:mod:`nxtsim.analysis.vary`), and reports each result as a rate with a 95 % interval and which
parameters move it (``sensitivity.png`` beside the markdown). ``--json`` prints
``{"experiments": [...], "sensitivity": [...], "runs": [...]}`` instead of the markdown;
``--claims`` adds wander-3's drift ablation and "C learns better than A"
(:mod:`nxtsim.analysis.claims`).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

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
    p.add_argument(
        "--vary",
        action="store_true",
        help="give each run its own robot: every estimated parameter (docs/physics.md) drawn from "
        "its range; rates with 95 %% intervals, a sensitivity ranking and sensitivity.png",
    )
    p.add_argument(
        "--claims",
        action="store_true",
        help="also measure wander-3's claims (paper 5.2.4): the clockwise share with the drift "
        "removed and mirrored, and whether C learns better than A (greedy reward per step)",
    )
    p.add_argument("--json", action="store_true", help="print the figures as JSON")


def run(args: argparse.Namespace) -> int:
    from nxtsim.analysis.reproduce import reproduce
    from nxtsim.atomic import check_output_file, write_atomic
    from nxtsim.commands.run import robot_overrides
    from nxtsim.errors import RunError
    from nxtsim.sim.simulation import MAX_SEED

    if args.seeds < 1:
        raise RunError(f"--seeds must be at least 1, got {args.seeds}")
    if args.first_seed < 0 or args.first_seed + args.seeds - 1 > MAX_SEED:
        raise RunError(
            f"--first-seed {args.first_seed} with --seeds {args.seeds}: the seeds must lie in "
            "0 .. 2**32 - 1"
        )
    check_output_file(args.out, "--out")  # before the experiments, not after
    robot = robot_overrides(args.robot, args.command_latency_ms)
    seed_list = range(args.first_seed, args.first_seed + args.seeds)
    robots = None
    if args.vary:
        from nxtsim.analysis.vary import draw_robots

        robots = draw_robots(seed_list, frozenset(robot))  # a robot file's fields stay pinned
    results = reproduce(
        args.seeds, args.workers, progress=sys.stderr.isatty(), robot=robot,
        first_seed=args.first_seed, robots=robots,
    )  # fmt: skip
    report, figures = _report(args, results, robots)
    if args.claims:
        from nxtsim.analysis.claims import format_claims, measure_claims

        per_seed = {s: {**robot, **(robots or {}).get(s, {})} for s in seed_list}
        figures["claims"] = measure_claims(results, per_seed, args.workers)
        report += format_claims(figures["claims"])
    if robot:
        report = f"Robot overrides: {robot}\n\n" + report
    write_atomic(args.out, report)
    if args.json:
        print(json.dumps(figures, indent=1))
        print(f"written to {args.out}", file=sys.stderr)
    else:
        print(report)
        print(f"written to {args.out}")
    return 0


def _report(args: argparse.Namespace, results: list[dict], robots: dict | None):
    """The markdown report and the JSON figures (and, with --vary, sensitivity.png)."""
    from nxtsim.analysis.reproduce import format_report
    from nxtsim.analysis.vary import experiments

    exps = experiments(results)
    figures = {"experiments": exps, "sensitivity": [], "vary": robots is not None,
               "runs": [{"seed": s, "robot": (robots or {}).get(s, {})}
                        for s in range(args.first_seed, args.first_seed + args.seeds)]}  # fmt: skip
    if robots is None:
        return format_report(results, args.seeds, args.first_seed), figures
    from nxtsim.analysis.vary import format_vary_report, plot_sensitivity, sensitivity

    ranking = sensitivity(results, robots)
    figures["sensitivity"] = ranking
    png = Path(args.out).with_name("sensitivity.png")
    plot_sensitivity(exps, ranking, png)
    report = format_vary_report(exps, ranking, args.seeds, args.first_seed)
    report += f"\nThe ranking as a picture: {png.name}\n"
    return report, figures
