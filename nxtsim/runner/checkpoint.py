"""``checkpoint.json``: the learner's whole state, so that a run on a real brick can resume.

Written every ``checkpoint_every`` steps, and at the end of the run (complete, Ctrl-C, SIGTERM or a
lost link), atomically (:func:`~nxtsim.runner.outfiles.write_atomic`: a temporary file of a
unique name renamed over the old one), and when a controller method fails (status ``task-error``). A
resume reads it back through :func:`nxtsim.runner.resume.checked_checkpoint`; ``--exploit DIR``
through :func:`load_exploit_learner`, before the new run writes anything.
"""

from __future__ import annotations

import json
from pathlib import Path

from nxtsim.errors import RunError
from nxtsim.files import read_run_folder_text, short_path
from nxtsim.runner.outfiles import write_atomic

__all__ = ["save_checkpoint", "CheckpointSink", "read_exploit_learner", "load_exploit_learner"]


def save_checkpoint(out: Path, step: int, learner, status: str = "running") -> None:
    """Write ``out/checkpoint.json`` for ``step`` (the learner may be None: a reflex run)."""
    data = {
        "step": step,
        "status": status,
        "learner": learner.state_dict() if learner is not None else None,
    }
    write_atomic(out / "checkpoint.json", json.dumps(data))


def read_exploit_learner(run_dir: str | Path):
    """The learner saved in ``run_dir``'s checkpoint.json (for ``--exploit``), read through the
    safe reader (never through a link, a pipe or a device) and checked field by field; a RunError
    names the file and the field."""
    from nxtsim.runner.resume import learner_from_checkpoint

    path = Path(run_dir) / "checkpoint.json"
    shown = f"--exploit {short_path(run_dir)}: {short_path(path)}"
    text = read_run_folder_text(run_dir, "checkpoint.json", "checkpoint", RunError)
    if text is None:
        raise RunError(f"{shown}: missing: --exploit needs the folder of a learning run")
    try:
        ck = json.loads(text)
    except ValueError as exc:
        raise RunError(f"{shown}: not valid JSON ({exc})") from None
    if not isinstance(ck, dict) or "learner" not in ck:
        raise RunError(f"{shown}: field 'learner' is missing: not a learning run's checkpoint")
    return learner_from_checkpoint(ck["learner"], path)


class CheckpointSink:
    """Saves the learner every ``every`` steps after ``after`` (replayed steps are not saved);
    flushes ``steps`` first so that the log holds every step the checkpoint has learned from.
    The run's ``last`` step is left to the run's final checkpoint, written as the run ends."""

    def __init__(self, out: Path, every: int, after: int, steps, last: int | None = None):
        self.out, self.every, self.after, self.steps = out, every, after, steps
        self.last = last

    def on_step(self, event) -> None:
        step = event.step
        if self.every and step % self.every == 0 and step > self.after and step != self.last:
            self.steps.flush()
            save_checkpoint(self.out, step, event.learner)


def load_exploit_learner(exploit: str, controller_cls: type):
    """The learner saved in ``exploit``'s ``checkpoint.json`` (:func:`read_exploit_learner`),
    checked to fit ``controller_cls``; a RunError names the folder and what is wrong with it."""
    saved = read_exploit_learner(exploit)
    sizes = (controller_cls.N_STATES, controller_cls.N_ACTIONS)
    if (saved.n_states, saved.n_actions) != sizes:
        raise RunError(
            f"--exploit {exploit}: that run learned a {saved.n_states} x {saved.n_actions} task, "
            f"not {controller_cls.NAME} ({sizes[0]} x {sizes[1]})"
        )
    return saved
