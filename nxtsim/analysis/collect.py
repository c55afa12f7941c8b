"""Data collection for the off-line model (paper 4.3.2): random actions in the simulator.

"At each step an action was selected according to a discrete uniform distribution": the run goes
through the ordinary run loop (:func:`nxtsim.runner.run.run_controller`) with epsilon = 1, so every
action is the learner's uniform draw (the controller's states, actions and rewards are untouched);
the model is then built from the run's ``steps.csv`` exactly as ``nxtsim model`` does, so a
simulated collection and a real brick's log give the same kind of file.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path

from nxtsim.analysis.model import FrequentistModel
from nxtsim.controller.registry import PAPER_TASKS, controller_info, find_controller
from nxtsim.errors import ControllerError

__all__ = ["collect_model"]


def _task_of(summary: dict) -> str | None:
    """The task the model belongs to: the run's own if it declares an expected policy (a built-in
    name or a controller file's path, as ``summary.json`` names it), else the one paper task of its size
    (random_walk collects for wander-1)."""
    own = find_controller(summary.get("controller"))
    if own is not None and own.expected is not None:
        return summary["controller"]
    q = summary.get("q") or []
    sizes = (len(q), len(q[0]) if q else 0)
    same = [
        n
        for n in PAPER_TASKS
        if (controller_info(n).n_states, controller_info(n).n_actions) == sizes
    ]
    return same[0] if len(same) == 1 else None


def collect_model(
    controller: str = "random_walk",
    *,
    arena: str = "A",
    steps: int = 20000,
    seed: int = 0,
    out: str | os.PathLike | None = None,
    keep_run: str | os.PathLike | None = None,
    progress: bool = False,
) -> tuple[FrequentistModel, Path | None]:
    """Run ``controller`` with uniformly random actions and return its model (saved to ``out``
    when given; a name not ending in ``.npz`` is refused before the run). Provenance: task,
    controller, arena, steps, seed, counts, source."""
    from nxtsim.atomic import check_output_file, with_filename
    from nxtsim.controller.registry import load_controller
    from nxtsim.controller.template import QLearningController
    from nxtsim.errors import ModelError, RunError
    from nxtsim.runner.run import RunOptions, run_controller

    if out is not None:
        check_output_file(out, "--out", ".npz", ModelError)

    cls = load_controller(controller)
    if not issubclass(cls, QLearningController):
        raise ControllerError(
            f"{controller}: {cls.__name__} is a reflex controller; nxtsim collect needs a "
            "learning task (a Q-learning controller such as wander-1 or random_walk) whose "
            "states and actions the model counts"
        )
    run_dir = Path(keep_run) if keep_run else Path(tempfile.mkdtemp(prefix="nxtsim-collect-"))
    try:
        opts = RunOptions(controller=controller, arena=arena, steps=steps, seed=seed,
                          out=str(run_dir), epsilon=1.0)  # fmt: skip
        try:
            result = run_controller(opts, progress=progress, plots=False)
        except RunError as exc:  # a full disk: the temporary run is removed, not resumable
            if keep_run or getattr(exc, "os_error", None) is None:
                raise
            raise with_filename(exc.os_error, run_dir) from None
        s = result.summary
        q = s.get("q") or []
        model = FrequentistModel.from_steps_csv(
            run_dir / "steps.csv", n_states=len(q), n_actions=len(q[0])
        )
        model.provenance.update(
            task=_task_of(s),
            controller=s.get("controller") or controller,
            arena=s.get("arena", arena),
            seed=seed,
            steps=model.n_samples,
            source=f"nxtsim collect {controller} --arena {arena} --steps {steps} --seed {seed}",
        )
    finally:
        if not keep_run:
            shutil.rmtree(run_dir, ignore_errors=True)
    path = model.save(out) if out is not None else None
    return model, path
