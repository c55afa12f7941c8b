"""``nxtsim analyze overflow|precision|memory|contacts``: the paper's section 5.1 analyses, and
the contact study (what each action does from each contact state)."""

from __future__ import annotations

import argparse
import json

from nxtsim.commands import seed_type

NAME = "analyze"
HELP = "fixed-point analyses of paper 5.1 (overflow, precision, memory); the contact study"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(dest="analysis", metavar="ANALYSIS", required=True)
    ov = sub.add_parser(
        "overflow", help="Table 4, the largest intermediate of eq. (10), safe region"
    )
    ov.add_argument("--fp", type=int, default=10000, help="fixed-point scale (default 10000)")
    ov.add_argument("--bits", type=int, default=32, help="width of a long (default 32)")
    ov.add_argument("--alpha", type=float, default=0.02, help="learning rate (default 0.02)")
    ov.add_argument("--r-max", type=float, default=1.0, help="largest reward (default 1)")
    ov.add_argument("--json", action="store_true")
    pr = sub.add_parser("precision", help="fixed point against float on the same random stream")
    pr.add_argument("model", nargs="?", help="a model (.npz); default: the illustrative wander-1")
    pr.add_argument("--steps", type=int, default=2000)
    pr.add_argument("--seeds", type=int, default=20)
    pr.add_argument("--seed", type=seed_type, default=0)
    pr.add_argument("--alpha", type=float, default=0.02)
    pr.add_argument("--gamma", type=float, default=0.9)
    pr.add_argument("--epsilon", type=float, default=0.3)
    pr.add_argument("--fp", type=int, default=10000)
    pr.add_argument("--json", action="store_true")
    me = sub.add_parser("memory", help="bytes of each paper task's tables against the NXT's 64 KB")
    me.add_argument("--json", action="store_true")
    co = sub.add_parser(
        "contacts", help="P(s'|s,a) from each contact state under uniformly random actions"
    )
    co.add_argument("task", help="a task (wander-1, wander-2, wander-3) or a controller file")
    co.add_argument("--arena", default="A", help="arena name or file (default A)")
    co.add_argument("--steps", type=int, default=20000, help="random steps (default 20000)")
    co.add_argument("--seed", type=int, default=0)
    co.add_argument("--robot", metavar="FILE", help="a robot file or a shipped robot's name")
    co.add_argument(
        "--png", default="contacts.png", help="the gallery to draw (default contacts.png)"
    )
    co.add_argument("--json", action="store_true", help="print the rows as JSON")


def _overflow_text(o: dict) -> str:
    lines = [
        f"Table 4 (R = {o['r_max']:g}, alpha = {o['alpha']:g}, FP = {o['fp']}, "
        f"{o['bits']}-bit long, max {o['max_long']}):",
        f"{'gamma':>6} {'Q_max':>8} {'paper':>6} {'Q fixed':>8} {'largest intermediate':>22} "
        f"{'term':<16} {'fits':>4}  brick run",
    ]
    for r in o["rows"]:
        fo = r["brick_first_overflow"]
        brick = (
            f"overflows at step {fo['step']} (Q = {fo['q']:.4f}, {fo['term']}), "
            f"{r['brick_overflows']} in all"
            if fo
            else "no overflow"
        )
        fits = r[f"fits_{o['bits']}bit"]
        lines.append(
            f"{r['gamma']:>6g} {r['q_max']:>8.4g} {r['q_max_paper'] or '':>6} {r['q_fixed']:>8.4f} "
            f"{r['max_intermediate']:>22,} {r['max_intermediate_term']:<16} "
            f"{'yes' if fits else 'NO':>4}  {brick}"
        )
    sr = o["safe_region"]
    lines.append("")
    lines.append("safe region: " + sr["rule"])
    lines.append(
        "  largest gamma with R = 1: "
        + ", ".join(
            f"FP {x['fp']}: {x['max_gamma'] if x['max_gamma'] else 'none'}"
            for x in sr["max_gamma_by_fp"]
        )  # fmt: skip
    )
    lines.append(
        f"  largest reward at FP {o['fp']}: "
        + ", ".join(f"gamma {x['gamma']:g}: {x['max_reward']:g}" for x in sr["max_reward_by_gamma"])
    )
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    from nxtsim.commands.run import cli_flags

    with cli_flags():  # an option out of range is named by its flag (--r-max)
        return _run(args)


