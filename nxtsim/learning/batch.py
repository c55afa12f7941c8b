"""N learners of one configuration, chosen for and updated together: one array operation a step.

:class:`BatchLearner` holds the tables of N scalar :class:`~nxtsim.learning.qlearning.Learner`s
(same parameters, each its own random stream) in arrays, and does Fig. 1's choice and update for
all N at once with the compiled pieces of :mod:`nxtsim.learning.kernels`. Learner n reads word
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
from nxtsim.learning.fixedpoint import q_update_fixed_terms, to_fixed
from nxtsim.learning.kernels import (
    KIND_EXPLOIT,
    KIND_EXPLORE,
    choose,
    field_threshold,
    greedy_after,
    stream_word,
    update_fixed,
    update_float,
)
from nxtsim.learning.qlearning import (
    EXPLOIT,
    EXPLORE,
    LEAST_EXPLORED,
    InverseVisits,
    Learner,
)

__all__ = ["BatchLearner"]

KIND_LABELS = {KIND_EXPLOIT: EXPLOIT, KIND_EXPLORE: EXPLORE}  # else LEAST_EXPLORED


@njit(cache=True)
def _select(keys, position, policy, counts, s, e0, e1, out_a, out_kind):
    """Choose for every learner n in state ``s[n]`` (0-based), reading word ``position[n]``."""
    N, A = counts.shape[0], counts.shape[2]
    flat = counts.reshape(-1)
    for n in range(N):
        out_a[n], out_kind[n] = choose(stream_word(keys[n], position[n]), policy[n, s[n]], flat,
                                       (n * counts.shape[1] + s[n]) * A, e0, e1, A)  # fmt: skip
        position[n] += 1


@njit(cache=True)
def _update(Qi, Qf, V_i, V_f, policy, counts, freq, s, a, sp, a_next, sarsa, r_i, r_f, fixed,
            alpha_i, alpha_f, inverse_visits, gamma_fp, gamma, fp, bits, out_alpha, out_ov,
            out_changed, out_fixed, out_float):  # fmt: skip
    """Eq. (10) or (9) for every learner n on (s[n], a[n], r[n], sp[n]) (0-based), then V(s),
    Policy(s), the counts; the alpha used, the overflow count and whether Policy(s) moved; and
    Q(s, a) before, the target and Q(s, a) after (fixed point: ``out_fixed[:, n]``) or Q(s, a)
    after (float: ``out_float[n]``)."""
    N, A = counts.shape[0], counts.shape[2]
    qi, qf = Qi.reshape(-1), Qf.reshape(-1)
    for n in range(N):
        si, ai, ki = s[n], a[n], sp[n]
        visits = counts[n, si, ai] + 1
        counts[n, si, ai] = visits
        freq[n, si, ai, ki] += 1
        base = (n * counts.shape[1] + si) * A
        if fixed:
            al = fp // visits if inverse_visits else alpha_i
            target = Qi[n, ki, a_next[n]] if sarsa else V_i[n, ki]
            out_fixed[0, n], out_fixed[1, n] = Qi[n, si, ai], target
            new, ov = update_fixed(Qi[n, si, ai], r_i[n], target, al, gamma_fp, fp, bits)
            Qi[n, si, ai] = out_fixed[2, n] = new
            V_i[n, si], p = greedy_after(qi, base, A, policy[n, si])
            out_alpha[n] = al / fp
            out_ov[n] = ov
        else:
            alf = 1.0 / visits if inverse_visits else alpha_f
            target_f = Qf[n, ki, a_next[n]] if sarsa else V_f[n, ki]
            Qf[n, si, ai] = out_float[n] = update_float(Qf[n, si, ai], r_f[n], target_f, alf,
                                                         gamma)  # fmt: skip
            V_f[n, si], p = greedy_after(qf, base, A, policy[n, si])
            out_alpha[n] = alf
        out_changed[n] = p != policy[n, si]
        policy[n, si] = p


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
        ex = first.exploration
        self.e0, self.e1 = field_threshold(ex.epsilon), field_threshold(ex.least_explored)
        self.inverse = isinstance(first.alpha_schedule, InverseVisits)
        self._dummy = np.zeros((1, self.S, self.A), dtype=np.float64 if self.fixed else np.int64)
        self._dummy_v = np.zeros((1, self.S), dtype=self._dummy.dtype)
        self._r_fixed: dict[float, int] = {}
        self._zeros = np.zeros(self.n, dtype=np.int64)  # read only: the unused int arguments

    def select(self, s: np.ndarray) -> tuple[np.ndarray, list[str]]:
        """(1-based actions, strategy labels) for the learners in states ``s`` (1-based)."""
        a = np.empty(self.n, dtype=np.int64)
        kind = np.empty(self.n, dtype=np.int64)
        _select(self.keys, self.position, self.policy, self.counts, np.asarray(s, dtype=np.int64)
                - 1, self.e0, self.e1, a, kind)  # fmt: skip
        return a + 1, [KIND_LABELS.get(k, LEAST_EXPLORED) for k in kind.tolist()]

    def update(self, s, a, r, sp, a_next=None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Fig. 1's update of every learner; returns (alpha used, Q(s, a) after in reward units,
        whether Policy(s) changed), one entry per learner."""
        n = self.n
        s0, a0, sp0 = (np.asarray(x, dtype=np.int64) - 1 for x in (s, a, sp))
        sarsa = self.algorithm == "sarsa"
        if sarsa and a_next is None:
            raise RunError("SARSA needs the next actions a_next in update()")
        an0 = np.asarray(a_next, dtype=np.int64) - 1 if sarsa else self._zeros
        r_f = np.asarray(r, dtype=np.float64)
        self.step += 1
        sched = self.template.alpha_schedule
        alpha_i = 0 if self.inverse or not self.fixed else sched.alpha_fixed(self.step, 1, self.fp)
        alpha_f = 0.0 if self.inverse or self.fixed else sched.alpha(self.step, 1)
        r_i = (np.array([self._to_fixed(x) for x in r_f.tolist()], dtype=np.int64) if self.fixed
               else self._zeros)  # fmt: skip
        out_alpha, out_ov = np.empty(n), np.zeros(n, dtype=np.int64)
        changed = np.empty(n, dtype=np.bool_)
        out_fixed, out_float = np.empty((3, n), dtype=np.int64), np.empty(n)
        Qi, Qf = (self.Q, self._dummy) if self.fixed else (self._dummy, self.Q)
        Vi, Vf = (self.V, self._dummy_v) if self.fixed else (self._dummy_v, self.V)
        _update(Qi, Qf, Vi, Vf, self.policy, self.counts, self.freq, s0, a0, sp0, an0, sarsa, r_i,
                r_f, self.fixed, alpha_i, alpha_f, self.inverse, self.template.gamma_fp,
                self.template.gamma, self.fp, self.template.bits, out_alpha, out_ov, changed,
                out_fixed, out_float)  # fmt: skip
        if not self.fixed:
            return out_alpha, out_float, changed
        for k in np.flatnonzero(out_ov):  # rare: the events in the scalar learner's words
            self._record_overflows(int(k), int(out_fixed[0, k]), int(out_fixed[1, k]),
                                   int(r_i[k]), s0, a0)  # fmt: skip
        return out_alpha, out_fixed[2] / self.fp, changed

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
