"""The compiled loop of :mod:`nxtsim.analysis.vectorised`: N learners on a model, one after another.

Learner by learner (its Q-table stays in the cache), step by step, :func:`run_model` does what
:func:`~nxtsim.analysis.vectorised.simulate_scalar` does, with the pieces of
:mod:`nxtsim.learning.kernels`:

* selection ``k`` reads word ``k`` of the learner's selection stream (:func:`choose`);
* model draw ``j`` reads word ``j`` of its model stream: draw 0 the start state, draw t the s' of
  step t. s' is the number of the first S-1 entries of ``cumsum(T(s, a, .))`` that are <= ``u =
  (w >> 11) / 2**53``; as ``u = m / 2**53`` (exact), ``c <= u`` is the integer test
  ``ceil(c * 2**53) <= m`` against thresholds computed once;
* the update is eq. (10) with every overflowed intermediate counted, or eq. (9);
* the policy tracking of ``learned_at_step`` and the learning curves are per learner too.

:func:`run_model_fixed_q` is the same loop for the common configuration (fixed point,
Q-learning, alpha a function of the step), written for speed: two learners side by side, their
stream words made a chunk at a time, each division a proven-equal multiplication, s' read from a
bucket table; it gives the same outputs bit for bit (the tests run both on random
configurations). Both are compiled once and cached.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from nxtsim.learning.kernels import (
    FIELD_BITS,
    FIELD_MASK,
    GOLDEN_U64,
    choose,
    greedy_after,
    greedy_after_inlined,
    mix64,
    stream_word,
    update_fixed,
    update_fixed_magic,
    update_fixed_unchecked,
    update_fixed_wrapped,
    update_float,
)

__all__ = ["U53", "LANES", "CHUNK", "thresholds", "bucket_table", "run_model", "run_model_fixed_q"]

U53 = float(1 << 53)  # the scale of a model word's uniform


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


@njit(cache=True)
def _count_below(th, base, count, m):
    """How many of ``th[base : base + count]`` are <= ``m``."""
    n = 0
    for j in range(count):
        n += th[base + j] <= m
    return n


LANES = 4  # learners stepped side by side (their independent steps overlap in the processor)


# One loop for every mode (branches are per run, the same for all learners, so predicted);
# numba compiles it once and caches it. LANES learners at a time, step by step: the lane loop has
# a constant trip count, so the compiler unrolls it and the processor overlaps the lanes' steps
# (each step alone is one long dependency chain). The caller pads N to a multiple of LANES.
@njit(cache=True)
def run_model(sel_keys, mod_keys, th, start_th, start_s, rtab_i, rtab_f, init_pol, fixed, fp,
              bits, checked, gamma_fp, gamma, inverse_visits, alpha_i, alpha_f, e0, e1, sarsa,
              steps, allowed, track, record_every, Qi, Qf, V_i, V_f, policy, counts, n_ov, r_sum,
              learned_at, final_ok, curve_match, curve_reward):  # fmt: skip
    """Run every learner (row n: keys ``sel_keys[n]``, ``mod_keys[n]``) for ``steps`` steps,
    filling the output arrays (Q, V, policy, counts, overflows, reward sums, tracking)."""
    N, S, A = counts.shape[0], counts.shape[1], counts.shape[2]
    SA = S * A
    # flat views made once: a view made per step costs reference counting
    cnt, qi, qf, vi, vf, pol = (counts.reshape(-1), Qi.reshape(-1), Qf.reshape(-1),
                                V_i.reshape(-1), V_f.reshape(-1), policy.reshape(-1))  # fmt: skip
    thf = th.reshape(-1)
    scale = fp if fixed else 1
    st = np.zeros(LANES, dtype=np.int64)  # each lane's state s
    act = np.zeros(LANES, dtype=np.int64)  # SARSA: the action chosen one step ahead
    total, window = np.zeros(LANES), np.zeros(LANES)
    n_over, ok_count = np.zeros(LANES, dtype=np.int64), np.zeros(LANES, dtype=np.int64)
    last_bad, bad_seen = np.zeros(LANES, dtype=np.int64), np.zeros(LANES, dtype=np.bool_)
    ok = np.zeros(LANES * S, dtype=np.bool_)
    for n0 in range(0, N, LANES):
        for g in range(LANES):
            n = n0 + g
            for si in range(S):
                pol[n * S + si] = init_pol[si]
            if start_s < 0:
                m = np.int64(stream_word(mod_keys[n], 0) >> np.uint64(11))
                st[g] = min(_count_below(start_th, 0, start_th.shape[0], m), S - 1)
            else:
                st[g] = start_s
            ok_count[g] = 0
            if track:
                for si in range(S):
                    ok[g * S + si] = allowed[si, pol[n * S + si]]
                    ok_count[g] += ok[g * S + si]
            last_bad[g], bad_seen[g] = 0, ok_count[g] != S
            window[g], total[g], n_over[g] = 0.0, 0.0, 0
            if sarsa:
                s = st[g]
                act[g] = choose(stream_word(sel_keys[n], 0), pol[n * S + s], cnt, n * SA + s * A,
                                e0, e1, A)[0]  # fmt: skip
        for t in range(1, steps + 1):
            for g in range(LANES):
                n, s = n0 + g, st[g]
                ns, nsa = n * S, n * SA
                if sarsa:
                    a = act[g]
                else:
                    a = choose(stream_word(sel_keys[n], t - 1), pol[ns + s], cnt, nsa + s * A, e0,
                               e1, A)[0]  # fmt: skip
                m = np.int64(stream_word(mod_keys[n], t) >> np.uint64(11))
                sp = _count_below(thf, (s * A + a) * (S - 1), S - 1, m)
                a_next = 0
                if sarsa:
                    a_next = choose(stream_word(sel_keys[n], t), pol[ns + sp], cnt, nsa + sp * A,
                                    e0, e1, A)[0]  # fmt: skip
                    act[g] = a_next
                here = nsa + s * A + a
                visits = cnt[here] + 1
                cnt[here] = visits
                cell = (s * A + a) * S + sp
                if fixed:
                    al = fp // visits if inverse_visits else alpha_i[t]
                    target = qi[nsa + sp * A + a_next] if sarsa else vi[ns + sp]
                    if checked:
                        new, ov = update_fixed(qi[here], rtab_i[cell], target, al, gamma_fp, fp,
                                               bits)  # fmt: skip
                        n_over[g] += ov
                    else:
                        new = update_fixed_unchecked(qi[here], rtab_i[cell], target, al, gamma_fp,
                                                     fp)  # fmt: skip
                    qi[here] = new
                    vi[ns + s], p_new = greedy_after(qi, nsa + s * A, A, pol[ns + s])
                    r = float(rtab_i[cell])
                else:
                    alf = 1.0 / visits if inverse_visits else alpha_f[t]
                    target_f = qf[nsa + sp * A + a_next] if sarsa else vf[ns + sp]
                    qf[here] = update_float(qf[here], rtab_f[cell], target_f, alf, gamma)
                    vf[ns + s], p_new = greedy_after(qf, nsa + s * A, A, pol[ns + s])
                    r = rtab_f[cell]
                total[g] += r
                if track:
                    if p_new != pol[ns + s]:
                        now = allowed[s, p_new]
                        ok_count[g] += np.int64(now) - np.int64(ok[g * S + s])
                        ok[g * S + s] = now
                    if ok_count[g] != S:
                        last_bad[g], bad_seen[g] = t, True
                pol[ns + s] = p_new
                if record_every > 0:
                    window[g] += r
                    if t % record_every == 0:
                        k = t // record_every - 1
                        curve_reward[n, k] = window[g] / (record_every * scale)
                        window[g] = 0.0
                        if track:
                            curve_match[n, k] = ok_count[g] / S
                st[g] = sp
        for g in range(LANES):
            n = n0 + g
            n_ov[n] = n_over[g]
            r_sum[n] = total[g]
            if track:
                final_ok[n] = ok_count[g] == S
                if final_ok[n] and steps > 0:
                    learned_at[n] = last_bad[g] + 1 if bad_seen[g] else 1


CHUNK = 64  # steps whose random words are made at once, before the steps use them
GREEDY, LEAST = -1, -2  # selection codes (>= 0: the uniform action of an exploration)
N_OK, BAD_SEEN, LAST_BAD, WINDOW = 0, 1, 2, 3  # a learner's counters, after its S "ok" flags


@njit(cache=True)
def _fill_words(sel_z, mod_z, codes, m_words, count, e0, e1, n_actions):
    """Words ``1 .. count`` after the Weyl sums ``sel_z`` and ``mod_z`` (``key + (k + 1) *
    GOLDEN`` of the word before) of a learner's two streams, reduced to what a step reads: the
    selection code (:func:`choose`'s choice where it needs no table) and ``w >> 11``. The words
    are independent, so the compiler runs this loop in vector registers."""
    for j in range(count):
        w = mix64(sel_z + np.uint64(j + 1) * GOLDEN_U64)
        explore = np.int64(w >> np.uint64(43)) < e0
        least = np.int64((w >> np.uint64(22)) & FIELD_MASK) < e1
        uniform = (np.int64((w >> np.uint64(1)) & FIELD_MASK) * n_actions) >> FIELD_BITS
        code = LEAST if least else uniform
        codes[j] = code if explore else GREEDY
        m_words[j] = np.int64(mix64(mod_z + np.uint64(j + 1) * GOLDEN_U64) >> np.uint64(11))


@njit(cache=True, inline="always")
def _least_explored(cnt, base, n_actions):
    """The least-explored action of the counts ``cnt[base : base + n_actions]`` (the first)."""
    best = 0
    for j in range(1, n_actions):
        if cnt[base + j] < cnt[base + best]:
            best = j
    return best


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


@njit(cache=True, inline="always")
def _q_step(s, code, m, alpha, total, cnt, qi, vi, pol, thf, buckets, rtab_i, par):
    """A step of one learner from state ``s`` (see run_model; ``par`` = (S, A, gamma_FP, FP,
    magic, bits, checked, bucket shift)): returns (s', reward total, the updated entry of Q,
    its operands Q and V(s'), the reward, whether all was in range, Policy(s) before and after).
    Indices are unsigned: numba adds a negative-index fix-up to each signed one. No branch here
    writes to an array, nor calls: numba would then count references to every array at every
    step (a tenth of the speed)."""
    S, A, gamma_fp, fp, magic, bits, checked, shift = par
    U, base = np.uint64, s * A
    p = pol[U(s)]
    a = code if code >= 0 else p
    if code == LEAST:
        a = _least_explored(cnt, base, A)
    row = base + a
    sp = np.int64(buckets[U(row), U(m >> shift)])
    if sp < 0:  # a threshold inside the bucket: count them
        sp = 0
        for k in range(S - 1):
            sp += thf[U(row * (S - 1) + k)] <= m
    cnt[U(row)] += 1
    r, q, v = rtab_i[U(row * S + sp)], qi[U(row)], vi[U(sp)]
    new, in_range = update_fixed_magic(q, r, v, alpha, gamma_fp, fp, magic, bits, checked)
    qi[U(row)] = new
    vi[U(s)], p_new = greedy_after_inlined(qi, base, A, p)
    pol[U(s)] = p_new
    return sp, total + r, row, q, v, r, in_range, p, p_new


@njit(cache=True)
def _overflowed(qi, vi, pol, s, row, q, v, r, alpha, gamma_fp, fp, bits, p):
    """Redo a step's update whose operands or intermediates left the range (eq. (10) wrapped
    term by term), and V(s), Policy(s) after it; returns (overflows, Policy(s))."""
    new, n_over = update_fixed_wrapped(q, r, v, alpha, gamma_fp, fp, bits)
    n_actions = qi.shape[0] // vi.shape[0]
    qi[row] = new
    vi[s], p_new = greedy_after(qi, s * n_actions, n_actions, p)
    pol[s] = p_new
    return n_over, p_new


@njit(cache=True)
def _start_learner(n, sel_keys, mod_keys, start_th, start_s, init_pol, pol, trk, allowed, track):
    """A learner's start: its policy, counters and start state; returns (s, selection Weyl sum,
    model Weyl sum) before the words of step 1."""
    S = pol.shape[0]
    pol[:] = init_pol
    trk[:] = 0
    for si in range(S if track else 0):
        trk[si] = allowed[si, pol[si]]
        trk[S + N_OK] += trk[si]
    trk[S + BAD_SEEN] = trk[S + N_OK] != S
    mod_z = mod_keys[n] + GOLDEN_U64  # word 0: the start state
    s = start_s
    if start_s < 0:
        m = np.int64(mix64(mod_z) >> np.uint64(11))
        s = min(_count_below(start_th, 0, start_th.shape[0], m), S - 1)
    return s, sel_keys[n], mod_z


@njit(cache=True)
def _record(n, k, total, trk, S, scale, record_every, track, curve_match, curve_reward):
    """Point ``k`` of learner ``n``'s curves (the rewards as integer sums: exact)."""
    curve_reward[n, k] = (total - trk[S + WINDOW]) / (record_every * scale)
    trk[S + WINDOW] = total
    if track:
        curve_match[n, k] = trk[S + N_OK] / S


@njit(cache=True)
def _finish(n, total, n_over, trk, S, steps, track, n_ov, r_sum, learned_at, final_ok):
    n_ov[n], r_sum[n] = n_over, total
    if track:
        final_ok[n] = trk[S + N_OK] == S
        if final_ok[n] and steps > 0:
            learned_at[n] = trk[S + LAST_BAD] + 1 if trk[S + BAD_SEEN] else 1


# The common configuration (fixed point, Q-learning, alpha a function of the step, any
# exploration) in a loop of its own: run_model with those branches taken, two learners stepped
# side by side (each step is one long dependency chain; two overlap in the processor), their
# stream words made a chunk at a time (_fill_words), divisions by a multiplier
# (division_magic), the policy tracking done only where a policy changes and the rewards summed
# as integers (equal to run_model's float sums: the caller checks that they stay below 2**53).
# error_model "numpy": no ZeroDivisionError path in the loop (the caller's divisors are >= 1)
@njit(cache=True, error_model="numpy")
def run_model_fixed_q(sel_keys, mod_keys, th, buckets, shift, start_th, start_s, rtab_i, init_pol,
                      fp, magic, bits, checked, gamma_fp, alpha_i, e0, e1, steps, allowed, track,
                      record_every, Qi, V_i, policy, counts, n_ov, r_sum, learned_at, final_ok,
                      curve_match, curve_reward):  # fmt: skip
    """:func:`run_model` for ``fixed``, not ``sarsa``, not ``inverse_visits``, with
    ``magic = division_magic(fp) != 0`` and an even number of learners: the same outputs."""
    N, S, A = counts.shape[0], counts.shape[1], counts.shape[2]
    thf, par = th.reshape(-1), (S, A, gamma_fp, fp, magic, bits, checked, shift)
    codes0, words0 = np.zeros(CHUNK, dtype=np.int64), np.zeros(CHUNK, dtype=np.int64)
    codes1, words1 = np.zeros(CHUNK, dtype=np.int64), np.zeros(CHUNK, dtype=np.int64)
    trk0, trk1 = np.zeros(S + 4, dtype=np.int64), np.zeros(S + 4, dtype=np.int64)
    for n in range(0, N, 2):
        cnt0, q0, v0, p0 = counts[n].reshape(-1), Qi[n].reshape(-1), V_i[n], policy[n]
        cnt1, q1, v1, p1 = (counts[n + 1].reshape(-1), Qi[n + 1].reshape(-1), V_i[n + 1],
                            policy[n + 1])  # fmt: skip
        s0, sel0, mod0 = _start_learner(n, sel_keys, mod_keys, start_th, start_s, init_pol, p0,
                                        trk0, allowed, track)  # fmt: skip
        s1, sel1, mod1 = _start_learner(n + 1, sel_keys, mod_keys, start_th, start_s, init_pol,
                                        p1, trk1, allowed, track)  # fmt: skip
        total0 = total1 = ov0 = ov1 = 0
        next_record = record_every if record_every > 0 else -1
        for t0 in range(1, steps + 1, CHUNK):
            count = min(CHUNK, steps + 1 - t0)
            _fill_words(sel0, mod0, codes0, words0, count, e0, e1, A)
            _fill_words(sel1, mod1, codes1, words1, count, e0, e1, A)
            advance = np.uint64(count) * GOLDEN_U64
            sel0, mod0, sel1, mod1 = sel0 + advance, mod0 + advance, sel1 + advance, mod1 + advance
            for j in range(count):
                t, al, was0, was1 = t0 + j, alpha_i[np.uint64(t0 + j)], s0, s1
                s0, total0, row0, qa0, va0, r0, fine0, before0, after0 = _q_step(
                    s0, codes0[j], words0[j], al, total0, cnt0, q0, v0, p0, thf, buckets, rtab_i,
                    par)  # fmt: skip
                s1, total1, row1, qa1, va1, r1, fine1, before1, after1 = _q_step(
                    s1, codes1[j], words1[j], al, total1, cnt1, q1, v1, p1, thf, buckets, rtab_i,
                    par)  # fmt: skip
                if not fine0:
                    ov, after0 = _overflowed(q0, v0, p0, was0, row0, qa0, va0, r0, al, gamma_fp,
                                             fp, bits, before0)  # fmt: skip
                    ov0 += ov
                if not fine1:
                    ov, after1 = _overflowed(q1, v1, p1, was1, row1, qa1, va1, r1, al, gamma_fp,
                                             fp, bits, before1)  # fmt: skip
                    ov1 += ov
                if track and before0 != after0:
                    _policy_changed(trk0, S, was0, allowed[was0, after0], t)
                if track and before1 != after1:
                    _policy_changed(trk1, S, was1, allowed[was1, after1], t)
                if t == next_record:
                    k, next_record = t // record_every - 1, t + record_every
                    _record(n, k, total0, trk0, S, fp, record_every, track, curve_match,
                            curve_reward)  # fmt: skip
                    _record(n + 1, k, total1, trk1, S, fp, record_every, track, curve_match,
                            curve_reward)  # fmt: skip
        _finish(n, total0, ov0, trk0, S, steps, track, n_ov, r_sum, learned_at, final_ok)
        _finish(n + 1, total1, ov1, trk1, S, steps, track, n_ov, r_sum, learned_at, final_ok)
