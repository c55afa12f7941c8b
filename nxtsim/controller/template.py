"""The controller template (paper Fig. 1 and 5.2.1) and the loader of controller files.

Two kinds of controllers live in ``controllers/``:

* :class:`Controller` — a reflex controller: ``control(brick, step)`` once per ``STEP_TIME``.
* :class:`QLearningController` — the paper's template. A new controller changes only the class
  constants (``N_STATES``, ``N_ACTIONS``, ``STEP_TIME``, ``N_STEPS``, ``INITIAL_POLICY``, ``ALPHA``,
  ``GAMMA``, the exploration settings, labels and names, ``EXPECTED_POLICY``) and three methods:
  ``observe_state(brick) -> int`` (1..N_STATES), ``execute_action(brick, a)`` and
  ``obtain_reward(brick, s, a, sp) -> float``. One step of it is
  :func:`nxtsim.learning.step.learning_step`; the run loop (:mod:`nxtsim.runner.run`) runs it on
  any Brick, simulated or real. Controllers are found by :mod:`nxtsim.controller.registry`.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import ClassVar

from nxtsim.learning.policy import action_label, state_label

__all__ = ["Controller", "QLearningController"]


class Controller:
    """A reflex controller: one ``control`` call per control step, no learning."""

    NAME: ClassVar[str] = ""
    DESCRIPTION: ClassVar[str] = ""
    STEP_TIME: ClassVar[int] = 250  # ms per control step (paper: 250 ms)
    N_STEPS: ClassVar[int] = 400  # control steps of a run
    #: the file the class was defined in (named in error messages); set when the class is made
    SOURCE: ClassVar[str] = "<unknown>"
    #: brick time (ms) the controller's own program takes after observing, before the update; the
    #: simulated step waits it out (0: the update takes no time)
    PROGRAM_TIME_MS: ClassVar[int] = 0  # ms

    def __init_subclass__(cls, **kwargs) -> None:
        """Record where the class was defined (``SOURCE``) and default ``NAME`` to the file's
        stem (or the folder's name for a package controller), once, when the class is created."""
        super().__init_subclass__(**kwargs)
        if cls.__module__ == __name__:  # the templates themselves name no controller
            return
        module = sys.modules.get(cls.__module__)
        file = getattr(module, "__file__", None)
        if file is None:
            return
        cls.SOURCE = str(file)
        if not cls.NAME:
            path = Path(file)
            cls.NAME = path.parent.name if path.stem == "__init__" else path.stem

    def setup(self, brick) -> None:
        """Called once before the first step (configure, reset counters)."""

    def control(self, brick, step: int) -> None:
        """Decide and command the motors for the next ``STEP_TIME`` ms."""
        raise NotImplementedError

    def finish(self, brick) -> None:
        """Called once at the end (the default stops nothing: the run loop coasts the motors)."""


class QLearningController(Controller):
    """The paper's Q-learning template (Fig. 1): subclass it and fill in a task."""

    N_STATES: ClassVar[int] = 0
    N_ACTIONS: ClassVar[int] = 0
    N_STEPS: ClassVar[int] = 2000
    INITIAL_POLICY: ClassVar[int | tuple[int, ...]] = (
        1  # one action for all states, or one per state
    )
    ALPHA: ClassVar[float] = 0.02  # learning rate (Table 3)
    ALPHA_SCHEDULE: ClassVar[str] = (
        "constant"  # or "inverse-visits" (alpha_k = 1/k, eq. 9), "decreasing"
    )
    GAMMA: ClassVar[float] = 0.9  # discount rate (Table 3)
    EPSILON: ClassVar[float] = 0.3  # exploration probability (Table 3: 30 %)
    LEAST_EXPLORED: ClassVar[float] = (
        0.0  # share of explorations taking the least-explored action (wander-3: 0.6)
    )
    STATE_NAMES: ClassVar[tuple[str, ...]] = ()
    ACTION_NAMES: ClassVar[tuple[str, ...]] = ()
    #: (left, right) wheel power (%) of each action, for calibration from a log (None: unknown)
    WHEEL_POWERS: ClassVar[dict[int, tuple[int, int]] | None] = None
    #: brick time (ms) the NXC program spends per step outside Wait: sensor reads, display,
    #: tone, the update itself. The motors keep running it; the step lasts STEP_TIME + this.
    PROGRAM_TIME_MS: ClassVar[int] = 0
    #: acceptable actions per state, as in Tables 5 and 6 (None: the controller declares none)
    EXPECTED_POLICY: ClassVar[tuple[frozenset[int], ...] | None] = None

    def observe_state(self, brick) -> int:
        """The current state, 1..N_STATES, from the sensors."""
        raise NotImplementedError

    def execute_action(self, brick, a: int) -> None:
        """Start action ``a`` (1..N_ACTIONS); the loop then waits ``STEP_TIME``."""
        raise NotImplementedError

    def obtain_reward(self, brick, s: int, a: int, sp: int) -> float:
        """The reward of the step that took ``s`` to ``sp`` with ``a``."""
        raise NotImplementedError

    # labels as the paper numbers them
    @classmethod
    def state_labels(cls) -> list[str]:
        return [state_label(i) for i in range(1, cls.N_STATES + 1)]

    @classmethod
    def action_labels(cls) -> list[str]:
        return [action_label(i) for i in range(1, cls.N_ACTIONS + 1)]

    @classmethod
    def check_class(cls) -> None:
        """Raise ControllerError if the class constants do not describe a controller (every constant
        is checked in one place, :func:`nxtsim.controller.checks.check_controller_class`)."""
        from nxtsim.controller.checks import check_controller_class

        check_controller_class(cls)
