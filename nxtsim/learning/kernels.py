"""Compiled pieces of Fig. 1 shared by every vectorised learner (numba, compiled once and cached).

Each function here is the scalar rule of :mod:`nxtsim.learning.qlearning`,
:mod:`nxtsim.learning.fixedpoint` and :mod:`nxtsim.learning.streams` written once more in integer
and float64 arithmetic that numba compiles, so that a loop over many learners runs at machine speed
and gives the same numbers bit for bit:

* :func:`stream_word`: word ``k`` of a counter-based stream (SplitMix64, uint64 wrap);
* :func:`choose`: the action a selection word gives (epsilon-greedy, least-explored), with the
  21-bit fields compared as integers (``u0 < epsilon`` is ``m0 < ceil(epsilon * 2**21)``, exact);
* :func:`update_fixed`: eq. (10) term by term, every intermediate wrapped to ``bits`` bits and
  counted when its exact value left the range, divisions truncating toward zero;
  :func:`update_fixed_magic` the same with each division a multiplication (:func:`division_magic`,
  proven equal);
* :func:`update_float`: eq. (9) in the operation order of
  :func:`~nxtsim.learning.fixedpoint.q_update_float` (numba does not contract it to fused
  multiply-adds without ``fastmath``, so the roundings are the same);
* :func:`greedy_after`: V(s) and Policy(s) after Q(s, a) changed (the lowest-numbered max).

The tests run the compiled loops against the scalar learner row by row. The pieces of the
specialised loop of :mod:`nxtsim.analysis.vector_kernel` are inlined into it (``inline="always"``):
a call per Q-update costs more than the update.
"""

from __future__ import annotations

import numpy as np
from llvmlite import ir
from numba import njit, types
from numba.extending import intrinsic

from nxtsim.learning.fixedpoint import FP_DEFAULT

__all__ = [
    "KIND_EXPLOIT",
    "KIND_EXPLORE",
    "KIND_LEAST",
    "FIELD_BITS",
    "FIELD_MASK",
    "GOLDEN_U64",
    "field_threshold",
    "division_magic",
    "mix64",
    "stream_word",
    "choose",
    "update_fixed",
    "update_fixed_unchecked",
    "update_fixed_magic",
    "update_fixed_wrapped",
    "greedy_after_inlined",
    "overflow_free",
    "update_float",
    "greedy_after",
]

KIND_EXPLOIT, KIND_EXPLORE, KIND_LEAST = 0, 1, 2  # how an action was chosen
FIELD_BITS = 21  # bits of each selection field (as in nxtsim.learning.streams)

GOLDEN_U64 = np.uint64(0x9E3779B97F4A7C15)  # SplitMix64's Weyl increment
_C1 = np.uint64(0xBF58476D1CE4E5B9)
_C2 = np.uint64(0x94D049BB133111EB)
FIELD_MASK = np.uint64((1 << FIELD_BITS) - 1)


def field_threshold(p: float) -> int:
    """The integer ``E`` with ``m / 2**21 < p  <=>  m < E`` for every 21-bit ``m``."""
    return int(np.ceil(min(max(float(p), 0.0), 1.0) * (1 << FIELD_BITS)))


@njit(cache=True, inline="always")
def mix64(z):
    """SplitMix64's finaliser of a uint64 (wrapping)."""
    z = (z ^ (z >> np.uint64(30))) * _C1
    z = (z ^ (z >> np.uint64(27))) * _C2
    return z ^ (z >> np.uint64(31))


@njit(cache=True)
def stream_word(key, k):
    """Word ``k`` (0-based) of the stream ``key``: ``mix64(key + (k + 1) * GOLDEN)``."""
    return mix64(key + np.uint64(k + 1) * GOLDEN_U64)


@njit(cache=True)
def choose(w, greedy, counts, base, e_explore, e_least, n_actions):
    """(0-based action, kind) of the selection word ``w`` (see the module doc); the state's
    exploration counts are ``counts[base : base + n_actions]`` (flat arrays: a view per call
    would cost two reference-count updates). The common choice is made without a branch (a
    random branch costs more than the few operations it saves)."""
    explore = np.int64(w >> np.uint64(43)) < e_explore
    uniform = (np.int64((w >> np.uint64(1)) & FIELD_MASK) * n_actions) >> FIELD_BITS
    if explore and np.int64((w >> np.uint64(22)) & FIELD_MASK) < e_least:
        best = 0
        for j in range(1, n_actions):
            if counts[base + j] < counts[base + best]:
                best = j
        return best, KIND_LEAST
    return (uniform if explore else greedy), np.int64(explore)


