"""Integer fixed-point arithmetic with C semantics, as the NXT brick does it (paper section 5.1).

The paper's NXC program stores R, alpha, gamma, Q and V as integers scaled by ``FP = 10000`` and
evaluates eq. (10)::

    Q[s][a]_FP = (FP - alpha_FP) * Q[s][a]_FP / FP  +  alpha_FP * (R_FP + gamma_FP * V[s']_FP / FP) / FP

with 32-bit signed ``long`` variables: every product and sum wraps around in two's complement and
every division truncates toward zero (C99), which is *not* Python's ``//`` (floor) for negative
operands. The helpers here use Python integers (unbounded) and emulate those rules explicitly, so
the result is bit for bit what the brick computes. Overflow is never saturated nor "fixed": every
intermediate whose exact value leaves the signed range is reported with its exact and its wrapped
value, and the wrapped value is what the computation carries on with.

Rounding of real constants into fixed point (:func:`to_fixed`) is round-to-nearest with ties away
from zero (what ``(long)(x * FP + 0.5)`` does for positive x, extended symmetrically to negative x).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

__all__ = [
    "FP_DEFAULT",
    "LONG_BITS",
    "OverflowEvent",
    "c_div",
    "wrap_int",
    "int_range",
    "to_fixed",
    "from_fixed",
    "q_update_fixed",
    "q_update_fixed_terms",
    "q_update_float",
]

#: the paper's fixed-point scale: 4 decimal digits (section 5.1.1, Table 5)
FP_DEFAULT = 10000
#: width of an NXC ``long`` (bits, signed two's complement)
LONG_BITS = 32


@dataclass(frozen=True)
class OverflowEvent:
    """One intermediate of eq. (10) whose exact value did not fit the signed ``bits``-bit range."""

    term: str
    exact: int
    wrapped: int

    def as_dict(self) -> dict:
        return asdict(self)


def int_range(bits: int = LONG_BITS) -> tuple[int, int]:
    """The (min, max) of a signed two's-complement integer of ``bits`` bits."""
    if bits < 2:
        raise ValueError(f"bits must be >= 2, got {bits}")
    return -(1 << (bits - 1)), (1 << (bits - 1)) - 1


def wrap_int(x: int, bits: int = LONG_BITS) -> int:
    """``x`` reduced to a signed ``bits``-bit two's-complement integer (what a C ``long`` keeps).

    >>> wrap_int(2**31)
    -2147483648
    >>> wrap_int(-(2**31) - 1)
    2147483647
    """
    x = int(x)
    half = 1 << (bits - 1)
    return ((x + half) & ((1 << bits) - 1)) - half


def c_div(a: int, b: int) -> int:
    """Integer division truncating toward zero, as C99 and NXC do (``-7 / 2 == -3``, not -4).

    Raises ZeroDivisionError for ``b == 0`` (on the brick that is undefined behaviour).
    """
    a = int(a)
    b = int(b)
    if b == 0:
        raise ZeroDivisionError("c_div by zero")
    q = abs(a) // abs(b)
    return q if (a >= 0) == (b > 0) else -q


def to_fixed(x: float, fp: int = FP_DEFAULT) -> int:
    """The fixed-point integer of the real ``x``: ``x * fp`` rounded to nearest, ties away from zero.

    >>> to_fixed(0.02), to_fixed(-0.7), to_fixed(0.00005), to_fixed(-0.00005)
    (200, -7000, 1, -1)
    """
    v = abs(float(x)) * fp
    if not math.isfinite(v):
        raise ValueError(f"cannot convert {x!r} to fixed point")
    n = math.floor(v)
    if v - n >= 0.5:
        n += 1
    return int(n) if x >= 0 else -int(n)


def from_fixed(q: int, fp: int = FP_DEFAULT) -> float:
    """The real value of a fixed-point integer (``q / fp``)."""
    return q / fp


_RANGES = {b: (-(1 << (b - 1)), (1 << (b - 1)) - 1) for b in range(2, 65)}


