"""``nxtsim sweep``: alpha x gamma x epsilon sweeps on a model, or in the physics simulator."""

from __future__ import annotations

import argparse
import sys

from nxtsim.commands import seed_type
from nxtsim.commands.run import cli_flags
from nxtsim.runner.options import ALGORITHMS, ALPHA_SCHEDULE_NAMES, ARITHMETICS

NAME = "sweep"
HELP = "parameter sweeps (success, steps to learn, regret) on a model or with --physics, on many cores or Dask"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("model", nargs="?", help="a model file (.npz); omit with --physics")
    parser.add_argument(
        "--physics",
        metavar="CONTROLLER",
        help="full simulations of a controller (a name or a .py path)",
    )
    parser.add_argument("--arena", default="A", help="arena of --physics runs (default A)")
    parser.add_argument("--alpha", default="0.02", help="values: 0.01,0.02 or start:stop:count")
    parser.add_argument("--gamma", default="0.9", help="values: 0.8,0.9 or start:stop:count")
    parser.add_argument("--epsilon", default="0.3", help="values: 0.3 or start:stop:count")
    parser.add_argument("--seeds", type=int, default=100, help="learners per configuration")
    parser.add_argument("--steps", type=int, default=2000, help="learning steps per run")
    parser.add_argument(
        "--seed", type=seed_type, default=0, help="base seed (learner i: [seed, i])"
    )
    parser.add_argument("--arithmetic", choices=ARITHMETICS, default="fixed")
    parser.add_argument("--algorithm", choices=ALGORITHMS, default="q")
    parser.add_argument("--alpha-schedule", choices=ALPHA_SCHEDULE_NAMES, default="constant")
    parser.add_argument(
        "--least-explored", type=float, default=0.0, help="wander-3's share (0.6) when exploring"
    )
    parser.add_argument("--record-every", type=int, default=20, help="steps between curve points")
    parser.add_argument(
        "--out",
        required=True,
        help="output folder (reused by the same sweep: finished units are skipped; a folder "
        "of another model, parameters or code version is refused)",
    )
    parser.add_argument(
        "--force",
        action="store_true",
        help="discard the results of another sweep in --out and recompute",
    )
    parser.add_argument("--workers", type=int, default=None, help="processes (default all cores)")
    parser.add_argument(
        "--executor",
        default=None,
        help="serial, process (default when --workers > 1 or unset) or dask://HOST:PORT",
    )
    parser.add_argument("--no-plots", action="store_true", help="skip the PNG figures")
    parser.add_argument("--json", action="store_true", help="print the result rows as JSON")


def run(args: argparse.Namespace) -> int:
    with cli_flags(physics="--physics"):
        return _sweep(args)


def _sweep(args: argparse.Namespace) -> int:
    import json
    import os

    from nxtsim.analysis.sweep import make_units, parse_values, run_sweep
    from nxtsim.errors import RunError

    if bool(args.model) == bool(args.physics):
        raise RunError("give either a MODEL.npz or --physics CONTROLLER (not both)")
    if args.model:
        from nxtsim.analysis.model import FrequentistModel

        FrequentistModel.load(args.model)  # a clear error now (no such file...), not in a worker
    units = make_units(
        "physics" if args.physics else "model",
        alphas=parse_values(args.alpha, "alpha"),
        gammas=parse_values(args.gamma, "gamma"),
        epsilons=parse_values(args.epsilon, "epsilon"),
        seeds=args.seeds,
        steps=args.steps,
        seed=args.seed,
        model=os.path.abspath(args.model) if args.model else None,
        controller=args.physics,
        arena=args.arena,
        arithmetic=args.arithmetic,
        algorithm=args.algorithm,
        alpha_schedule=args.alpha_schedule,
        least_explored=args.least_explored,
        record_every=args.record_every,
    )
    executor = args.executor
    if executor is None:
        executor = "serial" if args.workers == 1 else "process"
    rows = run_sweep(
        units,
        args.out,
        executor=executor,
        workers=args.workers,
        progress=sys.stderr.isatty(),
        plots=not args.no_plots,
        force=args.force,
    )
    if args.json:
        print(json.dumps(rows, indent=2))
        return 0
    head = f"{'alpha':>7} {'gamma':>6} {'eps':>5} {'success':>8} {'learned':>8} {'reached':>8}"
    print(f"{head} {'regret':>8}")
    for r in rows:
        lm, rm, rg = r.get("learned_mean"), r.get("reached_mean"), r.get("regret_mean")
        print(
            f"{r['alpha']:>7g} {r['gamma']:>6g} {r['epsilon']:>5g} {r['success_rate']:>8.2f} "
            f"{'-' if lm is None else f'{lm:.0f}':>8} {'-' if rm is None else f'{rm:.0f}':>8} "
            f"{'-' if rg is None else f'{rg:.3f}':>8}"
        )
    print(f"results in {os.path.join(args.out, 'results.csv')}")
    return 0
