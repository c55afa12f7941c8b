"""The compiled loops of :mod:`nxtsim.analysis.vectorised`: N learners on a model, one after another.

Learner by learner (its Q-table stays in the cache), step by step, :func:`run_model` does what
:func:`~nxtsim.analysis.vectorised.simulate_scalar` does, with the learner core
(:mod:`nxtsim.learning.core`: the choice, eq. (10) or (9), V and Policy):

* selection ``k`` reads word ``k`` of the learner's selection stream;
* model draw ``j`` reads word ``j`` of its model stream: draw 0 the start state, draw t the s' of
  step t. s' is the number of the first S-1 entries of ``cumsum(T(s, a, .))`` that are <= ``u =
  (w >> 11) / 2**53``; as ``u = m / 2**53`` (exact), ``c <= u`` is the integer test
  ``ceil(c * 2**53) <= m`` against thresholds computed once;
* the policy tracking of ``learned_at_step`` and the learning curves are per learner too.

:func:`run_model_fixed_q` (:mod:`nxtsim.analysis.vector_fixed_q`) is the same loop for the common
configuration (fixed point, Q-learning, alpha a function of the step), written for speed; it gives
the same outputs bit for bit (the tests run both on random configurations). Both are compiled
once and cached. Their inputs and outputs are the named records below.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from nxtsim.learning.core import Tables, choose, stream_word, update_fixed, update_float

__all__ = [
    "U53",
    "LANES",
    "ModelArrays",
    "RunPlan",
    "Outputs",
    "thresholds",
    "bucket_table",
    "count_below",
    "run_model",
]

U53 = float(1 << 53)  # the scale of a model word's uniform


class ModelArrays(NamedTuple):
    """A model as the compiled loops read it (states and actions 0-based)."""

    next_thresholds: np.ndarray  # int64, flat (S * A, S - 1): ceil(cumsum(T(s, a, .)) * 2**53)
    start_thresholds: np.ndarray  # int64 (S,): the same of the start distribution
    buckets: np.ndarray  # int32 (S * A, 2**bits): see bucket_table
    bucket_shift: int  # a 53-bit draw m falls in bucket m >> bucket_shift
    reward_fp: np.ndarray  # int64, flat (S, A, S): the mean reward in fixed point (0 in float)
    reward: np.ndarray  # float64, flat (S, A, S): the mean reward in reward units


class RunPlan(NamedTuple):
    """What the learners of a run do: their streams, steps, alpha and what is recorded."""

    selection_keys: np.ndarray  # uint64 (N,)
    model_keys: np.ndarray  # uint64 (N,)
    steps: int
    start_state: int  # 0-based, or -1: drawn from the start distribution
    initial_policy: np.ndarray  # int64 (S,), 0-based actions
    alpha_fp: np.ndarray  # int64 (steps + 1,): the alpha of step t in fixed point (entry 0 unused)
    alpha: np.ndarray  # float64 (steps + 1,)
    expected: np.ndarray  # bool (S, A): the acceptable actions of each state
    track: bool  # whether to track learned_at_step and the match against ``expected``
    record_every: int  # a curve point every that many steps (0: none)


class Outputs(NamedTuple):
    """The loops' results per learner (row n); the curves have one column per point."""

    tables: Tables  # flat, N learners
    overflows: np.ndarray  # int64 (N,): overflowed intermediates of eq. (10)
    reward_sum: np.ndarray  # float64 (N,): sum of rewards (fixed point: of the FP integers)
    learned_at: np.ndarray  # int64 (N,): learned_at_step, 0 = never
    final_ok: np.ndarray  # bool (N,)
    curve_match: np.ndarray  # float64 (N, K)
    curve_reward: np.ndarray  # float64 (N, K)


class Lanes(NamedTuple):
    """The running counters of the LANES learners stepped side by side."""

    state: np.ndarray  # int64: each lane's s
    action: np.ndarray  # int64: SARSA's action chosen one step ahead
    reward_sum: np.ndarray  # float64
    window: np.ndarray  # float64: rewards since the last curve point
    overflows: np.ndarray  # int64
    n_ok: np.ndarray  # int64: states whose Policy is expected
    last_bad: np.ndarray  # int64: the last step with an unexpected Policy
    bad_seen: np.ndarray  # bool
    ok: np.ndarray  # bool (LANES * S): whether Policy(s) is expected


