"""How the learner picks an action (paper 4.4.2 and 5.2.4): exploit, explore uniformly, or take
the state's least-explored action.

An :class:`Exploration` is the strategy (``epsilon``, ``least_explored``); :func:`choose_action`
applies it to three uniforms of the learner's counter-based stream (the rule is in
:mod:`nxtsim.learning.qlearning`'s docstring), the same for the scalar, batch and vectorised
learners.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from nxtsim.errors import RunError

__all__ = [
    "Exploration",
    "EpsilonGreedy",
    "LeastExplored",
    "Greedy",
    "exploration_from_dict",
    "choose_action",
    "EXPLOIT",
    "EXPLORE",
    "LEAST_EXPLORED",
]

EXPLOIT = "exploit"
EXPLORE = "explore"
LEAST_EXPLORED = "least-explored"


@dataclass(frozen=True)
class Exploration:
    """Exploitation/exploration strategy: explore with probability ``epsilon``; when exploring,
    take the least-explored action with probability ``least_explored``, else a uniform action."""

    epsilon: float = 0.3
    least_explored: float = 0.0

    def __post_init__(self):
        for name in ("epsilon", "least_explored"):
            v = getattr(self, name)
            if not 0.0 <= float(v) <= 1.0:
                raise RunError(f"exploration {name} must be in [0, 1], got {v!r}")

    def to_dict(self) -> dict:
        return {"epsilon": self.epsilon, "least_explored": self.least_explored}


def EpsilonGreedy(epsilon: float = 0.3) -> Exploration:  # noqa: N802 - reads as a class
    """epsilon-greedy (section 4.4.2: 30 % exploration, uniform over all actions)."""
    return Exploration(float(epsilon), 0.0)


def LeastExplored(epsilon: float = 0.3, least_explored: float = 0.6) -> Exploration:  # noqa: N802
    """wander-3's strategy (section 5.2.4): when exploring, 60 % of the time the least-explored
    action of the state (lowest number on ties), otherwise a uniform action."""
    return Exploration(float(epsilon), float(least_explored))


def Greedy() -> Exploration:  # noqa: N802
    """Exploit only (the brick's "exploit the current policy" button)."""
    return Exploration(0.0, 0.0)


def exploration_from_dict(d: dict | Exploration) -> Exploration:
    """An :class:`Exploration` from its ``to_dict()``."""
    if isinstance(d, Exploration):
        return d
    return Exploration(float(d.get("epsilon", 0.3)), float(d.get("least_explored", 0.0)))


def choose_action(
    u: Sequence[float], exploration: Exploration, greedy: int, counts_row: Sequence[int]
) -> tuple[int, str]:
    """The 1-based action for uniforms ``u = (u0, u1, u2)``, the greedy action and the state's
    exploration counts (see the module docstring for the rule)."""
    n_actions = len(counts_row)
    if u[0] < exploration.epsilon:
        if u[1] < exploration.least_explored:
            return int(np.argmin(counts_row)) + 1, LEAST_EXPLORED
        return min(int(math.floor(u[2] * n_actions)), n_actions - 1) + 1, EXPLORE
    return int(greedy), EXPLOIT
