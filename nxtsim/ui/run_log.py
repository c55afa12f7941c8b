"""A run folder's log as the replay reads it: :class:`RunLog` holds the steps.csv rows with their
numbers parsed, the run's arena, robot and controller (as data), and the Q-matrix after every step,
rebuilt from the logged (s, a, R, s') when the controller is a shipped one. No pygame here."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from nxtsim.arena.model import Arena
from nxtsim.errors import NxtsimError, RunError
from nxtsim.files import parse_json_object, read_run_folder_text, run_folder_file, short_path
from nxtsim.robot.spec import RobotSpec
from nxtsim.ui.log_rows import LogSizes, read_log_rows

__all__ = ["RunLog"]


@dataclass
class RunLog:
    """A run folder read back: the arena, the controller class and one dict per logged step."""

    path: Path
    arena: Arena
    spec: RobotSpec
    controller_cls: Any  # the shipped controller class, or a RecordedController
    rows: list[dict[str, Any]]
    q: list[np.ndarray] | None = None  # Q after each step, rebuilt from the log (None: unknown)
    title: str = ""
    bumper_points: list[tuple[float, float]] = field(default_factory=list)

    @classmethod
    def load(cls, run_dir: str | Path, arena: str | Path | None = None) -> RunLog:
        """Read ``run_dir``'s ``steps.csv`` (and ``run.json``/``summary.json`` when present)."""
        run_dir = Path(run_dir)
        csv_path = run_folder_file(run_dir, "steps.csv", RunError)
        if csv_path is None:
            raise RunError(
                f"{short_path(run_dir)}: not a run folder (no steps.csv): give the folder a run "
                "wrote"
            )
        meta = _run_meta(run_dir)
        arena_ref = arena or meta.get("arena") or "A"
        try:
            the_arena = Arena.load(arena_ref)
        except NxtsimError as exc:
            raise RunError(
                f"{run_dir}: the run's arena cannot be loaded ({exc}); give it with --arena"
            ) from None
        robot = meta.get("robot") or {}
        spec = RobotSpec.from_dict({**the_arena.robot, **robot}, source=f"{run_dir} robot")
        from nxtsim.controller.recorded import controller_of_run

        controller_cls = controller_of_run(meta)  # never imports the code of a run folder
        rows = read_log_rows(csv_path, _sizes(controller_cls))
        if not rows:
            raise RunError(f"{csv_path}: the log has no steps")
        if rows[0]["x"] is None:
            raise RunError(
                f"{csv_path}: the log holds no poses (a run on a real brick): nothing to draw"
            )
        from nxtsim.sim.simulation import Simulation

        points = Simulation(the_arena, robot=spec).world.bumper_points
        log = cls(
            run_dir,
            the_arena,
            spec,
            controller_cls,
            rows,
            title=f"replay {run_dir.name}",
            bumper_points=[tuple(p) for p in points],
        )
        log.q = _rebuild_q(log, meta)
        return log

    def __len__(self) -> int:
        return len(self.rows)


def _run_meta(run_dir: Path) -> dict[str, Any]:
    """run.json and summary.json of ``run_dir`` merged (run.json wins), each read through the
    safe reader and never through a link out of the folder; missing ones are empty."""
    meta: dict[str, Any] = {}
    for name in ("run.json", "summary.json"):
        text = read_run_folder_text(run_dir, name, "run file", RunError)
        if text is None:
            continue
        p = short_path(run_dir / name)
        data = parse_json_object(text, p, RunError)
        meta = {**data, **meta}
    return meta


def _sizes(cls: Any) -> LogSizes:
    """The controller's numbers of states and actions, where the run says them (0: not known)."""

    def count(number: str, names: str) -> int:
        n = getattr(cls, number, 0) or len(getattr(cls, names, ()) or ())
        return n if isinstance(n, int) and n > 0 else 0

    return LogSizes(count("N_STATES", "STATE_NAMES"), count("N_ACTIONS", "ACTION_NAMES"))


def _rebuild_q(log: RunLog, meta: dict) -> list[np.ndarray] | None:
    """Q after every step, by feeding the logged (s, a, r, s') to a fresh learner of the run."""
    cls = log.controller_cls
    from nxtsim.controller.template import QLearningController

    if not isinstance(cls, type) or not issubclass(cls, QLearningController):
        return None  # a RecordedController: no code to rebuild Q with, the panel shows the policy
    if log.rows[0]["s_i"] is None:
        return None
    from nxtsim.runner.run import RunOptions, make_learner

    known = set(RunOptions.__dataclass_fields__)
    opts = RunOptions(**{k: v for k, v in meta.items() if k in known and k not in ("start",)})
    if opts.exploit:
        return None
    try:
        learner = make_learner(cls, opts, np.random.default_rng(0))
    except NxtsimError:
        return None
    out = []
    rows = log.rows
    sarsa = opts.algorithm == "sarsa"
    for i, row in enumerate(rows):
        a_next = rows[i + 1]["a_i"] if sarsa and i + 1 < len(rows) else None
        if sarsa and a_next is None:
            a_next = row["a_i"]
        learner.update(row["s_i"], row["a_i"], row["r"], row["sp_i"], a_next)
        out.append(learner.q)
    return out
