"""The compiled learner core: Fig. 1's selection and update, once, for every compiled learner.

The batch learner (:mod:`nxtsim.learning.batch`) and the off-line model learners
(:mod:`nxtsim.analysis.vector_kernel`, :mod:`nxtsim.analysis.vector_fixed_q`) are loops around the functions here; the rule itself is
written only here (numba, compiled once and cached). The scalar
:class:`~nxtsim.learning.qlearning.Learner` is the readable view of the same rule in plain Python
(the run loop does not import numba: its start-up matters); the tests keep the two equal bit for
bit in every combination of arithmetic, algorithm, alpha schedule and exploration.

* :func:`selection_code` / :func:`choose`: the action a selection word gives (epsilon-greedy,
  least-explored); the 21-bit fields of :mod:`nxtsim.learning.streams` are compared as integers
  (``u0 < epsilon`` is ``m0 < ceil(epsilon * 2**21)``, exact: :func:`field_threshold`).
* :func:`eq10`: eq. (10) on the exact values, each division truncating toward zero (by a proven
  multiplication, :func:`division_magic`, where one exists); it says whether every operand and
  intermediate stayed in the ``bits``-bit range. :func:`eq10_wrapped` is the same equation term by
  term, every intermediate wrapped to ``bits`` bits and counted when its exact value left the
  range (the brick's two's-complement ``long``); :func:`eq10_counted` is the first, or the second
  where the first left the range. The two forms agree wherever the first stays in range.
* :func:`eq9`: eq. (9) in the operation order of
  :func:`~nxtsim.learning.fixedpoint.q_update_float` (numba does not contract it to fused
  multiply-adds without ``fastmath``, so the roundings are the same).
* :func:`greedy_after`: V(s) and Policy(s) after Q(s, a) changed (Policy(s) stays while it attains
  the max, else the lowest-numbered max).
* :func:`update_fixed` / :func:`update_float`: a whole Fig. 1 update of one learner's (s, a) on
  the flat tables of :class:`Tables`: the visit count, alpha (1/k per cell or the step's), the
  target V(s') or Q(s', a') (SARSA), eq. (10) or (9), V(s) and Policy(s); they return a
  :class:`CellUpdate`.

The learner's constants travel as one :class:`LearnerParams` (a named tuple, or the same fields in
a numpy record, :data:`PARAMS_DTYPE`, where a loop is called once per step: numba reads a record's
type faster) and a run's tables as one :class:`Tables`; the fields name their units.

Inlining: the pieces are ``inline="always"`` where a loop calls them per Q-update (a call costs
more than the update). A caller that is itself inlined into a loop with branches should take
arrays, not records of arrays: numba counts the references of every array it takes out of a
record, and in branching code those counts are not pruned (the update then runs ten times
slower); see :mod:`nxtsim.analysis.vector_kernel`.
"""

from __future__ import annotations

import numpy as np
from llvmlite import ir
from numba import njit, types
from numba.extending import intrinsic

from nxtsim.learning.params import (  # re-exported: the core's data
    PARAMS_DTYPE,
    CellUpdate,
    LearnerParams,
    Tables,
    division_magic,
    field_threshold,
    learner_params,
    overflow_free,
    params_record,
)
from nxtsim.learning.streams import FIELD_BITS

__all__ = [
    "KIND_EXPLOIT",
    "KIND_EXPLORE",
    "KIND_LEAST",
    "GREEDY",
    "LEAST",
    "FIELD_BITS",
    "FIELD_MASK",
    "GOLDEN_U64",
    "LearnerParams",
    "Tables",
    "CellUpdate",
    "learner_params",
    "PARAMS_DTYPE",
    "params_record",
    "field_threshold",
    "division_magic",
    "overflow_free",
    "mix64",
    "stream_word",
    "selection_code",
    "least_explored",
    "choose",
    "eq10",
    "eq10_wrapped",
    "eq10_counted",
    "eq9",
    "greedy_after",
    "update_fixed",
    "update_float",
]

KIND_EXPLOIT, KIND_EXPLORE, KIND_LEAST = 0, 1, 2  # how an action was chosen
GREEDY, LEAST = -1, -2  # selection codes (>= 0: the uniform action of an exploration)

GOLDEN_U64 = np.uint64(0x9E3779B97F4A7C15)  # SplitMix64's Weyl increment
_C1 = np.uint64(0xBF58476D1CE4E5B9)
_C2 = np.uint64(0x94D049BB133111EB)
FIELD_MASK = np.uint64((1 << FIELD_BITS) - 1)


# ------------------------------------------------------------------ streams and selection
@njit(cache=True, inline="always")
def mix64(z):
    """SplitMix64's finaliser of a uint64 (wrapping)."""
    z = (z ^ (z >> np.uint64(30))) * _C1
    z = (z ^ (z >> np.uint64(27))) * _C2
    return z ^ (z >> np.uint64(31))


@njit(cache=True, inline="always")
def stream_word(key, k):
    """Word ``k`` (0-based) of the stream ``key``: ``mix64(key + (k + 1) * GOLDEN)``."""
    return mix64(key + np.uint64(k + 1) * GOLDEN_U64)