def _run(args: argparse.Namespace) -> int:
    from nxtsim.analysis import fixedpoint_study as fs

    if args.analysis == "overflow":
        out = fs.overflow_study(args.fp, args.bits, args.alpha, args.r_max)
        print(json.dumps(out, indent=2) if args.json else _overflow_text(out))
        return 0
    if args.analysis == "contacts":
        return _contacts(args)
    if args.analysis == "precision":
        fs.check_precision_options(args.steps, args.seeds, args.alpha, args.gamma, args.epsilon,
                                   args.fp)  # fmt: skip
        model = None
        if args.model:
            from nxtsim.analysis.model import FrequentistModel

            model = FrequentistModel.load(args.model)
        out = fs.precision_study(model, steps=args.steps, seeds=args.seeds, seed=args.seed,
                                 alpha=args.alpha, gamma=args.gamma, epsilon=args.epsilon,
                                 fp=args.fp)  # fmt: skip
        if args.json:
            print(json.dumps(out, indent=2))
            return 0
        sl = out["self_loop"]
        print(f"fixed (FP {out['fp']}) against float64, {out['seeds']} learners x {out['steps']} "
              f"steps on {out['model']}, same random streams:")  # fmt: skip
        print(f"  largest |dQ| {out['max_abs_dq']:.4f}, mean |dQ| {out['mean_abs_dq']:.4f}, "
              f"mean dQ (fixed - float) {out['mean_dq']:+.4f}")  # fmt: skip
        print(
            f"  same final policy: {100 * out['policy_agreement']:.0f} % of learners; optimal: "
            f"fixed {100 * out['optimal_fixed']:.0f} %, float {100 * out['optimal_float']:.0f} %"
        )
        print(f"  truncation bias on a self-loop with R = 1: fixed settles at {sl['q_fixed']:.4f}, "
              f"float at {sl['q_float']:.4f} (limit {sl['limit']:g})")  # fmt: skip
        return 0
    out = fs.memory_study()
    if args.json:
        print(json.dumps(out, indent=2))
        return 0
    print(f"NXT RAM {out['ram_bytes']} bytes, {out['long_bytes']}-byte longs")
    print(f"{'task':<9} {'SxA':>5} {'Q':>5} {'V':>4} {'Pol':>4} {'expl':>5} {'freq':>6} "
          f"{'learning':>9} {'%':>6} {'with freq':>9} {'%':>6}")  # fmt: skip
    for r in out["rows"]:
        b = r["bytes"]
        print(f"{r['task']:<9} {r['n_states']:>2}x{r['n_actions']:<2} {b['Q']:>5} {b['V']:>4} "
              f"{b['Policy']:>4} {b['exploration']:>5} {b['frequentist']:>6} "
              f"{r['learning_bytes']:>9} {r['learning_percent']:>6.2f} {r['total_bytes']:>9} "
              f"{r['total_percent']:>6.2f}")  # fmt: skip
    return 0


def _contacts(args: argparse.Namespace) -> int:
    from nxtsim.analysis.contacts import contact_study, format_study, plot_contacts
    from nxtsim.commands.run import robot_overrides
    from nxtsim.errors import RunError

    if args.steps < 1:
        raise RunError(f"--steps must be at least 1, got {args.steps}")
    robot = robot_overrides(args.robot) if args.robot else None
    study = contact_study(args.task, args.arena, args.steps, args.seed, robot=robot)
    png = plot_contacts(study, args.png)
    if args.json:
        print(json.dumps(study.to_json(), indent=2))
    else:
        print(format_study(study))
        print(f"gallery written to {png}")
    return 0
