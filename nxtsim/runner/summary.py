"""``summary.json``: what a run learned, in one dict; and the greedy policy followed step by step.

The keys are a contract (docs/design.md): ``task``, ``controller``, ``arena``, ``seed``, ``steps``,
``steps_planned``, ``status``, ``brick``; for a learning run also the parameters, the learned and
expected policies, ``expected_policy_match``, ``learned_at_step`` (from that step on the greedy
policy matched the expected one to the end), ``policy_reached_at_step`` (the first step at which
it matched at all), ``policy_changes``, the overflow events and the
Q, V, exploration and frequentist tables. It holds no wall-clock figures, so that a resumed run
ends byte-identical to an uninterrupted one.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from nxtsim.arena.floor import LINE_NEAR_CM, near_markings_fraction
from nxtsim.controller.recorded import recorded_controller_fields
from nxtsim.learning.policy import (
    action_label,
    learned_at_step,
    policy_matches,
    reached_at_step,
    state_label,
)
from nxtsim.runner.steps_csv import parse_policy, policy_text, read_columns

__all__ = [
    "PolicyTracker",
    "build_summary",
    "match_flags_from_log",
    "policy_changes_from_log",
    "line_summary",
    "motor_stall_volts",
    "battery_summary",
]


class PolicyTracker:
    """The greedy policy as the run goes: its text for the log, the steps it changed at, and
    whether it matched the controller's expected policy at each step."""

    def __init__(self, learner, expected):
        self.expected = expected
        self.policy = [int(x) for x in learner.policy]
        self.text = policy_text(self.policy)
        self.matched = bool(expected) and policy_matches(self.policy, expected)
        self.match_flags: list[bool] = []
        self.changes: list[list] = []

    def observe(self, rec, learner) -> None:
        """Take in a :class:`~nxtsim.learning.step.StepRecord` (after the learner's update)."""
        if rec.policy_changed:
            self.policy = [int(x) for x in learner.policy]
            self.text = policy_text(self.policy)
            self.changes.append([rec.step, self.text])
            self.matched = bool(self.expected) and policy_matches(self.policy, self.expected)
        self.match_flags.append(self.matched)


def match_flags_from_log(steps_csv: Path, expected) -> list[bool]:
    """Per logged step, whether the greedy policy then matched ``expected``."""
    return [
        policy_matches(parse_policy(text), expected)
        for text in read_columns(steps_csv, "policy")["policy"]
    ]


def policy_changes_from_log(steps_csv: Path, initial_policy) -> list[list]:
    """``policy_changes`` ([step, policy text] where the greedy policy changed) from the log's
    ``policy`` column (a real brick's resumed run: its earlier sessions are in the log only);
    ``initial_policy`` is the learner's, one action per state."""
    cols = read_columns(steps_csv, "step", "policy")
    before = policy_text(initial_policy)
    changes = []
    for step, text in zip(cols["step"], cols["policy"], strict=True):
        if text != before:
            changes.append([int(step), text])
            before = text
    return changes


def motor_stall_volts(spec, controller_cls) -> float | None:
    """The battery voltage below which the controller's strongest wheel power no longer turns the
    motors: power / 100 x battery must pass the motor's deadband (``RobotSpec.motor_deadband_v``,
    plus the right motor's extra). None for a controller that declares no ``WHEEL_POWERS``."""
    powers = getattr(controller_cls, "WHEEL_POWERS", None) or {}
    strongest = max((abs(p) for pair in powers.values() for p in pair), default=0)
    if not strongest:
        return None
    deadband = spec.motor_deadband_v + max(spec.motor_deadband_extra_right_v, 0.0)
    return round(deadband * 100.0 / strongest, 3)


def battery_summary(steps_csv: Path, spec, controller_cls) -> dict[str, Any]:
    """The battery's story of a run, from the log: the lowest reading, and the first step it read
    below the empty cells' voltage (``RobotSpec.battery_empty_v``) and below the voltage at which
    the motors stop turning (:func:`motor_stall_volts`), each None if it never did."""
    readings = [
        (int(step), int(mv) / 1000.0)
        for step, mv in zip(*read_columns(steps_csv, "step", "battery_mv").values(), strict=True)
        if mv
    ]
    if not readings:
        return {}
    stall = motor_stall_volts(spec, controller_cls)

    def first_below(volts):
        return next((k for k, v in readings if volts is not None and v < volts), None)

    return {
        "battery_min_v": min(v for _, v in readings),
        "battery_empty_v": spec.battery_empty_v,
        "battery_empty_at_step": first_below(spec.battery_empty_v),
        "motor_stall_battery_v": stall,
        "motor_stall_at_step": first_below(stall),
    }


