"""The scalar Q-learner of the paper's template (Fig. 1), in the brick's fixed point or in float.

One :class:`Learner` holds what the NXT program holds: the Q-matrix, V, Policy, the exploration
count matrix and the frequentist counts ``frequentist_data(s, a, s')``. Its rules, all from the
paper's Fig. 1 and section 3.2:

* Q and V start at 0, Policy at ``INITIAL_POLICY`` (an action, or one action per state).
* ``update(s, a, r, sp)`` applies eq. (9) in float64 or eq. (10) in fixed point
  (:mod:`nxtsim.learning.fixedpoint`: FP = 10000, 32-bit wrap-around, truncating division; every
  overflow is recorded with the step and the cell, never saturated). The target uses
  V(s') = max_a Q(s', a) for Q-learning, or Q(s', a_next) for SARSA (the on-policy variant).
* After updating Q(s, a): V(s) = max_a Q(s, .); Policy(s) stays if it still attains that maximum,
  otherwise it becomes the lowest-numbered action attaining it.
* alpha comes from an :class:`AlphaSchedule` (constant 0.02 as Table 3, 1/k per cell as eq. (9),
  or a decreasing profile as section 4.4.3 discusses).
* Exploration (section 4.4.2 and 5.2.4) is epsilon-greedy (30 %), greedy only, or wander-3's variant
  where, when exploring, 60 % of the time the least-explored action of the state is taken.

This is the run loop's learner (plain Python: the run loop does not import numba) and the readable
view of the compiled learner core (:mod:`nxtsim.learning.core`), which the batch and model learners
run; tests/learning/test_learner_core.py keeps the two equal in every combination of the options.

States and actions are 1-based at this API (s1.., a1.., as the paper numbers them); the tables
are 0-based Python lists inside (a handful of numbers: plain Python beats numpy per step), shown as
numpy arrays by the properties. The random stream is counter-based
(:mod:`nxtsim.learning.streams`), so that the vectorised learner (:mod:`nxtsim.analysis.vectorised`)
computes it in bulk and still reproduces it exactly: selection ``k`` (0-based, counting every call
of :meth:`Learner.select_action`) reads word ``k`` of the learner's stream, used or not, as three
uniforms (u0, u1, u2): explore if ``u0 < epsilon``; take the least-explored action if also
``u1 < least_explored``; otherwise the uniform action ``floor(u2 * n_actions) + 1``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from nxtsim.errors import RunError
from nxtsim.learning.exploration import (  # re-exported: the learner's public API
    EXPLOIT,
    EXPLORE,
    LEAST_EXPLORED,
    EpsilonGreedy,
    Exploration,
    Greedy,
    LeastExplored,
    choose_action,
    exploration_from_dict,
)
from nxtsim.learning.fixedpoint import (
    FP_DEFAULT,
    LONG_BITS,
    q_update_fixed,
    q_update_float,
    to_fixed,
)
from nxtsim.learning.record import UpdateRecord
from nxtsim.learning.saved_state import (
    checked_sizes,
    checked_step,
    checked_stream,
    restored,
    saved_table,
)
from nxtsim.learning.schedules import (  # re-exported: the learner's public API
    ALPHA_SCHEDULES,
    AlphaSchedule,
    Constant,
    Decreasing,
    InverseVisits,
    alpha_from_dict,
    alpha_schedule_named,
)
from nxtsim.learning.streams import CounterStream, selection_uniforms

__all__ = [
    "AlphaSchedule",
    "Constant",
    "InverseVisits",
    "Decreasing",
    "Exploration",
    "EpsilonGreedy",
    "LeastExplored",
    "Greedy",
    "UpdateRecord",
    "Learner",
    "alpha_from_dict",
    "ALPHA_SCHEDULES",
    "alpha_schedule_named",
    "exploration_from_dict",
    "choose_action",
    "EXPLOIT",
    "EXPLORE",
    "LEAST_EXPLORED",
]


# --------------------------------------------------------------------------- learner
class Learner:
    """The paper's Q-learner (Fig. 1; eq. (9) in float, eq. (10) in fixed point).

    Parameters: ``n_states``, ``n_actions``; ``alpha`` a number (constant) or an
    :class:`AlphaSchedule`; ``gamma``; ``exploration``; ``arithmetic`` ``"fixed"`` (default, as on
    the brick) or ``"float"``; ``fp`` and ``bits`` of the fixed point; ``initial_policy`` one
    1-based action or one per state; ``algorithm`` ``"q"`` or ``"sarsa"``; ``rng`` the only
    source of randomness: a :class:`~nxtsim.learning.streams.CounterStream`, an integer key, or a
    ``numpy.random.Generator`` from which one 64-bit key is drawn (the run loop passes the run's
    learner generator, so the key is a function of the run's seed).
    """

    def __init__(
        self,
        n_states: int,
        n_actions: int,
        *,
        alpha: float | AlphaSchedule = 0.02,
        gamma: float = 0.9,
        exploration: Exploration | None = None,
        arithmetic: str = "fixed",
        fp: int = FP_DEFAULT,
        bits: int = LONG_BITS,
        initial_policy: int | Sequence[int] = 1,
        algorithm: str = "q",
        rng: CounterStream | int | np.random.Generator | None = None,
    ):
        _check_parameters(n_states, n_actions, arithmetic, algorithm, gamma, fp, bits)
        self.n_states = int(n_states)
        self.n_actions = int(n_actions)
        self.alpha_schedule = alpha_from_dict(alpha)
        self.gamma = float(gamma)
        self.exploration = exploration if exploration is not None else EpsilonGreedy(0.3)
        self.arithmetic = arithmetic
        self.fp = int(fp)
        self.bits = int(bits)
        self.algorithm = algorithm
        self.rng = _stream(rng)
        pol = _initial_policy(initial_policy, self.n_states, self.n_actions)
        self.initial_policy = pol
        self.gamma_fp = to_fixed(self.gamma, self.fp)
        S, A = self.n_states, self.n_actions
        zero = 0 if self.fixed else 0.0
        self._q = [[zero] * A for _ in range(S)]
        self._v = [zero] * S
        self._policy = [a - 1 for a in pol]
        self._policy_shown: np.ndarray | None = None
        self._counts = [[0] * A for _ in range(S)]
        self._freq = [[[0] * S for _ in range(A)] for _ in range(S)]
        self.step = 0
        self.overflow_events: list[dict] = []
        self._r_fixed: dict[float, int] = {}

    # ----------------------------------------------------------------- views
    @property
    def fixed(self) -> bool:
        return self.arithmetic == "fixed"

    @property
    def _dtype(self):
        return np.int64 if self.fixed else np.float64

    @property
    def q(self) -> np.ndarray:
        """Q-matrix (S x A) in reward units, float64 (fixed point divided by FP)."""
        q = np.array(self._q, dtype=self._dtype)
        return q / self.fp if self.fixed else q

    @property
    def q_raw(self) -> np.ndarray:
        """Q-matrix as held: int64 fixed-point integers in fixed mode, float64 otherwise."""
        return np.array(self._q, dtype=self._dtype)

    @property
    def v(self) -> np.ndarray:
        """V (length S) in reward units."""
        v = np.array(self._v, dtype=self._dtype)
        return v / self.fp if self.fixed else v

    @property
    def v_raw(self) -> np.ndarray:
        return np.array(self._v, dtype=self._dtype)

    @property
    def exploration_counts(self) -> np.ndarray:
        """Updates of each (s, a), S x A (the brick's exploration count matrix)."""
        return np.array(self._counts, dtype=np.int64)

    @property
    def frequentist_counts(self) -> np.ndarray:
        """``frequentist_data(s, a, s')``, S x A x S."""
        return np.array(self._freq, dtype=np.int64)

    @property
    def policy(self) -> np.ndarray:
        """The greedy policy, one 1-based action per state."""
        if self._policy_shown is None:  # rebuilt only after a change: the run loop asks each step
            self._policy_shown = np.array(self._policy, dtype=np.int64) + 1
        return self._policy_shown.copy()

    def _check(self, what: str, value, n: int) -> int:
        if type(value) is int and 1 <= value <= n:  # the common case, checked first
            return value - 1
        if (
            isinstance(value, bool)
            or not isinstance(value, (int, np.integer))
            or not 1 <= value <= n
        ):
            raise RunError(f"{what} must be an integer in 1..{n}, got {value!r}")
        return int(value) - 1

    # ----------------------------------------------------------------- Fig. 1
    def select_action(self, s: int) -> tuple[int, str]:
        """Exploitation/exploration strategy for state ``s``; returns (1-based action, label).

        Always reads one word of the stream (see the module docstring)."""
        if type(s) is int and 0 < s <= self.n_states:  # the common case, checked first
            i = s - 1
        else:
            i = self._check("state", s, self.n_states)
        u = selection_uniforms(self.rng.next_word())
        if u[0] >= self.exploration.epsilon:
            return self._policy[i] + 1, EXPLOIT
        return choose_action(u, self.exploration, self._policy[i] + 1, self._counts[i])

    def update(self, s: int, a: int, r: float, sp: int, a_next: int | None = None) -> UpdateRecord:
        """Q(s,a) update of Fig. 1 (eq. 9 or 10), then V(s), Policy(s), counts and alpha."""
        n_s = self.n_states
        if (
            type(s) is int
            and type(a) is int
            and type(sp) is int
            and 0 < s <= n_s
            and 0 < sp <= n_s
            and 0 < a <= self.n_actions
        ):  # fmt: skip - the common case, checked at once
            i, j, k = s - 1, a - 1, sp - 1
        else:
            i = self._check("state", s, n_s)
            j = self._check("action", a, self.n_actions)
            k = self._check("next state", sp, n_s)
        if self.algorithm == "sarsa":
            if a_next is None:
                raise RunError("SARSA needs the next action a_next in update()")
            target = self._q[k][self._check("next action", a_next, self.n_actions)]
        else:
            target = self._v[k]
        r = float(r)
        if not math.isfinite(r):
            raise RunError(f"reward must be a finite number, got {r!r}")
        step = self.step = self.step + 1
        counts = self._counts[i]
        visits = counts[j] = counts[j] + 1
        self._freq[i][j][k] += 1
        row = self._q[i]
        before = row[:]
        events: list[dict] = []
        fp = self.fp
        fixed = self.arithmetic == "fixed"
        if fixed:
            alpha_fp = self.alpha_schedule.alpha_fixed(step, visits, fp)
            r_fp = self._r_fixed.get(r)
            if r_fp is None:  # the rewards of a controller are few: convert each once
                r_fp = self._r_fixed[r] = to_fixed(r, fp)
            new, ov = q_update_fixed(row[j], r_fp, target, alpha_fp, self.gamma_fp, fp, self.bits)
            alpha_used = alpha_fp / fp
            if ov:
                events = [
                    {"step": step, "state": i + 1, "action": j + 1, **o.as_dict()} for o in ov
                ]
                self.overflow_events.extend(events)
        else:
            alpha_used = self.alpha_schedule.alpha(step, visits)
            new = q_update_float(row[j], r, target, alpha_used, self.gamma)
        row[j] = new
        best = max(row)
        self._v[i] = best
        greedy = self._policy[i]
        changed = False
        if row[greedy] != best:
            self._policy[i] = row.index(best)  # the lowest-numbered action attaining the max
            self._policy_shown = None
            changed = self._policy[i] != greedy
        return UpdateRecord(step, i + 1, j + 1, r, k + 1, a_next, before, row[:], alpha_used,
                            events, fp if fixed else None, changed)  # fmt: skip

    # ----------------------------------------------------------------- checkpoints
    def config(self) -> dict:
        """The constructor parameters, JSON-able."""
        return {
            "n_states": self.n_states,
            "n_actions": self.n_actions,
            "alpha": self.alpha_schedule.to_dict(),
            "gamma": self.gamma,
            "exploration": self.exploration.to_dict(),
            "arithmetic": self.arithmetic,
            "fp": self.fp,
            "bits": self.bits,
            "initial_policy": list(self.initial_policy),
            "algorithm": self.algorithm,
        }

    def state_dict(self) -> dict:
        """Everything needed to resume bit for bit (including the generator's state), JSON-able."""
        return {
            "config": self.config(),
            "q": [list(row) for row in self._q],
            "v": list(self._v),
            "policy": self.policy.tolist(),
            "exploration_counts": self.exploration_counts.tolist(),
            "frequentist_counts": self.frequentist_counts.tolist(),
            "step": self.step,
            "overflow_events": [dict(e) for e in self.overflow_events],
            "rng": self.rng.state(),
        }

    @classmethod
    def from_state_dict(cls, d: dict) -> Learner:
        """The learner a :meth:`state_dict` describes; a RunError names the field that is
        missing, of the wrong kind or out of range (:mod:`~nxtsim.learning.saved_state`)."""
        if not isinstance(d, dict):
            raise RunError(f"the learner must be a JSON object (its saved state), not {d!r:.40}")
        cfg = restored("config", lambda: dict(d["config"]))
        st = restored("rng", lambda: d["rng"])
        if not isinstance(st, dict) or "key" not in st:
            raise RunError(
                "learner checkpoint holds a numpy generator state, written by an nxtsim "
                "before the counter-based streams; it cannot be resumed (start a new run)"
            )
        n_states, n_actions = restored("config", lambda: checked_sizes(cfg, d))
        cfg["exploration"] = restored("config", lambda: exploration_from_dict(cfg["exploration"]))
        cfg["alpha"] = restored("config", lambda: alpha_from_dict(cfg["alpha"]))
        rng = restored("rng", lambda: CounterStream.from_state(checked_stream(st)))
        learner = restored("config", lambda: cls(n_states, n_actions, rng=rng, **cfg))
        n_s, n_a, dtype = n_states, n_actions, learner._dtype
        table = {"q": (dtype, (n_s, n_a)), "v": (dtype, (n_s,)), "policy": (np.int64, (n_s,)),
                 "exploration_counts": (np.int64, (n_s, n_a)),
                 "frequentist_counts": (np.int64, (n_s, n_a, n_s))}  # fmt: skip
        saved = {k: saved_table(d, k, t, shape) for k, (t, shape) in table.items()}
        learner._q, learner._v, learner._counts, learner._freq = (
            saved["q"], saved["v"], saved["exploration_counts"], saved["frequentist_counts"])  # fmt: skip
        learner._policy = [p - 1 for p in saved["policy"]]
        learner._policy_shown = None
        learner.step = restored("step", lambda: checked_step(d["step"]))
        learner.overflow_events = restored(
            "overflow_events", lambda: [dict(e) for e in d.get("overflow_events", [])]
        )
        return learner


def _check_parameters(n_states, n_actions, arithmetic, algorithm, gamma, fp, bits) -> None:
    """A RunError naming the first of the learner's parameters that is out of range."""
    if int(n_states) < 1 or int(n_actions) < 1:
        raise RunError(f"n_states and n_actions must be >= 1, got {n_states}, {n_actions}")
    if arithmetic not in ("fixed", "float"):
        raise RunError(f"arithmetic must be 'fixed' or 'float', got {arithmetic!r}")
    if algorithm not in ("q", "sarsa"):
        raise RunError(f"algorithm must be 'q' or 'sarsa', got {algorithm!r}")
    if not 0.0 <= float(gamma) < 1.0:
        raise RunError(f"gamma must be in [0, 1), got {gamma!r}")
    if int(fp) < 1 or not 2 <= int(bits) <= 64:
        raise RunError(f"fp must be >= 1 and bits in 2..64, got fp={fp!r}, bits={bits!r}")


def _stream(rng) -> CounterStream:
    """The learner's random stream from a CounterStream, an integer key or a Generator (one
    64-bit key drawn from it)."""
    if isinstance(rng, CounterStream):
        return rng
    if isinstance(rng, (int, np.integer)) and not isinstance(rng, bool):
        return CounterStream(int(rng))
    if rng is None or isinstance(rng, np.random.Generator):
        return CounterStream.from_generator(rng or np.random.default_rng())
    raise RunError(f"rng must be a CounterStream, an integer key or a Generator, got {rng!r}")


def _initial_policy(initial_policy, n_states: int, n_actions: int) -> list[int]:
    """The 1-based initial policy of every state (one action, or one per state), checked."""
    if isinstance(initial_policy, (int, np.integer)):
        pol = [int(initial_policy)] * n_states
    else:
        pol = [int(a) for a in initial_policy]
    if len(pol) != n_states or not all(1 <= a <= n_actions for a in pol):
        raise RunError(
            f"initial_policy must be one action in 1..{n_actions} or one per state "
            f"({n_states}), got {initial_policy!r}"
        )
    return pol
