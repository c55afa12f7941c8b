"""The learner core's data: its constants (:class:`LearnerParams`), a run's tables (:class:`Tables`)
and what an update did (:class:`CellUpdate`), with the Python that fills them from a scalar
:class:`~nxtsim.learning.qlearning.Learner` (no numba here; :mod:`nxtsim.learning.core` re-exports
all of it).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from nxtsim.learning.schedules import InverseVisits
from nxtsim.learning.streams import FIELD_BITS

__all__ = [
    "LearnerParams",
    "Tables",
    "CellUpdate",
    "PARAMS_DTYPE",
    "learner_params",
    "params_record",
    "field_threshold",
    "division_magic",
    "overflow_free",
]


class LearnerParams(NamedTuple):
    """A learner's constants as the compiled core reads them (one per run, the same for all the
    learners of a loop). Fixed-point quantities end in ``_fp`` (integers scaled by ``fp``)."""

    n_states: int
    n_actions: int
    fixed: bool  # eq. (10) in fixed point, else eq. (9) in float64
    sarsa: bool  # the target is Q(s', a_next), else V(s')
    inverse_visits: bool  # alpha = 1/k of the cell's visits k, else the step's alpha
    fp: int  # FP, the fixed-point scale (paper: 10000)
    fp_magic: np.uint64  # division_magic(fp) when bits <= 32, else 0 (divide for real)
    bits: int  # width of the brick's signed integers (paper: 32)
    checked: bool  # False where overflow_free proved that no intermediate leaves the range
    gamma_fp: int
    gamma: float
    explore_below: int  # field_threshold(epsilon): explore when the 21-bit field u0 is below
    least_below: int  # field_threshold(least_explored): when exploring, take the least explored


class Tables(NamedTuple):
    """The tables of N learners of ``S`` states and ``A`` actions, flat: Q(s, a) of learner n at
    ``(n * S + s) * A + a``, V(s) and Policy(s) at ``n * S + s`` (0-based actions). Only the
    arithmetic's own Q and V are used (the others may be one-entry dummies)."""

    q_fp: np.ndarray  # int64, Q in fixed point
    q: np.ndarray  # float64, Q in reward units
    v_fp: np.ndarray  # int64
    v: np.ndarray  # float64
    policy: np.ndarray  # int64, 0-based actions
    counts: np.ndarray  # int64, the exploration counts (updates of each (s, a))


class CellUpdate(NamedTuple):
    """What :func:`update_fixed` or :func:`update_float` did to one learner's (s, a)."""

    q_before_fp: int  # Q(s, a) before (fixed point; 0 in float)
    target_fp: int  # V(s') or Q(s', a_next) (fixed point; 0 in float)
    q_after_fp: int  # Q(s, a) after (fixed point; 0 in float)
    q_after: float  # Q(s, a) after (float; 0.0 in fixed point)
    alpha: float  # the alpha used, in reward units
    overflows: int  # intermediates of eq. (10) that left the range
    policy_before: int  # Policy(s) before and after (0-based)
    policy_after: int


def field_threshold(p: float) -> int:
    """The integer ``E`` with ``m / 2**21 < p  <=>  m < E`` for every 21-bit ``m``."""
    return int(np.ceil(min(max(float(p), 0.0), 1.0) * (1 << FIELD_BITS)))


def division_magic(d: int) -> int:
    """The multiplier ``c = ceil(2**64 / d)`` that divides by ``d`` (2 <= d <= 2**32) with one
    multiplication: ``n // d == (n * c) >> 64`` for every ``0 <= n < 2**32``; 0 for other ``d``
    (the core then divides for real).

    Proof: ``c = (2**64 + e) / d`` with ``0 <= e < d``; for ``n = k d + r`` (``0 <= r < d``),
    ``n c / 2**64 = k + r / d + e n / (d 2**64) < k + (d - 1) / d + 2**-32 <= k + 1`` as
    ``1 / d >= 2**-32``, and it is ``>= k``. Every dividend of eq. (10) whose quotient is used is
    the magnitude of a ``bits``-bit value (``bits <= 32``), so below ``2**32``."""
    d = int(d)
    return -(-(1 << 64) // d) if 2 <= d <= 1 << 32 else 0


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


#: LearnerParams as a numpy record (a loop called once per step reads its type faster)
PARAMS_DTYPE = np.dtype([("n_states", np.int64), ("n_actions", np.int64), ("fixed", np.bool_),
                         ("sarsa", np.bool_), ("inverse_visits", np.bool_), ("fp", np.int64),
                         ("fp_magic", np.uint64), ("bits", np.int64), ("checked", np.bool_),
                         ("gamma_fp", np.int64), ("gamma", np.float64),
                         ("explore_below", np.int64), ("least_below", np.int64)])  # fmt: skip


def params_record(par: LearnerParams) -> np.ndarray:
    """``par`` as a one-element structured array of :data:`PARAMS_DTYPE` (the compiled code
    reads ``record[0].fp`` as it reads ``par.fp``)."""
    rec = np.zeros(1, dtype=PARAMS_DTYPE)
    for name in LearnerParams._fields:
        rec[0][name] = getattr(par, name)
    return rec


def learner_params(learner, n_states: int | None = None, checked: bool = True) -> LearnerParams:
    """The :class:`LearnerParams` of a scalar :class:`~nxtsim.learning.qlearning.Learner`'s
    configuration (``checked=False`` only where :func:`overflow_free` holds)."""
    ex, fp, bits = learner.exploration, int(learner.fp), int(learner.bits)
    return LearnerParams(
        n_states=int(n_states if n_states is not None else learner.n_states),
        n_actions=int(learner.n_actions), fixed=bool(learner.fixed),
        sarsa=learner.algorithm == "sarsa",
        inverse_visits=isinstance(learner.alpha_schedule, InverseVisits), fp=fp,
        fp_magic=np.uint64(division_magic(fp) if bits <= 32 else 0), bits=bits,
        checked=bool(checked), gamma_fp=int(learner.gamma_fp), gamma=float(learner.gamma),
        explore_below=field_threshold(ex.epsilon), least_below=field_threshold(ex.least_explored),
    )  # fmt: skip