def _physics(opts) -> dict | None:
    """The physics path and library versions of a simulated run (None on a real brick)."""
    if opts.brick != "sim":
        return None
    from nxtsim.sim.provenance import physics_record

    return physics_record()


def _run_facts(controller_cls, opts, arena_name: str, steps_done: int, n_steps: int, status: str):
    builtin = Path(controller_cls.SOURCE).parent.name == "controllers"
    return {
        "task": controller_cls.NAME,
        "controller": controller_cls.NAME if builtin else controller_cls.SOURCE,
        "arena": arena_name,
        "seed": opts.seed,
        "steps": steps_done,
        "steps_planned": n_steps,
        "status": status,
        "brick": opts.brick,
        "physics": _physics(opts),
        # what replay and calibrate read instead of the code
        **recorded_controller_fields(controller_cls),
    }


def build_summary(
    controller_cls,
    opts,
    learner,
    *,
    arena_name: str,
    steps_done: int,
    n_steps: int,
    status: str,
    match_flags: list[bool] | None,
    policy_changes: list[list],
) -> dict[str, Any]:
    """The summary.json dict of a run (``learner`` None: a reflex run, the run facts only).

    Its keys in the file's order: the run's facts, how it learned, the policy it reached, what
    the learner holds at the end.
    """
    summary = _run_facts(controller_cls, opts, arena_name, steps_done, n_steps, status)
    if learner is None:
        return summary
    summary.update(
        {
            "arithmetic": learner.arithmetic,
            "algorithm": learner.algorithm,
            "exploit": bool(opts.exploit),
            **({"events": opts.events} if getattr(opts, "events", None) else {}),
            "parameters": _parameters(controller_cls, learner),
            **_policy(controller_cls, learner, match_flags),
            "policy_changes": policy_changes,
            **_learned(controller_cls, learner),
        }
    )
    return summary


def _parameters(controller_cls, learner) -> dict[str, Any]:
    """The learning parameters and the controller's sizes."""
    return {
        "alpha": learner.alpha_schedule.to_dict(),
        "gamma": learner.gamma,
        "epsilon": learner.exploration.epsilon,
        "least_explored": learner.exploration.least_explored,
        "fp": learner.fp,
        "bits": learner.bits,
        "step_time_ms": controller_cls.STEP_TIME,
        "n_states": controller_cls.N_STATES,
        "n_actions": controller_cls.N_ACTIONS,
        "initial_policy": list(learner.initial_policy),
    }


def _policy(controller_cls, learner, match_flags: list[bool] | None) -> dict[str, Any]:
    """The policy reached, the expected one (None when the controller names none) and when it matched."""
    expected = controller_cls.EXPECTED_POLICY
    policy = [int(x) for x in learner.policy]
    return {
        "policy": {state_label(i + 1): action_label(a) for i, a in enumerate(policy)},
        "expected_policy": (
            {
                state_label(i + 1): [action_label(a) for a in sorted(ok)]
                for i, ok in enumerate(expected)
            }
            if expected
            else None
        ),
        "expected_policy_match": (policy_matches(policy, expected) if expected else None),
        "learned_at_step": (learned_at_step(match_flags) if expected and match_flags else None),
        "policy_reached_at_step": (
            reached_at_step(match_flags) if expected and match_flags else None
        ),
    }


def _learned(controller_cls, learner) -> dict[str, Any]:
    """What the learner holds at the end: overflows, Q and V, counts, the states' and actions' names."""
    return {
        "overflow_events": len(learner.overflow_events),
        "overflow_details": learner.overflow_events[:100],
        "q": learner.q.round(6).tolist(),
        "v": learner.v.round(6).tolist(),
        "q_fp": learner.q_raw.tolist() if learner.fixed else None,
        "exploration": learner.exploration_counts.tolist(),
        "frequentist_counts": learner.frequentist_counts.tolist(),
        "state_names": list(controller_cls.STATE_NAMES),
        "action_names": list(controller_cls.ACTION_NAMES),
    }


def line_summary(steps_csv: Path, arena) -> dict[str, float]:
    """For an arena with floor markings: the share of logged steps whose axle centre was within
    ``LINE_NEAR_CM`` of a marking (``line_within_5cm_fraction``); empty for other arenas."""
    if not arena.floor:
        return {}
    cols = read_columns(steps_csv, "x_cm", "y_cm")
    path = [
        (float(x), float(y)) for x, y in zip(cols["x_cm"], cols["y_cm"], strict=True) if x and y
    ]
    return {
        f"line_within_{LINE_NEAR_CM:g}cm_fraction": near_markings_fraction(
            arena.floor, path, LINE_NEAR_CM
        )
    }
