"""``nxtsim model STEPS_CSV --task wander-1 --out MODEL.npz``: a frequentist model from a run's log."""

from __future__ import annotations

import argparse
import json

NAME = "model"
HELP = "build a frequentist model T(s,a,s'), R(s,a,s') from a run's steps.csv (paper 4.3.2)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("steps_csv", help="a steps.csv from nxtsim run/collect or a real brick")
    parser.add_argument("--task", help="wander-1, wander-2 or wander-3 (sets the table sizes)")
    parser.add_argument("--n-states", type=int, help="number of states (instead of --task)")
    parser.add_argument("--n-actions", type=int, help="number of actions (instead of --task)")
    parser.add_argument("--out", required=True, help="the model file to write (.npz)")
    parser.add_argument("--json", action="store_true", help="print the model summary as JSON")


def run(args: argparse.Namespace) -> int:
    from nxtsim.analysis.model import FrequentistModel
    from nxtsim.atomic import check_output_file
    from nxtsim.commands.run import cli_flags
    from nxtsim.errors import ModelError

    check_output_file(args.out, "--out", ".npz", ModelError)  # before the log is read
    with cli_flags():  # --n-states/--n-actions out of range: named by the flag
        model = FrequentistModel.from_steps_csv(
            args.steps_csv, args.task, n_states=args.n_states, n_actions=args.n_actions
        )
    path = model.save(args.out)
    info = model.summary()
    info["path"] = str(path)
    if args.json:
        print(json.dumps(info, indent=2))
        return 0
    print(f"model: {model.n_states} states x {model.n_actions} actions, {info['samples']} steps")
    if info["unseen_pairs"]:
        pairs = ", ".join(f"(s{s}, a{a})" for s, a in info["unseen_pairs"])
        print(f"never seen (modelled as a self-loop with reward 0): {pairs}")
    print(f"written to {path}")
    return 0
