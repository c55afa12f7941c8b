"""The model learner's loop for the common configuration, written for speed.

:func:`run_model_fixed_q` is :func:`~nxtsim.analysis.vector_kernel.run_model` for fixed point,
Q-learning and alpha a function of the step (any exploration), with ``par.fp_magic != 0`` and an
even number of learners: the same outputs bit for bit (the tests run both on random
configurations), about twice as fast. Its pieces are the learner core's
(:mod:`nxtsim.learning.core`: :func:`selection_code`, :func:`eq10`, :func:`eq10_wrapped`,
:func:`greedy_after`); what is its own is the arrangement:

* two learners stepped side by side (each step is one long dependency chain; two overlap in the
  processor);
* their stream words made a chunk at a time (:func:`_fill_words`, vector code), reduced to what a
  step reads;
* each division of eq. (10) a proven-equal multiplication (``par.fp_magic``);
* s' read from a bucket table (:func:`~nxtsim.analysis.vector_kernel.bucket_table`);
* the policy tracking done only where a policy changes, and the rewards summed as integers (equal
  to run_model's float sums: the caller checks that they stay below 2**53).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from nxtsim.analysis.vector_kernel import start_state
from nxtsim.learning.core import (
    GOLDEN_U64,
    LEAST,
    eq10,
    eq10_wrapped,
    greedy_after,
    least_explored,
    mix64,
    selection_code,
)

__all__ = ["CHUNK", "run_model_fixed_q"]

CHUNK = 64  # steps whose random words are made at once, before the steps use them
N_OK, BAD_SEEN, LAST_BAD, WINDOW = 0, 1, 2, 3  # a learner's counters, after its S "ok" flags


class One(NamedTuple):
    """One learner's flat tables (views of the run's) and its tracking counters."""

    counts: np.ndarray  # int64 (S * A,)
    q_fp: np.ndarray  # int64 (S * A,)
    v_fp: np.ndarray  # int64 (S,)
    policy: np.ndarray  # int64 (S,)
    track: np.ndarray  # int64 (S + 4,): the S "ok" flags, then N_OK, BAD_SEEN, LAST_BAD, WINDOW


@njit(cache=True)
def _fill_words(sel_z, mod_z, codes, m_words, count, par):
    """Words ``1 .. count`` after the Weyl sums ``sel_z`` and ``mod_z`` (``key + (k + 1) *
    GOLDEN`` of the word before) of a learner's two streams, reduced to what a step reads: the
    selection code and ``w >> 11``. The words are independent, so the compiler runs this loop in
    vector registers."""
    e0, e1, n_actions = par.explore_below, par.least_below, par.n_actions
    for j in range(count):
        w = mix64(sel_z + np.uint64(j + 1) * GOLDEN_U64)
        codes[j] = selection_code(w, e0, e1, n_actions)
        m_words[j] = np.int64(mix64(mod_z + np.uint64(j + 1) * GOLDEN_U64) >> np.uint64(11))


@njit(cache=True, inline="always")
def _q_step(s, code, m, alpha_fp, one, model, par):
    """A step of one learner from state ``s``: returns (s', the updated entry of Q, its operands
    Q and V(s'), the reward, whether all was in range, Policy(s) before and after). Indices are
    unsigned: numba adds a negative-index fix-up to each signed one. No branch here writes to an
    array, nor calls: numba would then count references to every array at every step (a tenth
    of the speed)."""
    S, A, U = par.n_states, par.n_actions, np.uint64
    cnt, qi, vi, pol = one.counts, one.q_fp, one.v_fp, one.policy
    base = s * A
    p = pol[U(s)]
    a = code if code >= 0 else p
    if code == LEAST:
        a = least_explored(cnt, base, A)
    row = base + a
    sp = np.int64(model.buckets[U(row), U(m >> model.bucket_shift)])
    if sp < 0:  # a threshold inside the bucket: count them
        sp = 0
        for k in range(S - 1):
            sp += model.next_thresholds[U(row * (S - 1) + k)] <= m
    cnt[U(row)] += 1
    r, q, v = model.reward_fp[U(row * S + sp)], qi[U(row)], vi[U(sp)]
    new, in_range = eq10(q, r, v, alpha_fp, par)
    qi[U(row)] = new
    vi[U(s)], p_new = greedy_after(qi, base, A, p)
    pol[U(s)] = p_new
    return sp, row, q, v, r, in_range, p, p_new


@njit(cache=True)
def _overflowed(one, par, s, row, q, v, r, alpha_fp, p):
    """Redo a step's update whose operands or intermediates left the range (eq. (10) wrapped
    term by term), and V(s), Policy(s) after it; returns (overflows, Policy(s))."""
    new, n_over = eq10_wrapped(q, r, v, alpha_fp, par)
    one.q_fp[row] = new
    one.v_fp[s], p_new = greedy_after(one.q_fp, s * par.n_actions, par.n_actions, p)
    one.policy[s] = p_new
    return n_over, p_new


@njit(cache=True)
def _policy_changed(trk, S, s, now_ok, t):
    """Track a change of Policy(s) at step ``t`` in a learner's counters ``trk`` (the flags
    ``trk[:S]``, then N_OK, BAD_SEEN, LAST_BAD): the policy is all expected from the step after
    LAST_BAD on, while N_OK == S."""
    was_all = trk[S + N_OK] == S
    trk[S + N_OK] += np.int64(now_ok) - trk[s]
    trk[s] = now_ok
    if was_all and trk[S + N_OK] != S:
        trk[S + BAD_SEEN] = 1
    elif not was_all and trk[S + N_OK] == S:
        trk[S + LAST_BAD] = t - 1  # every step since the policy left the expected set


@njit(cache=True)
def _start(par, model, plan, out, n, trk):
    """Learner ``n``'s start: its tables' views, policy, counters and start state; returns
    (its One, s, selection Weyl sum, model Weyl sum) before the words of step 1."""
    S, SA, tab = par.n_states, par.n_states * par.n_actions, out.tables
    one = One(tab.counts[n * SA : (n + 1) * SA], tab.q_fp[n * SA : (n + 1) * SA],
              tab.v_fp[n * S : (n + 1) * S], tab.policy[n * S : (n + 1) * S], trk)  # fmt: skip
    one.policy[:] = plan.initial_policy
    trk[:] = 0
    for si in range(S if plan.track else 0):
        trk[si] = plan.expected[si, one.policy[si]]
        trk[S + N_OK] += trk[si]
    trk[S + BAD_SEEN] = trk[S + N_OK] != S
    s = start_state(model, plan, n, S)
    return one, s, plan.selection_keys[n], plan.model_keys[n] + GOLDEN_U64


@njit(cache=True)
def _record(out, n, k, total, trk, par, plan):
    """Point ``k`` of learner ``n``'s curves (the rewards as integer sums: exact)."""
    S = par.n_states
    out.curve_reward[n, k] = (total - trk[S + WINDOW]) / (plan.record_every * par.fp)
    trk[S + WINDOW] = total
    if plan.track:
        out.curve_match[n, k] = trk[S + N_OK] / S


