"""Batched runs: N simulated robots, one per seed, stepping together with one batch learner.

:func:`run_batch` runs the learning runs of several :class:`~nxtsim.runner.options.RunOptions`
(the same controller and learning parameters, any seeds, arenas or robots) in one process, step by step:
one choice for all N learners (:class:`~nxtsim.learning.batch.BatchLearner`), then each robot's
action, wait, observation and reward on its own Simulation
(:func:`~nxtsim.learning.step.act_and_observe`), then one update for all N. Each robot's run is
its single run (``run_controller`` with the same options) step for step: the same ``steps.csv`` rows,
the same summary (the tests compare both). It writes no files: it is what ``nxtsim reproduce``
and ``nxtsim sweep --physics`` run (their runs write none either).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from nxtsim.controller.registry import load_controller
from nxtsim.controller.template import QLearningController
from nxtsim.errors import RunError
from nxtsim.learning.batch import BatchLearner
from nxtsim.learning.step import (
    StepRecord,
    act_and_observe,
    call_controller,
    first_state,
    new_controller,
)
from nxtsim.robot.ports import OUT_BC
from nxtsim.runner.options import RunOptions, make_learner
from nxtsim.runner.recording import RecordingBrick, log_tail
from nxtsim.runner.setup import build_simulation
from nxtsim.runner.steps_csv import learning_row
from nxtsim.runner.summary import PolicyTracker, build_summary

__all__ = ["BatchStep", "BatchRun", "run_batch"]


@dataclass
class BatchStep:
    """One robot's finished step, as an ``on_step`` hook of :func:`run_batch` sees it."""

    index: int  # the robot's place in the batch
    record: StepRecord
    sim: Any  # its Simulation
    brick: RecordingBrick  # the brick its controller drove
    policy_text: str  # the log's policy column after the step

    def row(self) -> str:
        """Its steps.csv line (made on request: a hook that only reads the pose needs none)."""
        tail = log_tail(self.brick, self.sim, self.sim.spec)
        return learning_row(self.record, self.brick.current_tick(), self.policy_text, tail)


@dataclass
class BatchRun:
    """One robot's run: its options, summary (as ``run_controller`` makes it) and final learner."""

    opts: RunOptions
    summary: dict
    learner: Any


class _PolicyView:
    """Learner n's greedy policy as the summary's PolicyTracker reads it."""

    def __init__(self, batch: BatchLearner, n: int):
        self.batch, self.n = batch, n

    @property
    def policy(self) -> list[int]:
        return self.batch.policy_of(self.n)


def run_batch(options: Sequence[RunOptions], on_step: Callable[[BatchStep], None] | None = None,
              sims: Sequence[Any] | None = None) -> list[BatchRun]:  # fmt: skip
    """Run every learning run of ``options`` together; returns one :class:`BatchRun` each, in order.

    The runs must share the controller, the step count and every learning parameter (a RunError says
    which differs); ``on_step`` is called for each robot after each step. ``sims`` are the
    Simulations already built from the options (as ``run_controller``'s ``sim``), else they are built
    here."""
    if not options:
        return []
    cls = load_controller(options[0].controller)
    if not issubclass(cls, QLearningController):
        raise RunError(f"{options[0].controller}: a batch runs learning controllers only")
    from nxtsim.sim.simulation import child_rng

    for opts in options:
        if load_controller(opts.controller) is not cls:
            raise RunError(f"a batch runs one controller: got {opts.controller} beside {cls.NAME}")
        opts.validate(cls)
        if opts.exploit or opts.brick != "sim":
            raise RunError("a batch runs simulated learning runs (no --exploit, no real brick)")
    n_steps = options[0].n_steps(cls)
    if any(o.n_steps(cls) != n_steps for o in options):
        raise RunError("the runs of a batch must have the same number of steps")
    sims = list(sims) if sims is not None else [build_simulation(o) for o in options]
    learners = [make_learner(cls, o, child_rng(o.seed, "learner")) for o in options]
    batch = BatchLearner(learners)  # checks the learning parameters agree
    trackers = [PolicyTracker(ln, cls.EXPECTED_POLICY) for ln in learners]
    views = [_PolicyView(batch, n) for n in range(len(options))]
    bricks = [RecordingBrick(sim.brick) for sim in sims]
    controllers = [new_controller(cls) for _ in options]
    try:
        for controller, brick in zip(controllers, bricks, strict=True):
            call_controller(controller, "setup", brick)
        _loop(cls, controllers, bricks, sims, batch, trackers, views, n_steps, on_step)
    finally:
        for sim in sims:
            sim.brick.coast(OUT_BC)
    runs = []
    for n, opts in enumerate(options):
        learner = batch.learner(n)
        summary = build_summary(cls, opts, learner, arena_name=sims[n].arena.name,
                                steps_done=n_steps, n_steps=n_steps, status="complete",
                                match_flags=trackers[n].match_flags,
                                policy_changes=trackers[n].changes)  # fmt: skip
        runs.append(BatchRun(opts, summary, learner))
    return runs


def _loop(cls, controllers, bricks, sims, batch: BatchLearner, trackers, views, n_steps, on_step):
    """Fig. 1 for every robot, ``n_steps`` times: choose all, act each, update all, log each.

    The per-robot parts run on Python lists (one conversion of each array a step); no battery
    read: each log row reads its Simulation's battery itself, and a read changes nothing."""
    robots = list(zip(controllers, bricks, strict=True))
    s = [first_state(t, b) for t, b in robots]
    sarsa = batch.algorithm == "sarsa"
    s_array = np.array(s, dtype=np.int64)
    if sarsa:
        a, labels = batch.select(s_array)
    for step in range(1, n_steps + 1):
        if not sarsa:
            a, labels = batch.select(s_array)
        actions = a.tolist()
        moved = [act_and_observe(t, b, s_n, a_n) for (t, b), s_n, a_n
                 in zip(robots, s, actions, strict=True)]  # fmt: skip
        sp = [m[0] for m in moved]
        r = [m[1] for m in moved]
        sp_array = np.array(sp, dtype=np.int64)
        a_next, next_labels = batch.select(sp_array) if sarsa else (None, None)
        alpha, q_sa, changed = batch.update(s_array, a, np.array(r), sp_array, a_next)
        alpha, q_sa, changed = alpha.tolist(), q_sa.tolist(), changed.tolist()
        next_actions = a_next.tolist() if sarsa else None
        for n, tracker in enumerate(trackers):
            choice = (next_actions[n], next_labels[n]) if sarsa else None
            rec = StepRecord(step, s[n], actions[n], sp[n], r[n], labels[n], alpha[n], q_sa[n],
                             changed[n], None, choice)  # fmt: skip
            tracker.observe(rec, views[n])
            if on_step is not None:
                on_step(BatchStep(n, rec, sims[n], bricks[n], tracker.text))
        s, s_array = sp, sp_array
        if sarsa:
            a, labels = a_next, next_labels
