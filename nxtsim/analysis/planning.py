"""Value iteration on a :class:`~nxtsim.analysis.model.FrequentistModel` (paper 3.1).

**Value iteration** iterates ``Q_k(s,a) = sum_s' T(s,a,s') (R(s,a,s') + gamma V_{k-1}(s'))`` (eq. 2
with eq. 5) and ``V_k(s) = max_a Q_k(s,a)`` (eq. 3) until the largest change is below ``tol``. The
optimal policy (eq. 4) is given as a *set* of actions per state: every action whose Q* is within
``tie_tol`` of the best. The default ``tie_tol`` is 1 % of the largest possible value,
``0.01 * max|R| / (1 - gamma)`` (0.1 reward units for wander-1 at gamma 0.9): an estimated model
never gives exact ties, and a difference that small is below what the counts can resolve; this is
how Table 5's "s4 -> a2 or a3" shows up. Pass ``tie_tol=0`` for exact ties only (up to the
remaining convergence error, ``2 tol / (1 - gamma)``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from nxtsim.errors import ModelError
from nxtsim.learning.policy import ExpectedPolicy

if TYPE_CHECKING:
    from nxtsim.analysis.model import FrequentistModel

__all__ = ["Solution", "default_tie_tol", "value_iteration", "policy_values", "regret"]


def default_tie_tol(model: FrequentistModel, gamma: float) -> float:
    """1 % of the largest possible value, ``0.01 * max|R| / (1 - gamma)`` (see the module doc)."""
    rmax = float(np.abs(model.reward_mean).max()) if model.n_samples else 0.0
    return 0.01 * max(rmax, 1e-12) / (1.0 - gamma)


@dataclass
class Solution:
    """The result of :func:`value_iteration`: V*, Q*, the optimal policy with ties as sets."""

    V: np.ndarray  # (S,)
    Q: np.ndarray  # (S, A)
    policy_sets: ExpectedPolicy  # 1-based acceptable actions per state
    gamma: float
    iterations: int
    tie_tol: float

    @property
    def greedy(self) -> np.ndarray:
        """One optimal 1-based action per state (the lowest-numbered best, as the learner breaks
        ties)."""
        return np.argmax(self.Q, axis=1) + 1

    def to_dict(self) -> dict:
        return {
            "gamma": self.gamma,
            "iterations": self.iterations,
            "tie_tol": self.tie_tol,
            "policy": {
                f"s{i + 1}": [f"a{a}" for a in sorted(acts)]
                for i, acts in enumerate(self.policy_sets)
            },
            "V": self.V.tolist(),
            "Q": self.Q.tolist(),
        }


def value_iteration(
    model: FrequentistModel,
    gamma: float = 0.9,
    *,
    tol: float = 1e-10,
    max_iter: int = 1_000_000,
    tie_tol: float | None = None,
) -> Solution:
    """V*, Q* and the optimal policy of ``model`` (paper 3.1, eqs. 2-5)."""
    if not 0.0 <= gamma < 1.0:
        raise ModelError(f"gamma must be in [0, 1), got {gamma}")
    T = model.T
    R = model.expected_reward
    V = np.zeros(model.n_states)
    Q = R.copy()
    it = 0
    delta = np.inf
    while delta >= tol and it < max_iter:
        it += 1
        Q = R + gamma * (T @ V)
        newV = Q.max(axis=1)
        delta = float(np.abs(newV - V).max())
        V = newV
    tie = default_tie_tol(model, gamma) if tie_tol is None else float(tie_tol)
    if not (np.isfinite(tie) and tie >= 0):
        raise ModelError(f"tie_tol must be a finite number >= 0, got {tie_tol!r}")
    slack = 2.0 * tol / (1.0 - gamma)  # bound on the remaining convergence error of Q
    sets = tuple(
        frozenset(int(a) + 1 for a in np.nonzero(Q[s] >= V[s] - tie - slack)[0])
        for s in range(model.n_states)
    )
    return Solution(V, Q, sets, float(gamma), it, tie)


def policy_values(model: FrequentistModel, policies, gamma: float) -> np.ndarray:
    """V^pi for one or many 1-based deterministic policies (shape (S,) or (N, S)): solves
    ``(I - gamma T_pi) V = R_pi`` exactly."""
    pol = np.asarray(policies, dtype=np.int64)
    single = pol.ndim == 1
    pol = np.atleast_2d(pol) - 1
    S = model.n_states
    T = model.T
    R = model.expected_reward
    rows = np.arange(S)
    Tp = T[rows[None, :], pol]  # (N, S, S')
    Rp = R[rows[None, :], pol]  # (N, S)
    A = np.eye(S)[None] - gamma * Tp
    V = np.linalg.solve(A, Rp[..., None])[..., 0]
    return V[0] if single else V


def regret(
    model: FrequentistModel, policies, gamma: float, solution: Solution | None = None, weights=None
) -> np.ndarray:
    """The regret of policies on the model: ``sum_s w(s) (V*(s) - V^pi(s))`` with ``w`` the
    model's :attr:`~FrequentistModel.state_distribution` unless ``weights`` is given. 0 for an
    optimal policy; in reward units (discounted return)."""
    sol = solution or value_iteration(model, gamma)
    w = model.state_distribution if weights is None else np.asarray(weights, dtype=np.float64)
    vp = policy_values(model, policies, gamma)
    r = (sol.V - vp) @ w
    return np.where(np.abs(r) < 1e-9, 0.0, r)  # value iteration's own convergence error