@njit(cache=True, inline="always")
def selection_code(word, explore_below, least_below, n_actions):
    """What the selection word ``word`` asks for: GREEDY, LEAST (the least-explored action) or a
    uniform action >= 0 (0-based). Branch-free: the compiler makes it a few selects (and
    vector code where words are decoded in bulk)."""
    explore = np.int64(word >> np.uint64(43)) < explore_below
    least = np.int64((word >> np.uint64(22)) & FIELD_MASK) < least_below
    uniform = (np.int64((word >> np.uint64(1)) & FIELD_MASK) * n_actions) >> FIELD_BITS
    code = LEAST if least else uniform
    return code if explore else GREEDY


@njit(cache=True, inline="always")
def least_explored(counts, base, n_actions):
    """The least-explored action of ``counts[base : base + n_actions]`` (the first on ties)."""
    best = 0
    for j in range(1, n_actions):
        if counts[base + j] < counts[base + best]:
            best = j
    return best


@njit(cache=True)
def choose(word, greedy, counts, base, par):
    """(0-based action, kind) of the selection word ``word`` for a state whose Policy is
    ``greedy`` and whose exploration counts are ``counts[base : base + A]``."""
    code = selection_code(word, par.explore_below, par.least_below, par.n_actions)
    if code == LEAST:
        return least_explored(counts, base, par.n_actions), KIND_LEAST
    if code == GREEDY:
        return greedy, KIND_EXPLOIT
    return code, KIND_EXPLORE


# ------------------------------------------------------------------ eq. (10) and eq. (9)
@intrinsic
def _mul_high(typingctx, a, b):
    """The high 64 bits of the 128-bit product of two uint64 (one ``mul`` instruction)."""

    def codegen(context, builder, signature, args):
        wide = ir.IntType(128)
        product = builder.mul(builder.zext(args[0], wide), builder.zext(args[1], wide))
        return builder.trunc(builder.lshr(product, ir.Constant(wide, 64)), ir.IntType(64))

    return types.uint64(types.uint64, types.uint64), codegen


