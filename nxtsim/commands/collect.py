"""``nxtsim collect CONTROLLER --arena A --steps N --seed S --out MODEL.npz`` (paper 4.3.2)."""

from __future__ import annotations

import argparse

from nxtsim.commands import seed_type

NAME = "collect"
HELP = (
    "drive a controller's actions uniformly at random in the simulator and build its model (.npz)"
)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "controller",
        nargs="?",
        default="random_walk",
        help="a controller name or file (default random_walk: wander-1's states and actions)",
    )
    parser.add_argument("--arena", default="A", help="arena name or file (default A)")
    parser.add_argument("--steps", type=int, default=20000, help="random steps (default 20000)")
    parser.add_argument("--seed", type=seed_type, default=0)
    parser.add_argument("--out", required=True, help="the model file to write (.npz)")
    parser.add_argument(
        "--keep-run", metavar="DIR", help="also keep the run's files (steps.csv...)"
    )
    parser.add_argument("--json", action="store_true", help="print the model summary as JSON")


def run(args: argparse.Namespace) -> int:
    import json
    import sys

    from nxtsim.analysis.collect import collect_model

    model, path = collect_model(
        args.controller,
        arena=args.arena,
        steps=args.steps,
        seed=args.seed,
        out=args.out,
        keep_run=args.keep_run,
        progress=sys.stderr.isatty(),
    )
    info = model.summary()
    info["path"] = str(path)
    if args.json:
        print(json.dumps(info, indent=2, default=str))
        return 0
    prov = model.provenance
    print(
        f"model of {prov.get('task') or prov.get('controller')} in arena {prov.get('arena')}: "
        f"{model.n_states} states x {model.n_actions} actions from {model.n_samples} random steps"
    )
    if info["unseen_pairs"]:
        pairs = ", ".join(f"(s{s}, a{a})" for s, a in info["unseen_pairs"])
        print(f"never seen (modelled as a self-loop with reward 0): {pairs}")
    print(f"written to {path}; next: nxtsim solve {path}")
    return 0
