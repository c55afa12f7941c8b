"""What ``nxtsim run`` prints when a run ends: the paper's policy table, whether and when the
expected policy was learned (and why not, :mod:`nxtsim.runner.diagnosis`), an exploitation run's
reward, the files written, and the battery's and the link's warnings."""

from __future__ import annotations

import argparse
import sys

__all__ = ["report_run", "battery_warning"]


def report_run(args: argparse.Namespace, result) -> int:
    """Print what the run did; the command's exit code (0, 3 on a failure, 130 on Ctrl-C)."""
    from nxtsim.controller.registry import load_controller
    from nxtsim.controller.template import QLearningController

    s = result.summary
    cls = load_controller(s["controller"])
    print(
        f"{s['task']} in arena {s['arena']}, seed {s['seed']}: {s['steps']} steps ({s['status']}), "
        f"{result.steps_per_s:,.0f} steps/s"
    )
    if issubclass(cls, QLearningController):
        _print_policy(result, cls)
        if s.get("exploit"):
            from nxtsim.runner.options import resume_options

            _print_exploitation(result, args.exploit or resume_options(args.resume).exploit)
        else:
            _print_learning(result, cls)
    if result.out is not None:
        print(f"files: {result.out}/ ({', '.join(result.files)})")
    warning = battery_warning(s)
    if warning:
        print(f"warning: {warning}", file=sys.stderr)
    if getattr(result, "message", None):
        print(result.message, file=sys.stderr)
        if result.status == "link-lost" and args.brick:
            from nxtsim.commands.upload import link_help

            print(link_help(args.brick), file=sys.stderr)
        return 130 if result.status == "interrupted" else 3
    return 0


def _print_policy(result, cls) -> None:
    """The greedy policy as the paper's table, with the controller's labels."""
    from nxtsim.learning.policy import format_policy_table

    policy = [int(x) for x in result.learner.policy]
    print()
    print(
        format_policy_table(
            policy, cls.EXPECTED_POLICY, state_names=cls.STATE_NAMES, action_names=cls.ACTION_NAMES
        )
    )
    print()


def _print_learning(result, cls) -> None:
    """Whether and when the expected policy was learned, and the fixed-point overflows."""
    s = result.summary
    if cls.EXPECTED_POLICY is not None:
        learned, reached = s["learned_at_step"], s["policy_reached_at_step"]
        print(
            f"expected policy: {'matched' if s['expected_policy_match'] else 'not matched'}; "
            + (f"learned at step {learned}" if learned else "not learned")
            + (f" (first reached at step {reached})" if reached and reached != learned else "")
        )
        if result.out is not None:
            from nxtsim.runner.diagnosis import why_not_learned

            for line in why_not_learned(s, result.out / "steps.csv"):
                print(f"  {line}")
    if s["overflow_events"]:
        first = s["overflow_details"][0]
        print(
            f"fixed-point overflows: {s['overflow_events']} (first at step {first['step']}, "
            f"Q(s{first['state']},a{first['action']}), in {first.get('term', '?')})"
        )


def _print_exploitation(result, exploit_dir: str | None) -> None:
    """An exploitation run: whose policy it followed and the reward it earned (no learning)."""
    from nxtsim.runner.steps_csv import read_columns

    s = result.summary
    rewards = (
        [float(r) for r in read_columns(result.out / "steps.csv", "reward")["reward"]]
        if result.out is not None
        else []
    )
    print(
        f"exploitation run: the greedy policy learned in {exploit_dir}, followed without "
        "learning or exploring"
    )
    if rewards:
        print(
            f"reward: {sum(rewards):g} over {len(rewards)} steps "
            f"({sum(rewards) / len(rewards):.3f} per step)"
        )
    if s.get("expected_policy_match") is not None:
        print(f"expected policy: {'matched' if s['expected_policy_match'] else 'not matched'}")


def battery_warning(summary: dict) -> str | None:
    """What to tell the user when the battery ran below the motors' stall voltage or the empty
    cells' voltage during the run (None if it did neither)."""
    stall_at, stall_v = summary.get("motor_stall_at_step"), summary.get("motor_stall_battery_v")
    if stall_at:
        return (
            f"from step {stall_at} the battery read below {stall_v:.2f} V, where the controller's "
            f"wheel powers no longer turn the motors: from then on the robot does not move "
            f"(lowest {summary['battery_min_v']:.2f} V); start with --battery 9.4 for fresh cells"
        )
    empty_at = summary.get("battery_empty_at_step")
    if empty_at:
        return (
            f"from step {empty_at} the battery read below {summary['battery_empty_v']:.2f} V, the "
            f"empty cells' voltage (lowest {summary['battery_min_v']:.2f} V): the motors turn "
            "ever slower, so late steps learn from a weaker robot; see the battery in learning.png"
        )
    return None