def thresholds(cum: np.ndarray) -> np.ndarray:
    """``ceil(c * 2**53)`` of cumulative probabilities (scaling by 2**53 is exact), int64."""
    return np.ceil(np.asarray(cum, dtype=np.float64) * U53).astype(np.int64)


BUCKET_BITS = 8  # a model row's uniform split into 2**8 buckets (see bucket_table)
TABLE_LIMIT = 1 << 19  # entries of a bucket table at most (2 MB), else one bucket per row


def bucket_table(th: np.ndarray) -> tuple[np.ndarray, int]:
    """(table, shift) for thresholds ``th`` (rows of S - 1): ``table[row, m >> shift]`` is the
    number of the row's thresholds <= ``m`` for every 53-bit ``m`` of the bucket, or -1 where a
    threshold falls inside the bucket (then the thresholds are counted). A model step thus
    reads one entry instead of S - 1 thresholds, but for about (S - 1) / 256 of the draws."""
    rows = th.shape[0]
    bits = BUCKET_BITS if rows << BUCKET_BITS <= TABLE_LIMIT else 0
    shift = 53 - bits
    lo = np.arange(1 << bits, dtype=np.int64) << shift
    hi = lo + ((1 << shift) - 1)
    table = np.empty((rows, 1 << bits), dtype=np.int32)
    for row in range(rows):
        below_lo = (th[row][None, :] <= lo[:, None]).sum(axis=1)
        below_hi = (th[row][None, :] <= hi[:, None]).sum(axis=1)
        table[row] = np.where(below_lo == below_hi, below_lo, -1)
    return table, shift


@njit(cache=True, inline="always")
def count_below(th, base, count, m):
    """How many of ``th[base : base + count]`` are <= ``m``."""
    n = 0
    for j in range(count):
        n += th[base + j] <= m
    return n


@njit(cache=True)
def start_state(model, plan, n, n_states):
    """Learner ``n``'s start state: the plan's, or drawn with word 0 of its model stream."""
    if plan.start_state >= 0:
        return plan.start_state
    m = np.int64(stream_word(plan.model_keys[n], 0) >> np.uint64(11))
    th = model.start_thresholds
    return min(count_below(th, 0, th.shape[0], m), n_states - 1)


LANES = 4  # learners stepped side by side (their independent steps overlap in the processor)


@njit(cache=True)
def _start_lane(par, model, plan, out, lanes, g, n):
    """Lane ``g`` takes learner ``n``: its policy, start state, counters (and SARSA's first
    action)."""
    S, A, tab = par.n_states, par.n_actions, out.tables
    for si in range(S):
        tab.policy[n * S + si] = plan.initial_policy[si]
    s = lanes.state[g] = start_state(model, plan, n, S)
    lanes.n_ok[g] = 0
    if plan.track:
        for si in range(S):
            lanes.ok[g * S + si] = plan.expected[si, tab.policy[n * S + si]]
            lanes.n_ok[g] += lanes.ok[g * S + si]
    lanes.last_bad[g], lanes.bad_seen[g] = 0, lanes.n_ok[g] != S
    lanes.window[g], lanes.reward_sum[g], lanes.overflows[g] = 0.0, 0.0, 0
    if par.sarsa:
        word = stream_word(plan.selection_keys[n], 0)
        lanes.action[g] = choose(word, tab.policy[n * S + s], tab.counts, (n * S + s) * A, par)[0]


@njit(cache=True)
def _finish_lane(par, plan, out, lanes, g, n):
    out.overflows[n], out.reward_sum[n] = lanes.overflows[g], lanes.reward_sum[g]
    if plan.track:
        out.final_ok[n] = lanes.n_ok[g] == par.n_states
        if out.final_ok[n] and plan.steps > 0:
            out.learned_at[n] = lanes.last_bad[g] + 1 if lanes.bad_seen[g] else 1


