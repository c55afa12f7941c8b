"""The options of a run, and the one validator that ``run``, ``view``, ``sweep``, ``reproduce`` and
the Gymnasium environment share.

:class:`RunOptions` is what ``run.json`` holds (so that ``--resume`` can repeat a run).
:meth:`RunOptions.validate` checks every option against the controller it runs and raises
:class:`~nxtsim.errors.OptionError` naming the parameter (``epsilon``, ``steps``); the command line
shows its flag instead. :func:`make_learner` turns the options and the controller's class constants into
the :class:`~nxtsim.learning.qlearning.Learner` of paper Fig. 1 (options override constants).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from nxtsim.errors import OptionError, RunError
from nxtsim.learning.schedules import ALPHA_SCHEDULE_NAMES

__all__ = [
    "RunOptions",
    "LearningParameters",
    "ARITHMETICS",
    "ALGORITHMS",
    "ALPHA_SCHEDULE_NAMES",
    "learning_parameters",
    "check_learning_parameters",
    "make_learner",
    "resume_options",
]

ARITHMETICS = ("fixed", "float")  # eq. (10) as on the brick, or eq. (9)
ALGORITHMS = ("q", "sarsa")
#: the names of nxtsim.learning.qlearning.ALPHA_SCHEDULES, here without importing numpy


@dataclass
class RunOptions:
    """Everything that defines a run; saved to ``run.json`` so that ``--resume`` can repeat it."""

    controller: str = "wander-1"
    arena: str = "A"
    steps: int | None = None  # None: the controller's N_STEPS
    seed: int = 0
    out: str | None = None
    arithmetic: str = "fixed"
    alpha: float | None = None
    alpha_schedule: str | None = None  # constant | inverse-visits | decreasing
    gamma: float | None = None
    epsilon: float | None = None
    fp: int = 10000
    algorithm: str = "q"
    brick: str = "sim"  # sim | usb[:SERIAL] | serial:PATH | tcp:HOST:PORT
    time_scale: float = 1.0
    checkpoint_every: int = 500
    exploit: str | None = None  # a run folder whose greedy policy is run without learning
    robot: dict[str, Any] = field(default_factory=dict)
    battery_v: float | None = None
    start: tuple[float, float, float] | None = None
    events: str | None = None  # scripted sounds ("5.0:clap,12:shout") a sound sensor hears

    def to_json(self) -> dict:
        d = asdict(self)
        d["start"] = list(self.start) if self.start else None
        return d

    def n_steps(self, controller_cls: type) -> int:
        """The steps this run makes: ``steps``, or the controller's ``N_STEPS``."""
        return self.steps if self.steps is not None else controller_cls.N_STEPS

    def validate(self, controller_cls: type | None = None) -> RunOptions:
        """Check every option (against ``controller_cls``'s constants when given); returns self."""
        self._check_kinds()
        steps = self.steps if controller_cls is None else self.n_steps(controller_cls)
        if steps is not None and not _positive_int(steps):
            raise OptionError("steps", "must be a positive integer", steps)
        if isinstance(self.seed, bool) or not isinstance(self.seed, int):
            raise OptionError("seed", "must be an integer", self.seed)
        if not _positive_int(self.fp):
            raise OptionError("fp", "must be a positive integer", self.fp)
        if isinstance(self.checkpoint_every, bool) or not isinstance(self.checkpoint_every, int) \
                or self.checkpoint_every < 0:  # fmt: skip
            raise OptionError("checkpoint_every", "must be an integer >= 0", self.checkpoint_every)
        if not (isinstance(self.time_scale, (int, float)) and self.time_scale > 0):
            raise OptionError("time_scale", "must be a number > 0", self.time_scale)
        check_learning_parameters(
            alpha=self.alpha,
            gamma=self.gamma,
            epsilon=self.epsilon,
            arithmetic=self.arithmetic,
            algorithm=self.algorithm,
            alpha_schedule=self.alpha_schedule,
        )
        if controller_cls is not None and hasattr(controller_cls, "N_STATES"):
            check_learning_parameters(**asdict(learning_parameters(controller_cls, self)))
        self._check_events()
        return self

    def _check_events(self) -> None:
        """``events`` are sounds of the Simulation's sound field: each item well formed, and
        never for a real brick (it hears its room)."""
        if not self.events:
            return
        from nxtsim.sim.devices.sound import parse_events

        parse_events(self.events)  # RunError naming the item
        if self.brick != "sim":
            raise OptionError(
                "events", "are sounds of the Simulation's sound field: a real brick hears its "
                "room", self.events,
            )  # fmt: skip

    def _check_kinds(self) -> None:
        """The options that name things or places, checked for their kind (a run.json is a file
        anyone can edit)."""
        for name in ("controller", "arena", "brick"):
            if not isinstance(getattr(self, name), str):
                raise OptionError(name, "must be a text (a name or a path)", getattr(self, name))
        for name in ("out", "exploit", "alpha_schedule", "events"):
            value = getattr(self, name)
            if value is not None and not isinstance(value, str):
                raise OptionError(name, "must be a text or absent", value)
        if not isinstance(self.robot, dict):
            raise OptionError("robot", "must be a table of robot fields", self.robot)
        if self.battery_v is not None and not (_number(self.battery_v)
                                               and math.isfinite(self.battery_v)):  # fmt: skip
            raise OptionError("battery_v", "must be a number of volts or absent", self.battery_v)
        if self.start is not None and not (
            isinstance(self.start, (tuple, list))
            and len(self.start) == 3
            and all(_number(v) and math.isfinite(v) for v in self.start)
        ):
            raise OptionError("start", "must be three finite numbers (x cm, y cm, heading deg)",
                              self.start)  # fmt: skip


