"""Many independent Q-learners on a model, run at once by a compiled loop (one learner per row).

This is the paper's off-line simulation (section 4.4) done for thousands of seeds at a time: each
learner runs Fig. 1 on a :class:`~nxtsim.analysis.model.FrequentistModel`, in float (eq. 9) or in
the brick's bit-exact fixed point (eq. 10: two's-complement wrap to ``bits`` bits, division
truncating toward zero, every overflowed intermediate counted), with the same exploration
strategies, alpha schedules and SARSA variant as the scalar :class:`~nxtsim.learning.qlearning.Learner`.

**Random streams.** Learner ``i`` of a run with base ``seed`` owns two counter-based streams
(:mod:`nxtsim.learning.streams`): the selection stream ``stream_keys(seed, i, 0)``, read one word
per selection exactly as the scalar learner reads its own, and the model stream
``stream_keys(seed, i, 1)``: word 0 for the start state (unused when one is given), word t for
the s' of step t. A word is a pure function of its key and index, so learner i is the same
whatever runs beside it, and equals :func:`simulate_scalar` (the scalar Learner fed the same
streams) bit for bit in fixed point and exactly in float; the tests prove both.

**The model step.** s' is the number of entries of the cumulative row ``cumsum(T(s, a, .))`` that
are <= u (clipped to the last state); the reward is the model's mean R(s, a, s') (its spread is not
sampled), converted with :func:`~nxtsim.learning.fixedpoint.to_fixed` in fixed point.

**Speed.** The loop over learners and steps is compiled by numba
(:func:`nxtsim.analysis.vector_kernel.run_model`): a learner's tables stay in the cache and every
word of its streams is computed where it is used, so a Q-update costs a few nanoseconds. Fixed-point
Q-learning with alpha a function of the step (the common configuration, and ``nxtsim bench``'s
``model_q_updates_per_s``) runs in a loop of its own,
:func:`~nxtsim.analysis.vector_kernel.run_model_fixed_q`, about twice as fast, with the same
outputs bit for bit (``specialised=False`` runs everything through the general loop).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from nxtsim.analysis import vector_kernel
from nxtsim.analysis.model import FrequentistModel
from nxtsim.analysis.vector_fixed_q import run_model_fixed_q
from nxtsim.errors import ModelError
from nxtsim.learning.core import Tables, learner_params, overflow_free
from nxtsim.learning.fixedpoint import LONG_BITS, to_fixed
from nxtsim.learning.qlearning import (
    AlphaSchedule,
    Constant,
    InverseVisits,
    Learner,
)
from nxtsim.learning.streams import CounterStream, stream_keys, word_uniform

__all__ = [
    "LEARNER_PARAMETERS",
    "learner_streams",
    "simulate_scalar",
    "run_vectorised",
    "VectorResult",
]

SELECTION, MODEL = 0, 1  # the purposes of a learner's two streams (the last part of their keys)


def learner_streams(seed: int, i: int) -> tuple[CounterStream, CounterStream]:
    """(selection, model) streams of learner ``i`` under base ``seed``."""
    return (
        CounterStream(int(stream_keys(seed, i, SELECTION)[0])),
        CounterStream(int(stream_keys(seed, i, MODEL)[0])),
    )


# ------------------------------------------------------------------ scalar reference
def _next_state(cum_row: np.ndarray, u: float) -> int:
    return min(int((cum_row <= u).sum()), cum_row.shape[-1] - 1)


def simulate_scalar(
    model: FrequentistModel,
    steps: int,
    *,
    seed: int = 0,
    i: int = 0,
    start_state: int | None = None,
    **learner_kwargs,
) -> Learner:
    """The scalar :class:`Learner` run for ``steps`` steps on ``model`` with learner ``i``'s
    streams: the reference the vectorised learner must equal (and a readable Fig. 1 loop)."""
    sel, trans = learner_streams(seed, i)
    ln = Learner(model.n_states, model.n_actions, rng=sel, **learner_kwargs)
    cum_t = np.cumsum(model.T, axis=2)
    rmean = model.reward_mean
    if start_state is None:
        u = word_uniform(trans.next_word())
        s = _next_state(np.cumsum(model.state_distribution), u) + 1
    else:
        trans.next_word()  # draw 0 belongs to the start state, drawn or not
        s = int(start_state)
    sarsa = ln.algorithm == "sarsa"
    a = ln.select_action(s)[0] if sarsa else None
    for _ in range(steps):
        if not sarsa:
            a = ln.select_action(s)[0]
        sp = _next_state(cum_t[s - 1, a - 1], word_uniform(trans.next_word())) + 1
        r = float(rmean[s - 1, a - 1, sp - 1])
        if sarsa:
            a_next = ln.select_action(sp)[0]
            ln.update(s, a, r, sp, a_next)
            a = a_next
        else:
            ln.update(s, a, r, sp)
        s = sp
    return ln


@dataclass
class VectorResult:
    """Final tables of N learners (row n = learner ``ids[n]``) and, optionally, their curves."""

    ids: np.ndarray  # (N,) learner indices
    arithmetic: str
    fp: int
    q_raw: np.ndarray  # (N, S, A) int64 (fixed) or float64
    v_raw: np.ndarray  # (N, S)
    policy: np.ndarray  # (N, S) 1-based
    exploration_counts: np.ndarray  # (N, S, A)
    overflow_count: np.ndarray  # (N,) overflowed intermediates (scalar: len(overflow_events))
    reward_total: np.ndarray  # (N,) sum of rewards received
    steps: int
    learned_at: np.ndarray | None = None  # (N,) learned_at_step, 0 = never (None in Python)
    final_match: np.ndarray | None = None  # (N,) bool
    curve_steps: np.ndarray | None = None  # (K,) step numbers of the curve points
    curve_match: np.ndarray | None = None  # (N, K) fraction of states with an expected action
    curve_reward: np.ndarray | None = None  # (N, K) mean reward over the window ending there
    extra: dict = field(default_factory=dict)

    @property
    def q(self) -> np.ndarray:
        """Q in reward units, float64 (N, S, A)."""
        return self.q_raw / self.fp if self.arithmetic == "fixed" else self.q_raw

    def learned_at_list(self) -> list[int | None]:
        if self.learned_at is None:
            return [None] * len(self.ids)
        return [int(x) if x > 0 else None for x in self.learned_at]


#: the scalar Learner's parameters that run_vectorised passes on (with the Learner's defaults)
LEARNER_PARAMETERS = ("alpha", "gamma", "exploration", "arithmetic", "fp", "bits",
                      "initial_policy", "algorithm")  # fmt: skip


def run_vectorised(
    model: FrequentistModel,
    steps: int,
    *,
    n_learners: int | None = None,
    ids: Sequence[int] | None = None,
    seed: int = 0,
    start_state: int | None = None,
    expected: Sequence[frozenset[int]] | None = None,
    record_every: int = 0,
    specialised: bool = True,
    **learner,
) -> VectorResult:
    """Run learners ``ids`` (default ``range(n_learners)``) for ``steps`` steps on ``model``.

    ``learner`` holds the parameters of :class:`~nxtsim.learning.qlearning.Learner`
    (:data:`LEARNER_PARAMETERS`: ``alpha``, ``gamma``, ``exploration``, ``arithmetic``, ``fp``,
    ``bits``, ``initial_policy``, ``algorithm``; the Learner's defaults, epsilon-greedy 30 %).
    With ``expected`` (sets of acceptable 1-based actions per state, e.g. value iteration's
    ``policy_sets``) it also tracks, per learner, ``learned_at_step`` and the final match; with
    ``record_every`` > 0 it records learning curves every that many steps.
    ``specialised=False`` runs every configuration through the general loop (the specialised one
    must give the same outputs; the tests check it).
    """
    unknown = sorted(set(learner) - set(LEARNER_PARAMETERS))
    if unknown:
        raise ModelError(f"run_vectorised got unknown parameters {unknown}; the learner's are "
                         f"{', '.join(LEARNER_PARAMETERS)}")  # fmt: skip
    if ids is None:
        if n_learners is None:
            raise ModelError("run_vectorised needs n_learners or ids")
        ids = range(int(n_learners))
    arithmetic, bits = learner.get("arithmetic", "fixed"), learner.get("bits", LONG_BITS)
    if arithmetic not in ("fixed", "float"):
        raise ModelError(f"arithmetic must be 'fixed' or 'float', got {arithmetic!r}")
    if learner.get("algorithm", "q") not in ("q", "sarsa"):
        raise ModelError(f"algorithm must be 'q' or 'sarsa', got {learner['algorithm']!r}")
    if arithmetic == "fixed" and not 2 <= bits <= 32:
        raise ModelError(f"the vectorised fixed point supports bits 2..32, got {bits}")
    # validate the remaining parameters exactly as the scalar learner does
    probe = Learner(model.n_states, model.n_actions, rng=0, **learner)
    ids_arr = np.asarray(list(ids), dtype=np.int64)
    return _run(model, ids_arr, seed, probe, int(steps), start_state, expected,
                int(record_every), bool(specialised))  # fmt: skip


def _alpha_tables(schedule: AlphaSchedule, steps: int, fp: int) -> tuple[np.ndarray, np.ndarray]:
    """alpha of steps 0..steps (entry 0 unused) in fixed point and in float (zeros for the
    schedule that depends on the visits: the core takes 1/k there)."""
    if isinstance(schedule, InverseVisits):
        return np.zeros(steps + 1, dtype=np.int64), np.zeros(steps + 1)
    if isinstance(schedule, Constant):
        return (np.full(steps + 1, schedule.alpha_fixed(1, 1, fp), dtype=np.int64),
                np.full(steps + 1, schedule.alpha(1, 1)))  # fmt: skip
    fixed = [0] + [schedule.alpha_fixed(t, 1, fp) for t in range(1, steps + 1)]
    real = [0.0] + [schedule.alpha(t, 1) for t in range(1, steps + 1)]
    return np.asarray(fixed, dtype=np.int64), np.asarray(real, dtype=np.float64)


def _outputs(N: int, S: int, A: int, fixed: bool, K: int) -> vector_kernel.Outputs:
    """The loops' output arrays (the tables of the other arithmetic are one-entry dummies)."""
    n_fp, n_f = (N, 1) if fixed else (1, N)
    tables = Tables(np.zeros(n_fp * S * A, dtype=np.int64), np.zeros(n_f * S * A),
                    np.zeros(n_fp * S, dtype=np.int64), np.zeros(n_f * S),
                    np.zeros(N * S, dtype=np.int64), np.zeros(N * S * A, dtype=np.int64))  # fmt: skip
    return vector_kernel.Outputs(tables, np.zeros(N, dtype=np.int64), np.zeros(N),
                                 np.zeros(N, dtype=np.int64), np.zeros(N, dtype=np.bool_),
                                 np.zeros((N, K)), np.zeros((N, K)))  # fmt: skip


def _checked(probe: Learner, rtab_i: np.ndarray) -> bool:
    """Whether the fixed-point run needs eq. (10)'s overflow checks (see ``overflow_free``)."""
    sched, fp = probe.alpha_schedule, probe.fp
    al_max = sched.alpha_fixed(1, 1, fp) if isinstance(sched, Constant) else fp
    r_abs = int(np.abs(rtab_i).max()) if rtab_i.size else 0
    return not overflow_free(r_abs, al_max, probe.gamma_fp, fp, probe.bits)


def _model_arrays(model: FrequentistModel, probe: Learner) -> vector_kernel.ModelArrays:
    S, A, fp = model.n_states, model.n_actions, probe.fp
    reward = np.ascontiguousarray(model.reward_mean.reshape(-1), dtype=np.float64)
    reward_fp = np.asarray([to_fixed(x, fp) for x in reward] if probe.fixed else
                           np.zeros(reward.shape[0]), dtype=np.int64)  # fmt: skip
    th = vector_kernel.thresholds(np.cumsum(model.T, axis=2).reshape(S * A, S)[:, : S - 1])
    buckets, shift = vector_kernel.bucket_table(th)
    return vector_kernel.ModelArrays(th.reshape(-1), vector_kernel.thresholds(np.cumsum(
        model.state_distribution)), buckets, shift, reward_fp, reward)  # fmt: skip


def _plan(probe: Learner, seed, ids, steps, start_state, expected, record_every):
    S, A = probe.n_states, probe.n_actions
    alpha_fp, alpha = _alpha_tables(probe.alpha_schedule, steps, probe.fp)
    allowed = np.zeros((S, A), dtype=np.bool_)
    for si, acts in enumerate(expected or ()):
        for a_ in acts:
            allowed[si, int(a_) - 1] = True
    return vector_kernel.RunPlan(
        stream_keys(seed, ids, SELECTION), stream_keys(seed, ids, MODEL), steps,
        -1 if start_state is None else int(start_state) - 1,
        np.asarray(probe.initial_policy, dtype=np.int64) - 1, alpha_fp, alpha, allowed,
        expected is not None, record_every)  # fmt: skip


def _run(model, ids, seed, probe: Learner, steps, start_state, expected, record_every, specialised):
    """Arrange the records of the compiled loops, run one, and wrap its outputs. The loops take
    the learners ``LANES`` at a time: up to ``LANES - 1`` copies of the last one pad them, and
    their rows are dropped."""
    n_real = len(ids)
    ids = np.concatenate([ids, np.repeat(ids[-1:], -n_real % vector_kernel.LANES)])
    N, S, A = len(ids), model.n_states, model.n_actions
    fixed = probe.fixed
    arrays = _model_arrays(model, probe)
    plan = _plan(probe, seed, ids, steps, start_state, expected, record_every)
    K = steps // record_every if record_every > 0 else 0
    out = _outputs(N, S, A, fixed, K)
    par = learner_params(probe, checked=fixed and _checked(probe, arrays.reward_fp))
    exact_sums = steps * int(np.abs(arrays.reward_fp).max()) < 2**53  # integer sums ok
    common = fixed and not par.sarsa and not par.inverse_visits and par.fp_magic != 0
    if specialised and common and exact_sums:  # a loop of its own: the same outputs, faster
        run_model_fixed_q(par, arrays, plan, out)
    else:
        vector_kernel.run_model(par, arrays, plan, out, vector_kernel.lanes_for(S))
    return _result(out, ids[:n_real], probe, steps, plan, (N, S, A), n_real)


def _result(out, ids, probe: Learner, steps, plan, shape, n_real) -> VectorResult:
    N, S, A = shape
    fixed, fp, tab = probe.fixed, probe.fp, out.tables
    q = (tab.q_fp if fixed else tab.q).reshape(N, S, A)[:n_real]
    v = (tab.v_fp if fixed else tab.v).reshape(N, S)[:n_real]
    res = VectorResult(
        ids=ids, arithmetic=probe.arithmetic, fp=fp, q_raw=q, v_raw=v,
        policy=tab.policy.reshape(N, S)[:n_real] + 1,
        exploration_counts=tab.counts.reshape(N, S, A)[:n_real],
        overflow_count=out.overflows[:n_real],
        reward_total=out.reward_sum[:n_real] / fp if fixed else out.reward_sum[:n_real],
        steps=steps,
    )  # fmt: skip
    if plan.track:
        res.learned_at, res.final_match = out.learned_at[:n_real], out.final_ok[:n_real]
    if plan.record_every > 0:
        K = out.curve_reward.shape[1]
        res.curve_steps = np.arange(1, K + 1, dtype=np.int64) * plan.record_every
        res.curve_reward = out.curve_reward[:n_real]
        if plan.track:
            res.curve_match = out.curve_match[:n_real]
    return res
