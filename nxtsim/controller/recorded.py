"""A run folder's controller as its ``summary.json`` records it: read the data, never run the code.

``nxtsim replay`` and ``nxtsim calibrate`` read run folders that may come from anyone (students
hand theirs in). A controller file is Python code that runs when it is loaded, so these commands
never import the controller a run folder names. A shipped controller (``wander-1``, ...) is part
of nxtsim and is loaded by name; any other controller is described by
:class:`RecordedController`, built from the fields the run wrote into ``summary.json``
(:func:`recorded_controller_fields`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from nxtsim.controller.deprecation import renamed_names

__all__ = ["RecordedController", "recorded_controller_fields", "controller_of_run"]


def recorded_controller_fields(cls: type) -> dict[str, Any]:
    """The controller facts ``summary.json`` keeps so that a reader needs no code: names, step time,
    and the wheel powers of each action (JSON keys are text: ``"1": [left, right]``)."""
    powers = getattr(cls, "WHEEL_POWERS", None) or {}
    return {
        "step_time_ms": int(cls.STEP_TIME),
        "wheel_powers": {str(a): [int(p[0]), int(p[1])] for a, p in sorted(powers.items())},
    }


@dataclass(frozen=True)
class RecordedController:
    """The attributes of a controller class that readers of a run use, taken from ``summary.json``.

    The names mirror the class attributes (``NAME``, ``STATE_NAMES``, ...) so that code reading
    either works unchanged.
    """

    NAME: str
    STATE_NAMES: tuple[str, ...] = ()
    ACTION_NAMES: tuple[str, ...] = ()
    EXPECTED_POLICY: tuple[frozenset[int], ...] | None = None
    N_ACTIONS: int = 0
    STEP_TIME: int = 250  # ms
    WHEEL_POWERS: dict[int, tuple[int, int]] | None = None

    @classmethod
    def from_summary(cls, summary: dict[str, Any]) -> RecordedController:
        """The controller of ``summary`` (a run's summary.json); missing fields stay empty."""
        expected = summary.get("expected_policy")
        powers = summary.get("wheel_powers") or {}
        actions = [str(a) for a in summary.get("action_names") or ()]
        return cls(
            NAME=str(summary.get("task") or summary.get("controller") or "?"),
            STATE_NAMES=tuple(str(s) for s in summary.get("state_names") or ()),
            ACTION_NAMES=tuple(actions),
            EXPECTED_POLICY=(
                tuple(frozenset(int(a[1:]) for a in ok) for ok in expected.values())
                if isinstance(expected, dict)
                else None
            ),
            N_ACTIONS=len(actions),
            STEP_TIME=int(summary.get("step_time_ms") or 250),
            WHEEL_POWERS={int(a): (int(p[0]), int(p[1])) for a, p in powers.items()} or None,
        )


def controller_of_run(summary: dict[str, Any]) -> Any:
    """The shipped controller class the run names, or its :class:`RecordedController` otherwise."""
    from nxtsim.controller.registry import builtin_controllers, load_controller

    name = str(summary.get("controller") or "")
    if name in builtin_controllers():
        return load_controller(name)
    return RecordedController.from_summary(summary)


#: the names of nxtsim 0.1 (a controller was a "task"), deprecated for one release
__getattr__ = renamed_names(
    __name__,
    {
        "RecordedTask": "RecordedController",
        "recorded_task_fields": "recorded_controller_fields",
        "task_of_run": "controller_of_run",
    },
)