@dataclass(frozen=True)
class LearningParameters:
    """The learner's parameters once the options have overridden the controller's constants."""

    alpha: float
    gamma: float
    epsilon: float
    arithmetic: str
    algorithm: str
    alpha_schedule: str


def learning_parameters(controller_cls: type, opts: RunOptions) -> LearningParameters:
    """Options over class constants (``ALPHA``, ``GAMMA``, ``EPSILON``, ``ALPHA_SCHEDULE``)."""
    return LearningParameters(
        alpha=controller_cls.ALPHA if opts.alpha is None else opts.alpha,
        gamma=controller_cls.GAMMA if opts.gamma is None else opts.gamma,
        epsilon=controller_cls.EPSILON if opts.epsilon is None else opts.epsilon,
        arithmetic=opts.arithmetic,
        algorithm=opts.algorithm,
        alpha_schedule=opts.alpha_schedule or getattr(controller_cls, "ALPHA_SCHEDULE", "constant"),
    )


def _positive_int(v) -> bool:
    return not isinstance(v, bool) and isinstance(v, int) and v >= 1


def _number(v) -> bool:
    return not isinstance(v, bool) and isinstance(v, (int, float))


def check_learning_parameters(
    *,
    alpha: float | None = None,
    gamma: float | None = None,
    epsilon: float | None = None,
    arithmetic: str = "fixed",
    algorithm: str = "q",
    alpha_schedule: str | None = None,
) -> None:
    """Raise OptionError for a learning parameter out of range (None: not given, not checked)."""
    if alpha is not None and not (_number(alpha) and 0.0 <= alpha <= 1.0):
        raise OptionError("alpha", "must be in 0..1", alpha)
    if gamma is not None and not (_number(gamma) and 0.0 <= gamma < 1.0):
        raise OptionError("gamma", "must be in [0, 1)", gamma)
    if epsilon is not None and not (_number(epsilon) and 0.0 <= epsilon <= 1.0):
        raise OptionError("epsilon", "must be in 0..1", epsilon)
    if arithmetic not in ARITHMETICS:
        raise OptionError("arithmetic", f"must be {' or '.join(ARITHMETICS)}", arithmetic)
    if algorithm not in ALGORITHMS:
        raise OptionError("algorithm", f"must be {' or '.join(ALGORITHMS)}", algorithm)
    if alpha_schedule is not None and alpha_schedule not in ALPHA_SCHEDULE_NAMES:
        raise OptionError(
            "alpha_schedule", f"must be one of {', '.join(ALPHA_SCHEDULE_NAMES)}", alpha_schedule
        )


def make_learner(cls: type, opts: RunOptions, rng):
    """The Learner for a controller class and the run's options (options override class constants)."""
    from nxtsim.learning.qlearning import Exploration, Learner, alpha_schedule_named

    opts.validate(cls)
    p = learning_parameters(cls, opts)
    return Learner(
        cls.N_STATES,
        cls.N_ACTIONS,
        alpha=alpha_schedule_named(p.alpha_schedule, p.alpha),
        gamma=p.gamma,
        exploration=Exploration(p.epsilon, cls.LEAST_EXPLORED),
        arithmetic=p.arithmetic,
        fp=opts.fp,
        initial_policy=cls.INITIAL_POLICY,
        algorithm=p.algorithm,
        rng=rng,
    )


def resume_options(run_dir: str | Path) -> RunOptions:
    """The options of the run in ``run_dir`` (from its ``run.json``), each checked for its kind
    and range: a RunError names the file, the field, the value and what is allowed."""
    from nxtsim.files import parse_json_object, read_run_folder_text, short_path

    path = Path(run_dir) / "run.json"
    text = read_run_folder_text(run_dir, "run.json", "run file", RunError)  # never via a link
    if text is None:
        raise RunError(
            f"{short_path(run_dir)}: not a run folder (no run.json): give the folder a run wrote"
        )
    d = parse_json_object(text, f"{path} (the run's options)", RunError)
    known = set(RunOptions.__dataclass_fields__)
    d = {k: v for k, v in d.items() if k in known}
    if isinstance(d.get("start"), list):
        d["start"] = tuple(d["start"])
    d["out"] = str(run_dir)
    opts = RunOptions(**d)
    try:
        return opts.validate()
    except OptionError as exc:
        raise RunError(f"{path}: {exc}") from None