@njit(cache=True, inline="always")
def _cdiv(x, fp, magic):
    """``x / fp`` truncating toward zero (C99): by the multiplier ``magic`` where it is not 0
    (exact for ``|x| < 2**32``), else by a real division. The signs are handled without a
    branch (the signs of Q values are random)."""
    sign = x >> 63  # 0 or -1: |x| and the sign restored without a branch
    ax = np.uint64((x ^ sign) - sign)
    if magic != 0:
        q = np.int64(_mul_high(ax, magic))
    else:
        q = np.int64(ax // np.uint64(fp))
    return (q ^ sign) - sign


@njit(cache=True, inline="always")
def _in_range(bits, q, r, v, alpha, gamma, one_minus, t1, g, t2, p, total):
    """Whether the operands and exact intermediates of eq. (10) are all in the ``bits``-bit range:
    ``x`` is iff ``x + half`` is in ``[0, 2**bits)``, so one shift of the OR of all tells (beside
    the computation, off its critical path)."""
    half = np.int64(1) << (bits - 1)
    spread = ((q + half) | (r + half) | (v + half) | (alpha + half) | (gamma + half)
              | (one_minus + half) | (t1 + half) | (g + half) | (t2 + half) | (p + half)
              | (total + half))  # fmt: skip
    return (spread >> bits) == 0


@njit(cache=True, inline="always")
def eq10(q_fp, r_fp, v_fp, alpha_fp, par):
    """Eq. (10) on the exact values: (new Q, in range). ``in range`` is True when ``par.checked``
    is False (no overflow possible) or every operand and intermediate stayed in the ``bits``-bit
    range; then the new Q is the brick's. Otherwise take :func:`eq10_wrapped`."""
    fp, magic = par.fp, par.fp_magic
    one_minus = fp - alpha_fp
    t1 = one_minus * q_fp
    g = par.gamma_fp * v_fp
    t2 = r_fp + _cdiv(g, fp, magic)
    p = alpha_fp * t2
    total = _cdiv(t1, fp, magic) + _cdiv(p, fp, magic)
    fine = not par.checked or _in_range(par.bits, q_fp, r_fp, v_fp, alpha_fp, par.gamma_fp,
                                        one_minus, t1, g, t2, p, total)  # fmt: skip
    return total, fine


@njit(cache=True, inline="always")
def _wrap(x, half, mask):
    return ((x + half) & mask) - half


@njit(cache=True, inline="always")
def _wrap_counted(x, half, mask):
    """``x`` wrapped to the range, and 1 if that changed it (an overflow), else 0."""
    wrapped = _wrap(x, half, mask)
    return wrapped, np.int64(wrapped != x)


@njit(cache=True)
def eq10_wrapped(q_fp, r_fp, v_fp, alpha_fp, par):
    """Eq. (10) as :func:`~nxtsim.learning.fixedpoint.q_update_fixed_terms`: the operands are
    first wrapped to ``bits`` bits (uncounted), then each of the nine intermediates is, and
    counted when its exact value left the range; returns (new Q, overflows)."""
    fp, magic, bits = par.fp, par.fp_magic, par.bits
    half = np.int64(1) << (bits - 1)
    mask = (np.int64(1) << bits) - 1
    q, r, v = _wrap(q_fp, half, mask), _wrap(r_fp, half, mask), _wrap(v_fp, half, mask)
    alpha, gamma = _wrap(alpha_fp, half, mask), _wrap(par.gamma_fp, half, mask)
    one_minus, n1 = _wrap_counted(fp - alpha, half, mask)
    t1, n2 = _wrap_counted(one_minus * q, half, mask)
    t1, n3 = _wrap_counted(_cdiv(t1, fp, magic), half, mask)
    t2, n4 = _wrap_counted(gamma * v, half, mask)
    t2, n5 = _wrap_counted(_cdiv(t2, fp, magic), half, mask)
    t2, n6 = _wrap_counted(r + t2, half, mask)
    t2, n7 = _wrap_counted(alpha * t2, half, mask)
    t2, n8 = _wrap_counted(_cdiv(t2, fp, magic), half, mask)
    new, n9 = _wrap_counted(t1 + t2, half, mask)
    return new, n1 + n2 + n3 + n4 + n5 + n6 + n7 + n8 + n9


@njit(cache=True, inline="always")
def eq10_counted(q_fp, r_fp, v_fp, alpha_fp, par):
    """Eq. (10) as the brick computes it: (new Q, overflowed intermediates), equal to
    :func:`~nxtsim.learning.fixedpoint.q_update_fixed`."""
    new, fine = eq10(q_fp, r_fp, v_fp, alpha_fp, par)
    if fine:
        return new, 0
    return eq10_wrapped(q_fp, r_fp, v_fp, alpha_fp, par)


@njit(cache=True, inline="always")
def eq9(q, r, v, alpha, gamma):
    """Eq. (9): ``(1 - alpha) * Q + alpha * (R + gamma * V(s'))``."""
    return (1.0 - alpha) * q + alpha * (r + gamma * v)


@njit(cache=True, inline="always")
def greedy_after(q, base, n_actions, policy_s):
    """(V(s), Policy(s)) after an entry of Q(s, .) = ``q[base : base + n_actions]`` changed:
    Policy(s) stays while it attains the row's max, else becomes the lowest-numbered max. (The
    indices are cast unsigned: numba adds a negative-index fix-up to each signed one.)"""
    U = np.uint64
    best = q[U(base)]
    for j in range(1, n_actions):
        x = q[U(base + j)]
        if x > best:
            best = x
    if q[U(base + policy_s)] == best:
        return best, policy_s
    for j in range(n_actions):
        if q[U(base + j)] == best:
            return best, j
    return best, policy_s


# ------------------------------------------------------------------ Fig. 1's update of one cell
@njit(cache=True, inline="always")
def update_fixed(q_fp, v_fp, counts, policy, par, n, s, a, sp, a_next, r_fp, alpha_fp):
    """Fig. 1's update of learner ``n``'s Q(s, a) (0-based) in fixed point, on the flat tables of
    :class:`Tables`: the visit count, alpha (1/k of the cell's visits, or the step's
    ``alpha_fp``), the target (V(s'), or Q(s', a_next) for SARSA), eq. (10) with its overflows
    counted, then V(s) and Policy(s). Returns a :class:`CellUpdate`."""
    S, A = par.n_states, par.n_actions
    row, here = (n * S + s) * A, (n * S + s) * A + a
    visits = counts[here] + 1
    counts[here] = visits
    p_before = policy[n * S + s]
    al = par.fp // visits if par.inverse_visits else alpha_fp
    target = q_fp[(n * S + sp) * A + a_next] if par.sarsa else v_fp[n * S + sp]
    before = q_fp[here]
    new, overflows = eq10_counted(before, r_fp, target, al, par)
    q_fp[here] = new
    v_fp[n * S + s], p_after = greedy_after(q_fp, row, A, p_before)
    policy[n * S + s] = p_after
    return CellUpdate(before, target, new, 0.0, al / par.fp, overflows, p_before, p_after)


@njit(cache=True, inline="always")
def update_float(q, v, counts, policy, par, n, s, a, sp, a_next, r, alpha):
    """:func:`update_fixed` in float64: alpha 1/k or the step's ``alpha``, eq. (9)."""
    S, A = par.n_states, par.n_actions
    row, here = (n * S + s) * A, (n * S + s) * A + a
    visits = counts[here] + 1
    counts[here] = visits
    p_before = policy[n * S + s]
    al = 1.0 / visits if par.inverse_visits else alpha
    target = q[(n * S + sp) * A + a_next] if par.sarsa else v[n * S + sp]
    new = eq9(q[here], r, target, al, par.gamma)
    q[here] = new
    v[n * S + s], p_after = greedy_after(q, row, A, p_before)
    policy[n * S + s] = p_after
    return CellUpdate(0, 0, 0, new, al, 0, p_before, p_after)
