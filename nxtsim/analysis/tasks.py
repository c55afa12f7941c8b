"""The paper's tasks as the off-line study needs them: sizes, labels, expected policies.

One table, in one place, so that ``--task wander-1`` works in ``nxtsim model``, ``solve`` and
``sweep`` without importing the simulator. The controllers in ``controllers/`` declare the same
facts as class constants (``N_STATES``, ``N_ACTIONS``, ``EXPECTED_POLICY``); this table follows
them: wander-1 (Table 1, Table 5), wander-2 (section 5.2.3, Table 6), wander-3 (section 5.2.4).
"""

from __future__ import annotations

from dataclasses import dataclass

from ..errors import ModelError
from ..learning.policy import ExpectedPolicy, make_expected

__all__ = ["TaskInfo", "TASKS", "task_info"]


@dataclass(frozen=True)
class TaskInfo:
    """Sizes, names and the expected policy (None when the paper gives none) of a task."""

    name: str
    n_states: int
    n_actions: int
    expected: ExpectedPolicy | None
    state_names: tuple[str, ...]
    action_names: tuple[str, ...]


_WANDER_ACTIONS = ("stop", "left-turn", "right-turn", "move forward")
_BUMPERS = ("no contact", "left contact", "right contact", "both contacts")
_SONAR = ("sonar very near", "sonar near", "sonar medium", "sonar far")
_WHEEL = ("back", "stop", "fwd")

TASKS: dict[str, TaskInfo] = {
    "wander-1": TaskInfo(
        "wander-1",
        4,
        4,
        make_expected(4, 3, 2, {2, 3}),  # Table 5
        ("no bumper pressed", "left bumper pressed", "right bumper pressed", "both bumpers"),
        _WANDER_ACTIONS,
    ),
    "wander-2": TaskInfo(
        "wander-2",
        5,
        4,
        make_expected({2, 3}, 3, 2, {2, 3}, 4),  # Table 6
        ("near obstacle", "left contact", "right contact", "front contact", "far obstacle"),
        _WANDER_ACTIONS,
    ),
    "wander-3": TaskInfo(
        "wander-3",
        16,
        9,
        None,  # "No single policy was learned for this task" (5.2.4)
        tuple(f"{d}, {b}" for d in _SONAR for b in _BUMPERS),
        tuple(f"left {lw}, right {rw}" for lw in _WHEEL for rw in _WHEEL),
    ),
}


def task_info(name: str) -> TaskInfo:
    """The :class:`TaskInfo` of ``name`` (``wander-1``, ``wander1`` and ``Wander-1`` all work)."""
    key = str(name).strip().lower().replace("_", "-")
    if key.startswith("wander") and not key.startswith("wander-"):
        key = "wander-" + key[len("wander") :]
    if key not in TASKS:
        raise ModelError(f"unknown task {name!r}; known tasks: {', '.join(TASKS)}")
    return TASKS[key]