@njit(cache=True)
def _finish(out, n, total, n_over, trk, par, plan):
    S = par.n_states
    out.overflows[n], out.reward_sum[n] = n_over, total
    if plan.track:
        out.final_ok[n] = trk[S + N_OK] == S
        if out.final_ok[n] and plan.steps > 0:
            out.learned_at[n] = trk[S + LAST_BAD] + 1 if trk[S + BAD_SEEN] else 1


# error_model "numpy": no ZeroDivisionError path in the loop (the caller's divisors are >= 1)
@njit(cache=True, error_model="numpy")
def run_model_fixed_q(par, model, plan, out):
    """:func:`~nxtsim.analysis.vector_kernel.run_model` for ``par.fixed``, not ``par.sarsa``, not
    ``par.inverse_visits``, with ``par.fp_magic != 0`` and an even number of learners."""
    N, S = plan.selection_keys.shape[0], par.n_states
    codes0, words0 = np.zeros(CHUNK, dtype=np.int64), np.zeros(CHUNK, dtype=np.int64)
    codes1, words1 = np.zeros(CHUNK, dtype=np.int64), np.zeros(CHUNK, dtype=np.int64)
    trk0, trk1 = np.zeros(S + 4, dtype=np.int64), np.zeros(S + 4, dtype=np.int64)
    every, alpha_fp, track = plan.record_every, plan.alpha_fp, plan.track
    for n in range(0, N, 2):
        one0, s0, sel0, mod0 = _start(par, model, plan, out, n, trk0)
        one1, s1, sel1, mod1 = _start(par, model, plan, out, n + 1, trk1)
        total0 = total1 = ov0 = ov1 = 0
        next_record = every if every > 0 else -1
        for t0 in range(1, plan.steps + 1, CHUNK):
            count = min(CHUNK, plan.steps + 1 - t0)
            _fill_words(sel0, mod0, codes0, words0, count, par)
            _fill_words(sel1, mod1, codes1, words1, count, par)
            advance = np.uint64(count) * GOLDEN_U64
            sel0, mod0, sel1, mod1 = sel0 + advance, mod0 + advance, sel1 + advance, mod1 + advance
            for j in range(count):
                t, al, was0, was1 = t0 + j, alpha_fp[np.uint64(t0 + j)], s0, s1
                s0, row0, qa0, va0, r0, fine0, before0, after0 = _q_step(
                    s0, codes0[j], words0[j], al, one0, model, par)  # fmt: skip
                s1, row1, qa1, va1, r1, fine1, before1, after1 = _q_step(
                    s1, codes1[j], words1[j], al, one1, model, par)  # fmt: skip
                total0, total1 = total0 + r0, total1 + r1
                if not fine0:
                    ov, after0 = _overflowed(one0, par, was0, row0, qa0, va0, r0, al, before0)
                    ov0 += ov
                if not fine1:
                    ov, after1 = _overflowed(one1, par, was1, row1, qa1, va1, r1, al, before1)
                    ov1 += ov
                if track and before0 != after0:
                    _policy_changed(trk0, S, was0, plan.expected[was0, after0], t)
                if track and before1 != after1:
                    _policy_changed(trk1, S, was1, plan.expected[was1, after1], t)
                if t == next_record:
                    k, next_record = t // every - 1, t + every
                    _record(out, n, k, total0, trk0, par, plan)
                    _record(out, n + 1, k, total1, trk1, par, plan)
        _finish(out, n, total0, ov0, trk0, par, plan)
        _finish(out, n + 1, total1, ov1, trk1, par, plan)