@njit(cache=True)
def _wrap(x, half, mask):
    return ((x + half) & mask) - half


@njit(cache=True, inline="always")
def _wrap_counted(x, half, mask):
    """``x`` wrapped to the range, and 1 if that changed it (an overflow), else 0."""
    wrapped = _wrap(x, half, mask)
    return wrapped, np.int64(wrapped != x)


def division_magic(d: int) -> int:
    """The multiplier ``c = ceil(2**64 / d)`` that divides by ``d`` (2 <= d <= 2**32) with one
    multiplication: ``n // d == (n * c) >> 64`` for every ``0 <= n < 2**32``; 0 for other ``d``
    (the compiled loops then divide for real).

    Proof: ``c = (2**64 + e) / d`` with ``0 <= e < d``; for ``n = k d + r`` (``0 <= r < d``),
    ``n c / 2**64 = k + r / d + e n / (d 2**64) < k + (d - 1) / d + 2**-32 <= k + 1`` as
    ``1 / d >= 2**-32``, and it is ``>= k``. Every dividend of eq. (10) that is used is the
    magnitude of a ``bits``-bit value (``bits <= 32``), so below ``2**32``."""
    d = int(d)
    return -(-(1 << 64) // d) if 2 <= d <= 1 << 32 else 0


@intrinsic
def _mul_high(typingctx, a, b):
    """The high 64 bits of the 128-bit product of two uint64 (one ``mul`` instruction)."""

    def codegen(context, builder, signature, args):
        wide = ir.IntType(128)
        product = builder.mul(builder.zext(args[0], wide), builder.zext(args[1], wide))
        return builder.trunc(builder.lshr(product, ir.Constant(wide, 64)), ir.IntType(64))

    return types.uint64(types.uint64, types.uint64), codegen


@njit(cache=True)
def _cdiv(x, d):
    """Division by a positive ``d`` truncating toward zero. The paper's scale is a constant here,
    so that the compiler turns its division into a multiplication (the rest divide for real);
    the signs are handled without a branch (the signs of Q values are random)."""
    sign = x >> 63  # 0 or -1: |x| and the sign restored without a branch
    ax = np.uint64((x ^ sign) - sign)
    if d == FP_DEFAULT:
        q = np.int64(ax // np.uint64(FP_DEFAULT))
    else:
        q = np.int64(ax // np.uint64(d))
    return (q ^ sign) - sign


@njit(cache=True, inline="always")
def _cdiv_magic(x, magic):
    """:func:`_cdiv` by the ``d`` whose :func:`division_magic` is ``magic``, for ``|x| < 2**32``."""
    sign = x >> 63
    q = np.int64(_mul_high(np.uint64((x ^ sign) - sign), magic))
    return (q ^ sign) - sign


@njit(cache=True, inline="always")
def _all_in_range(bits, q, r, v, alpha, gamma, one_minus, t1, g, t2, p, total):
    """Whether the operands and exact intermediates of eq. (10) are all in the ``bits``-bit range:
    ``x`` is iff ``x + half`` is in ``[0, 2**bits)``, so one shift of the OR of all tells (beside
    the computation, off its critical path)."""
    half = np.int64(1) << (bits - 1)
    spread = ((q + half) | (r + half) | (v + half) | (alpha + half) | (gamma + half)
              | (one_minus + half) | (t1 + half) | (g + half) | (t2 + half) | (p + half)
              | (total + half))  # fmt: skip
    return (spread >> bits) == 0


@njit(cache=True)
def update_fixed(q, r, v, alpha, gamma, fp, bits):
    """Eq. (10) on int64 operands; returns (new Q, overflowed intermediates), as
    :func:`~nxtsim.learning.fixedpoint.q_update_fixed`: when every operand and intermediate is in
    the ``bits``-bit range the exact values are the result; otherwise
    :func:`update_fixed_wrapped` takes it term by term."""
    one_minus = fp - alpha
    t1 = one_minus * q
    g = gamma * v
    t2 = r + _cdiv(g, fp)
    p = alpha * t2
    total = _cdiv(t1, fp) + _cdiv(p, fp)
    if _all_in_range(bits, q, r, v, alpha, gamma, one_minus, t1, g, t2, p, total):
        return total, 0
    return update_fixed_wrapped(q, r, v, alpha, gamma, fp, bits)


@njit(cache=True, inline="always")
def update_fixed_magic(q, r, v, alpha, gamma, fp, magic, bits, checked):
    """Eq. (10) with every division by the multiplier ``magic = division_magic(fp) != 0``:
    (new Q, in range). Unless ``checked`` (the run is :func:`overflow_free`), or while every
    operand and intermediate is in the ``bits``-bit range, ``in range`` is True and the new Q is
    :func:`update_fixed`'s: each division then has a dividend below ``2**32`` (``bits <= 32``).
    Otherwise the caller takes :func:`update_fixed_wrapped`'s result (a call on that rare path
    keeps the caller's loop small and quick to compile)."""
    one_minus = fp - alpha
    t1 = one_minus * q
    g = gamma * v
    t2 = r + _cdiv_magic(g, magic)
    p = alpha * t2
    total = _cdiv_magic(t1, magic) + _cdiv_magic(p, magic)
    return total, not checked or _all_in_range(bits, q, r, v, alpha, gamma, one_minus, t1, g, t2,
                                               p, total)  # fmt: skip


@njit(cache=True)
def update_fixed_wrapped(q, r, v, alpha, gamma, fp, bits):
    """Eq. (10) as :func:`~nxtsim.learning.fixedpoint.q_update_fixed_terms`: the operands are
    first wrapped to ``bits`` bits (uncounted), then each of the nine intermediates is, and
    counted when its exact value left the range."""
    half = np.int64(1) << (bits - 1)
    mask = (np.int64(1) << bits) - 1
    q, r, v = _wrap(q, half, mask), _wrap(r, half, mask), _wrap(v, half, mask)
    alpha, gamma = _wrap(alpha, half, mask), _wrap(gamma, half, mask)
    one_minus, n1 = _wrap_counted(fp - alpha, half, mask)
    t1, n2 = _wrap_counted(one_minus * q, half, mask)
    t1, n3 = _wrap_counted(_cdiv(t1, fp), half, mask)
    t2, n4 = _wrap_counted(gamma * v, half, mask)
    t2, n5 = _wrap_counted(_cdiv(t2, fp), half, mask)
    t2, n6 = _wrap_counted(r + t2, half, mask)
    t2, n7 = _wrap_counted(alpha * t2, half, mask)
    t2, n8 = _wrap_counted(_cdiv(t2, fp), half, mask)
    new, n9 = _wrap_counted(t1 + t2, half, mask)
    return new, n1 + n2 + n3 + n4 + n5 + n6 + n7 + n8 + n9


@njit(cache=True)
def update_fixed_unchecked(q, r, v, alpha, gamma, fp):
    """Eq. (10) where no intermediate can leave the range (the a priori bound of
    :func:`overflow_free` holds for the whole run): the exact values are the brick's."""
    return _cdiv((fp - alpha) * q, fp) + _cdiv(alpha * (r + _cdiv(gamma * v, fp)), fp)


def overflow_free(r_abs_max: int, alpha_fp_max: int, gamma_fp: int, fp: int, bits: int) -> bool:
    """Whether no intermediate of eq. (10) can overflow in a whole run from Q = 0.

    With ``0 <= alpha_FP <= FP``, ``0 <= gamma_FP < FP`` and ``|R| <= Rmax``, every ``|Q|, |V|``
    stays below ``B = Rmax / (1 - gamma_FP / FP)`` (eq. (10) is a convex mix of Q and a target of
    size at most ``Rmax + gamma B = B``, and truncation only shrinks it), and then every
    intermediate is at most ``FP (Rmax + B)`` in size."""
    if not (0 <= alpha_fp_max <= fp and 0 <= gamma_fp < fp):
        return False
    bound = r_abs_max * fp / (fp - gamma_fp) + 1
    return fp * (r_abs_max + bound) <= (1 << (bits - 1)) - 1


@njit(cache=True)
def update_float(q, r, v, alpha, gamma):
    """Eq. (9): ``(1 - alpha) * Q + alpha * (R + gamma * V(s'))``."""
    return (1.0 - alpha) * q + alpha * (r + gamma * v)


@njit(cache=True)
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


#: :func:`greedy_after` compiled into its caller
greedy_after_inlined = njit(cache=True, inline="always")(greedy_after.py_func)