def lanes_for(n_states: int) -> Lanes:
    """Fresh lane counters for learners of ``n_states`` states."""
    i64 = np.zeros(LANES, dtype=np.int64)
    return Lanes(i64.copy(), i64.copy(), np.zeros(LANES), np.zeros(LANES), i64.copy(), i64.copy(),
                 i64.copy(), np.zeros(LANES, dtype=np.bool_),
                 np.zeros(LANES * n_states, dtype=np.bool_))  # fmt: skip


# One loop for every mode (branches are per run, the same for all learners, so predicted);
# numba compiles it once and caches it. LANES learners at a time, step by step: the lane loop has
# a constant trip count, so the compiler unrolls it and the processor overlaps the lanes' steps
# (each step alone is one long dependency chain). The caller pads N to a multiple of LANES.
@njit(cache=True, error_model="numpy")
def run_model(par, model, plan, out, lanes):
    """Run every learner n (keys ``plan.selection_keys[n]``, ``plan.model_keys[n]``) for
    ``plan.steps`` steps on ``model``, filling ``out``; ``lanes`` are :func:`lanes_for`'s."""
    N, S, A, tab = plan.selection_keys.shape[0], par.n_states, par.n_actions, out.tables
    # the arrays of the records, taken out once (numba counts references at each taking)
    counts, policy, keys, mkeys = tab.counts, tab.policy, plan.selection_keys, plan.model_keys
    q_fp, v_fp, q, v = tab.q_fp, tab.v_fp, tab.q, tab.v
    next_th, reward_fp, reward = model.next_thresholds, model.reward_fp, model.reward
    alpha_fp, alpha, expected, every = plan.alpha_fp, plan.alpha, plan.expected, plan.record_every
    state, action, total, window = lanes.state, lanes.action, lanes.reward_sum, lanes.window
    n_over, n_ok, last_bad, bad_seen, ok = (lanes.overflows, lanes.n_ok, lanes.last_bad,
                                            lanes.bad_seen, lanes.ok)  # fmt: skip
    scale = par.fp if par.fixed else 1
    for n0 in range(0, N, LANES):
        for g in range(LANES):
            _start_lane(par, model, plan, out, lanes, g, n0 + g)
        for t in range(1, plan.steps + 1):
            for g in range(LANES):
                n, s = n0 + g, state[g]
                if par.sarsa:
                    a = action[g]
                else:
                    a = choose(stream_word(keys[n], t - 1), policy[n * S + s], counts,
                               (n * S + s) * A, par)[0]  # fmt: skip
                m = np.int64(stream_word(mkeys[n], t) >> np.uint64(11))
                sp = count_below(next_th, (s * A + a) * (S - 1), S - 1, m)
                a_next = 0
                if par.sarsa:
                    a_next = action[g] = choose(stream_word(keys[n], t), policy[n * S + sp],
                                                counts, (n * S + sp) * A, par)[0]  # fmt: skip
                cell = (s * A + a) * S + sp
                if par.fixed:
                    done = update_fixed(q_fp, v_fp, counts, policy, par, n, s, a, sp, a_next,
                                        reward_fp[cell], alpha_fp[t])  # fmt: skip
                    r = float(reward_fp[cell])
                else:
                    done = update_float(q, v, counts, policy, par, n, s, a, sp, a_next,
                                        reward[cell], alpha[t])  # fmt: skip
                    r = reward[cell]
                total[g] += r
                n_over[g] += done.overflows
                if plan.track:
                    if done.policy_after != done.policy_before:
                        now = expected[s, done.policy_after]
                        n_ok[g] += np.int64(now) - np.int64(ok[g * S + s])
                        ok[g * S + s] = now
                    if n_ok[g] != S:
                        last_bad[g], bad_seen[g] = t, True
                if every > 0:
                    window[g] += r
                    if t % every == 0:
                        k = t // every - 1
                        out.curve_reward[n, k] = window[g] / (every * scale)
                        window[g] = 0.0
                        if plan.track:
                            out.curve_match[n, k] = n_ok[g] / S
                state[g] = sp
        for g in range(LANES):
            _finish_lane(par, plan, out, lanes, g, n0 + g)
