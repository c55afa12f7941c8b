"""N learners of one configuration, chosen for and updated together: one array operation a step.

:class:`BatchLearner` holds the tables of N scalar :class:`~nxtsim.learning.qlearning.Learner`s
(same parameters, each its own random stream) in arrays, and does Fig. 1's choice and update for
all N at once with the compiled learner core (:mod:`nxtsim.learning.core`). Learner n reads word
``position[n]`` of its own stream per choice, exactly as the scalar learner reads its own, and the
update is eq. (10) or (9) with the scalar rules for V(s), Policy(s), the visit counts and the
alpha schedule; so learner n is bit for bit the scalar learner it was built from (the tests
run both side by side). :meth:`BatchLearner.learner` gives learner n back as a scalar Learner (for
the summary, the Octave log or a checkpoint). The batched physics runs
(:mod:`nxtsim.runner.batch`) and the vector Gymnasium environment use it.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numba import njit

from nxtsim.errors import RunError
from nxtsim.learning.core import (
    KIND_EXPLOIT,
    KIND_EXPLORE,
    LearnerParams,
    choose,
    learner_params,
    params_record,
    stream_word,
    update_fixed,
    update_float,
)
from nxtsim.learning.fixedpoint import q_update_fixed_terms, to_fixed
from nxtsim.learning.qlearning import (
    EXPLOIT,
    EXPLORE,
    LEAST_EXPLORED,
    Learner,
)

__all__ = ["BatchLearner", "TRANSITION", "OUTCOME"]

KIND_LABELS = {KIND_EXPLOIT: EXPLOIT, KIND_EXPLORE: EXPLORE}  # else LEAST_EXPLORED

# The kernels below run once per step of a batch, so their data are numpy structured arrays (numba
# reads a structured array's type in a few hundred nanoseconds; a named tuple costs microseconds).
#: one step of one learner: (s, a, r, s', a_next), 0-based, the reward in fixed point and in float
TRANSITION = np.dtype([("s", np.int64), ("a", np.int64), ("sp", np.int64), ("a_next", np.int64),
                       ("r_fp", np.int64), ("r", np.float64)])  # fmt: skip
#: what one update did to one learner (see nxtsim.learning.core.CellUpdate)
OUTCOME = np.dtype([("alpha", np.float64), ("overflows", np.int64), ("changed", np.bool_),
                    ("q_before_fp", np.int64), ("target_fp", np.int64), ("q_after", np.float64)])  # fmt: skip


@njit(cache=True)
def _select(key, position, policy, counts, params, s, action, kind):
    """Choose for every learner n in state ``s[n]`` (0-based), reading word ``position[n]`` of
    its stream ``key[n]``: ``action[n]``, ``kind[n]``."""
    par = params[0]
    S, A = par.n_states, par.n_actions
    for n in range(s.shape[0]):
        word = stream_word(key[n], position[n])
        action[n], kind[n] = choose(word, policy[n * S + s[n]], counts, (n * S + s[n]) * A, par)
        position[n] += 1


@njit(cache=True)
def _update(q_fp, v_fp, q, v, counts, policy, freq, params, steps, alpha_fp, alpha, out):
    """Fig. 1's update (:func:`~nxtsim.learning.core.update_fixed` or ``update_float``, on the
    arithmetic's flat Q and V; the other's are dummies) of every learner n on its transition ``steps[n]``, with the step's
    alpha, and its frequentist counts ``freq`` (flat, ``((n * S + s) * A + a) * S + s'``);
    fills ``out[n]``."""
    par = params[0]
    S, A = par.n_states, par.n_actions
    for n in range(steps.shape[0]):
        st = steps[n]
        s, a, sp = st.s, st.a, st.sp
        freq[((n * S + s) * A + a) * S + sp] += 1
        if par.fixed:
            done = update_fixed(q_fp, v_fp, counts, policy, par, n, s, a, sp, st.a_next, st.r_fp,
                                alpha_fp)  # fmt: skip
            q_after = done.q_after_fp / par.fp
        else:
            done = update_float(q, v, counts, policy, par, n, s, a, sp, st.a_next, st.r, alpha)
            q_after = done.q_after
        o = out[n]
        o.alpha, o.overflows, o.q_after = done.alpha, done.overflows, q_after
        o.changed = done.policy_after != done.policy_before
        o.q_before_fp, o.target_fp = done.q_before_fp, done.target_fp


class BatchLearner:
    """The learners ``learners`` (same configuration, fresh or resumed at the same step) as one.

    ``select(s)`` and ``update(s, a, r, sp, a_next)`` take and return arrays of 1-based states and
    actions, one entry per learner; :meth:`learner` returns learner n as a scalar Learner."""

    def __init__(self, learners: Sequence[Learner]):
        if not learners:
            raise RunError("a batch needs at least one learner")
        first = learners[0]
        if any(ln.config() != first.config() or ln.step != first.step for ln in learners):
            raise RunError("the learners of a batch must share their parameters and step")
        self.template = first
        self.n, self.S, self.A = len(learners), first.n_states, first.n_actions
        self.fixed, self.fp, self.algorithm = first.fixed, first.fp, first.algorithm
        self.step = first.step
        dtype = np.int64 if self.fixed else np.float64
        shape = (self.n, self.S, self.A)
        self.Q = np.array([ln.q_raw for ln in learners], dtype=dtype).reshape(shape)
        self.V = np.array([ln.v_raw for ln in learners], dtype=dtype).reshape(self.n, self.S)
        self.policy = np.array([ln.policy for ln in learners], dtype=np.int64) - 1
        self.counts = np.array([ln.exploration_counts for ln in learners], dtype=np.int64)
        self.freq = np.array([ln.frequentist_counts for ln in learners], dtype=np.int64)
        self.keys = np.array([ln.rng.key for ln in learners], dtype=np.uint64)
        self.position = np.array([ln.rng.position for ln in learners], dtype=np.int64)
        self.overflow_events = [list(ln.overflow_events) for ln in learners]
        self.par: LearnerParams = learner_params(first)
        self._params = params_record(self.par)
        dummy = np.zeros(1, dtype=np.float64 if self.fixed else np.int64)  # the other arithmetic
        q, v = self.Q.reshape(-1), self.V.reshape(-1)
        fixed_qv, float_qv = ((q, v), (dummy, dummy)) if self.fixed else ((dummy, dummy), (q, v))
        self._flat = (*fixed_qv, *float_qv, self.counts.reshape(-1), self.policy.reshape(-1))
        self._r_fixed: dict[float, int] = {}

    def select(self, s: np.ndarray) -> tuple[np.ndarray, list[str]]:
        """(1-based actions, strategy labels) for the learners in states ``s`` (1-based)."""
        a = np.empty(self.n, dtype=np.int64)
        kind = np.empty(self.n, dtype=np.int64)
        s0 = np.asarray(s, dtype=np.int64) - 1
        counts, policy = self._flat[4:]
        _select(self.keys, self.position, policy, counts, self._params, s0, a, kind)
        return a + 1, [KIND_LABELS.get(k, LEAST_EXPLORED) for k in kind.tolist()]

    def update(self, s, a, r, sp, a_next=None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Fig. 1's update of every learner; returns (alpha used, Q(s, a) after in reward units,
        whether Policy(s) changed), one entry per learner."""
        steps = np.empty(self.n, dtype=TRANSITION)
        steps["s"], steps["a"], steps["sp"] = s, a, sp
        steps["s"] -= 1
        steps["a"] -= 1
        steps["sp"] -= 1
        if self.par.sarsa:
            if a_next is None:
                raise RunError("SARSA needs the next actions a_next in update()")
            steps["a_next"] = np.asarray(a_next, dtype=np.int64) - 1
        else:
            steps["a_next"] = 0
        steps["r"] = r
        steps["r_fp"] = [self._to_fixed(x) for x in steps["r"].tolist()] if self.fixed else 0
        self.step += 1
        sched, inverse = self.template.alpha_schedule, self.par.inverse_visits
        alpha_fp = 0 if inverse or not self.fixed else sched.alpha_fixed(self.step, 1, self.fp)
        alpha = 0.0 if inverse or self.fixed else sched.alpha(self.step, 1)
        out = np.empty(self.n, dtype=OUTCOME)
        _update(*self._flat, self.freq.reshape(-1), self._params, steps, alpha_fp, alpha, out)
        for k in np.flatnonzero(out["overflows"]):  # rare: the events in the scalar learner's words
            self._record_overflows(int(k), out[k], steps[k])
        return out["alpha"], out["q_after"], out["changed"]

    def _to_fixed(self, r: float) -> int:
        got = self._r_fixed.get(r)
        if got is None:
            got = self._r_fixed[r] = to_fixed(r, self.fp)
        return got

    def _record_overflows(self, n: int, outcome, step) -> None:
        si, ai = int(step["s"]), int(step["a"])
        visits = int(self.counts[n, si, ai])
        al = self.template.alpha_schedule.alpha_fixed(self.step, visits, self.fp)
        _, events, _ = q_update_fixed_terms(int(outcome["q_before_fp"]), int(step["r_fp"]),
                                            int(outcome["target_fp"]), al,
                                            self.template.gamma_fp, self.fp, self.template.bits)  # fmt: skip
        self.overflow_events[n].extend(
            {"step": self.step, "state": si + 1, "action": ai + 1, **o.as_dict()} for o in events
        )

    def policy_of(self, n: int) -> list[int]:
        """Learner n's greedy policy (1-based actions)."""
        return (self.policy[n] + 1).tolist()

    def learner(self, n: int) -> Learner:
        """Learner n as a scalar :class:`Learner` (its tables, stream position and step)."""
        rng = {"kind": "splitmix64-counter", "key": int(self.keys[n]),
               "position": int(self.position[n])}  # fmt: skip
        return Learner.from_state_dict({
            "config": self.template.config(), "q": self.Q[n].tolist(), "v": self.V[n].tolist(),
            "policy": self.policy_of(n), "exploration_counts": self.counts[n].tolist(),
            "frequentist_counts": self.freq[n].tolist(), "step": self.step,
            "overflow_events": self.overflow_events[n], "rng": rng,
        })  # fmt: skip
