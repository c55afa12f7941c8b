"""``checkpoint.json``: the learner's whole state, so that a run on a real brick can resume.

Written every ``checkpoint_every`` steps, and at the end of the run (complete, Ctrl-C, SIGTERM or a
lost link), atomically (:func:`~nxtsim.runner.outfiles.write_atomic`: a temporary file of a
unique name renamed over the old one), and when a task method fails (status ``task-error``). A
resume reads it back through :func:`nxtsim.runner.resume.checked_checkpoint`; ``--exploit DIR``
through :func:`exploit_learner`.
"""

from __future__ import annotations

import json
from pathlib import Path

from nxtsim.errors import RunError
from nxtsim.runner.outfiles import write_atomic

__all__ = ["save_checkpoint", "CheckpointSink", "exploit_learner"]


def save_checkpoint(out: Path, step: int, learner, status: str = "running") -> None:
    """Write ``out/checkpoint.json`` for ``step`` (the learner may be None: a reflex run)."""
    data = {
        "step": step,
        "status": status,
        "learner": learner.state_dict() if learner is not None else None,
    }
    write_atomic(out / "checkpoint.json", json.dumps(data))


class CheckpointSink:
    """Saves the learner every ``every`` steps after ``after`` (replayed steps are not saved);
    flushes ``steps`` first so that the log holds every step the checkpoint has learned from."""

    def __init__(self, out: Path, every: int, after: int, steps):
        self.out, self.every, self.after, self.steps = out, every, after, steps

    def on_step(self, event) -> None:
        step = event.step
        if self.every and step % self.every == 0 and step > self.after:
            self.steps.flush()
            save_checkpoint(self.out, step, event.learner)


def exploit_learner(opts, task_cls, learner):
    """The greedy learner of the run in ``opts.exploit`` (its checkpoint), checked against the
    task's sizes; it draws from ``learner``'s random stream."""
    from nxtsim.learning.qlearning import Greedy, Learner

    path = Path(opts.exploit) / "checkpoint.json"
    try:
        ck = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError) as exc:
        raise RunError(f"exploit {opts.exploit}: cannot read {path}: {exc}") from None
    saved = Learner.from_state_dict(ck["learner"])
    if (saved.n_states, saved.n_actions) != (learner.n_states, learner.n_actions):
        raise RunError(
            f"exploit {opts.exploit}: that run learned a {saved.n_states} x "
            f"{saved.n_actions} task, not {task_cls.NAME} ({learner.n_states} x {learner.n_actions})"
        )
    saved.exploration = Greedy()
    saved.rng = learner.rng
    return saved
