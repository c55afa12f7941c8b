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
from typing import NamedTuple

import numpy as np
from numba import njit

from nxtsim.errors import RunError
from nxtsim.learning.core import (
    KIND_EXPLOIT,
    KIND_EXPLORE,
    LearnerParams,
    Tables,
    choose,
    learner_params,
    stream_word,
    update_cell,
)
from nxtsim.learning.fixedpoint import q_update_fixed_terms, to_fixed
from nxtsim.learning.qlearning import (
    EXPLOIT,
    EXPLORE,
    LEAST_EXPLORED,
    Learner,
)

__all__ = ["BatchLearner", "Streams", "Transitions", "Outcomes"]

KIND_LABELS = {KIND_EXPLOIT: EXPLOIT, KIND_EXPLORE: EXPLORE}  # else LEAST_EXPLORED


class Streams(NamedTuple):
    """The learners' selection streams: learner n reads word ``position[n]`` of ``key[n]``."""

    key: np.ndarray  # uint64
    position: np.ndarray  # int64, advanced by one per choice


class Transitions(NamedTuple):
    """One step's (s, a, r, s', a_next) of every learner (0-based states and actions)."""

    s: np.ndarray
    a: np.ndarray
    r_fp: np.ndarray  # int64, the reward in fixed point (unused in float)
    r: np.ndarray  # float64, the reward in reward units
    sp: np.ndarray
    a_next: np.ndarray  # SARSA's next actions (unused in Q-learning)


class Outcomes(NamedTuple):
    """What one update did, per learner (see :class:`~nxtsim.learning.core.CellUpdate`)."""

    alpha: np.ndarray  # float64, the alpha used
    overflows: np.ndarray  # int64
    changed: np.ndarray  # bool, whether Policy(s) moved
    q_before_fp: np.ndarray  # int64 (fixed point only)
    target_fp: np.ndarray  # int64 (fixed point only)
    q_after: np.ndarray  # float64, Q(s, a) after in reward units


@njit(cache=True)
def _select(streams, tab, par, s, action, kind):
    """Choose for every learner n in state ``s[n]`` (0-based): ``action[n]``, ``kind[n]``."""
    S, A = par.n_states, par.n_actions
    for n in range(s.shape[0]):
        word = stream_word(streams.key[n], streams.position[n])
        action[n], kind[n] = choose(word, tab.policy[n * S + s[n]], tab.counts,
                                    (n * S + s[n]) * A, par)  # fmt: skip
        streams.position[n] += 1


@njit(cache=True)
def _update(tab, freq, par, step, alpha_fp, alpha, out):
    """Fig. 1's update (:func:`~nxtsim.learning.core.update_cell`) of every learner n on its
    transition ``step`` (0-based), with the step's alpha, and the frequentist counts ``freq``
    (flat, ``((n * S + s) * A + a) * S + s'``); fills ``out``."""
    S, A = par.n_states, par.n_actions
    for n in range(step.s.shape[0]):
        s, a, sp = step.s[n], step.a[n], step.sp[n]
        freq[((n * S + s) * A + a) * S + sp] += 1
        done = update_cell(tab, par, n, s, a, sp, step.a_next[n], step.r_fp[n], step.r[n],
                           alpha_fp, alpha)  # fmt: skip
        out.alpha[n], out.overflows[n] = done.alpha, done.overflows
        out.changed[n] = done.policy_after != done.policy_before
        out.q_before_fp[n], out.target_fp[n] = done.q_before_fp, done.target_fp
        out.q_after[n] = done.q_after_fp / par.fp if par.fixed else done.q_after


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
        self.streams = Streams(self.keys, self.position)
        dummy = np.zeros(1, dtype=np.float64 if self.fixed else np.int64)  # the other arithmetic
        flat_q, flat_v = self.Q.reshape(-1), self.V.reshape(-1)
        q_fp, q = (flat_q, dummy) if self.fixed else (dummy, flat_q)
        v_fp, v = (flat_v, dummy) if self.fixed else (dummy, flat_v)
        self.tables = Tables(q_fp, q, v_fp, v, self.policy.reshape(-1), self.counts.reshape(-1))
        self._r_fixed: dict[float, int] = {}
        self._zeros = np.zeros(self.n, dtype=np.int64)  # read only: the unused int arguments

    def select(self, s: np.ndarray) -> tuple[np.ndarray, list[str]]:
        """(1-based actions, strategy labels) for the learners in states ``s`` (1-based)."""
        a = np.empty(self.n, dtype=np.int64)
        kind = np.empty(self.n, dtype=np.int64)
        s0 = np.asarray(s, dtype=np.int64) - 1
        _select(self.streams, self.tables, self.par, s0, a, kind)
        return a + 1, [KIND_LABELS.get(k, LEAST_EXPLORED) for k in kind.tolist()]

    def update(self, s, a, r, sp, a_next=None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Fig. 1's update of every learner; returns (alpha used, Q(s, a) after in reward units,
        whether Policy(s) changed), one entry per learner."""
        n, sarsa = self.n, self.par.sarsa
        s0, a0, sp0 = (np.asarray(x, dtype=np.int64) - 1 for x in (s, a, sp))
        if sarsa and a_next is None:
            raise RunError("SARSA needs the next actions a_next in update()")
        an0 = np.asarray(a_next, dtype=np.int64) - 1 if sarsa else self._zeros
        r_f = np.asarray(r, dtype=np.float64)
        r_i = (np.array([self._to_fixed(x) for x in r_f.tolist()], dtype=np.int64) if self.fixed
               else self._zeros)  # fmt: skip
        self.step += 1
        sched, inverse = self.template.alpha_schedule, self.par.inverse_visits
        alpha_fp = 0 if inverse or not self.fixed else sched.alpha_fixed(self.step, 1, self.fp)
        alpha = 0.0 if inverse or self.fixed else sched.alpha(self.step, 1)
        out = Outcomes(np.empty(n), np.zeros(n, dtype=np.int64), np.empty(n, dtype=np.bool_),
                       np.zeros(n, dtype=np.int64), np.zeros(n, dtype=np.int64), np.empty(n))  # fmt: skip
        step = Transitions(s0, a0, r_i, r_f, sp0, an0)
        _update(self.tables, self.freq.reshape(-1), self.par, step, alpha_fp, alpha, out)
        for k in np.flatnonzero(out.overflows):  # rare: the events in the scalar learner's words
            self._record_overflows(int(k), int(out.q_before_fp[k]), int(out.target_fp[k]),
                                   int(r_i[k]), s0, a0)  # fmt: skip
        return out.alpha, out.q_after, out.changed

    def _to_fixed(self, r: float) -> int:
        got = self._r_fixed.get(r)
        if got is None:
            got = self._r_fixed[r] = to_fixed(r, self.fp)
        return got

    def _record_overflows(self, n, q_before, target, r_fp, s0, a0) -> None:
        si, ai = int(s0[n]), int(a0[n])
        visits = int(self.counts[n, si, ai])
        al = self.template.alpha_schedule.alpha_fixed(self.step, visits, self.fp)
        _, events, _ = q_update_fixed_terms(q_before, r_fp, target, al,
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