def q_update_fixed_terms(
    q: int, r: int, v_sp: int, alpha: int, gamma: int, fp: int = FP_DEFAULT, bits: int = LONG_BITS
) -> tuple[int, list[OverflowEvent], dict[str, int]]:
    """Eq. (10) step by step; returns ``(new_q, overflows, exact_terms)``.

    ``exact_terms`` maps each intermediate's name to its exact (unwrapped) value, computed from the
    wrapped operands the brick would really hold at that point: it is what an analysis of the
    largest intermediate needs. Names, in evaluation order (C evaluates ``x * y / FP`` as
    ``(x * y) / FP``)::

        "FP-alpha", "(FP-alpha)*Q", "(FP-alpha)*Q/FP", "gamma*V", "gamma*V/FP", "R+gamma*V/FP",
        "alpha*(R+gamma*V/FP)", "alpha*(R+gamma*V/FP)/FP", "sum"
    """
    overflows: list[OverflowEvent] = []
    exact: dict[str, int] = {}
    lo, hi = int_range(bits)

    def keep(name: str, value: int) -> int:
        exact[name] = value
        w = wrap_int(value, bits)
        if not lo <= value <= hi:
            overflows.append(OverflowEvent(name, value, w))
        return w

    q, r, v_sp, alpha, gamma = (wrap_int(x, bits) for x in (q, r, v_sp, alpha, gamma))
    one_minus = keep("FP-alpha", fp - alpha)
    t1 = keep("(FP-alpha)*Q", one_minus * q)
    t1 = keep("(FP-alpha)*Q/FP", c_div(t1, fp))
    t2 = keep("gamma*V", gamma * v_sp)
    t2 = keep("gamma*V/FP", c_div(t2, fp))
    t2 = keep("R+gamma*V/FP", r + t2)
    t2 = keep("alpha*(R+gamma*V/FP)", alpha * t2)
    t2 = keep("alpha*(R+gamma*V/FP)/FP", c_div(t2, fp))
    new_q = keep("sum", t1 + t2)
    return new_q, overflows, exact


def q_update_fixed(
    q: int, r: int, v_sp: int, alpha: int, gamma: int, fp: int = FP_DEFAULT, bits: int = LONG_BITS
) -> tuple[int, list[OverflowEvent]]:
    """One Q-learning update in the paper's fixed point, eq. (10), exactly as NXC computes it.

    All arguments are fixed-point integers (already multiplied by ``fp``): ``q`` = Q(s,a),
    ``r`` = R, ``v_sp`` = V(s') (or Q(s',a') for SARSA), ``alpha`` and ``gamma`` scaled by ``fp``.
    Each product and sum is wrapped to ``bits`` bits, each division truncates toward zero. Returns
    the new Q(s,a) and the list of intermediates that overflowed (empty when none did).

    >>> q_update_fixed(0, 10000, 0, 200, 9000)   # Q=0, R=1, V=0, alpha=0.02, gamma=0.9
    (200, [])
    """
    lo, hi = _RANGES.get(bits) or int_range(bits)
    # fast path: every operand and intermediate inside the range, so no wrap can happen and the
    # result equals the step-by-step evaluation below; otherwise take that evaluation
    one_minus = fp - alpha
    t1 = one_minus * q
    g = gamma * v_sp
    if (
        lo <= q <= hi
        and lo <= r <= hi
        and lo <= v_sp <= hi
        and lo <= alpha <= hi
        and lo <= gamma <= hi
        and lo <= one_minus <= hi
        and lo <= t1 <= hi
        and lo <= g <= hi
        and fp > 0
    ):
        t1 = t1 // fp if t1 >= 0 else -(-t1 // fp)
        t2 = r + (g // fp if g >= 0 else -(-g // fp))
        if lo <= t2 <= hi:
            p = alpha * t2
            if lo <= p <= hi:
                total = t1 + (p // fp if p >= 0 else -(-p // fp))
                if lo <= total <= hi:
                    return total, []
    new_q, overflows, _ = q_update_fixed_terms(q, r, v_sp, alpha, gamma, fp, bits)
    return new_q, overflows


def q_update_float(q: float, r: float, v_sp: float, alpha: float, gamma: float) -> float:
    """Eq. (9) in float64: ``(1 - alpha) * Q + alpha * (R + gamma * V(s'))``.

    The operation order is fixed (the vectorised learner uses the same one, so both agree exactly).
    """
    return (1.0 - alpha) * q + alpha * (r + gamma * v_sp)
