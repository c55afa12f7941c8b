"""The paper's section 5.1 analyses, computed by running the project's own arithmetic.

* :func:`overflow_study` (5.1.2, Table 4): the value Q converges to for each gamma, with R = 1 on a
  single state that loops to itself (V(s') = Q), by iterating eq. (9) in float
  (:func:`~nxtsim.learning.fixedpoint.q_update_float`) until it stops changing: that is Table 4's
  ``Q_max`` = R / (1 - gamma). Then what the table leaves out, from eq. (10) itself
  (:func:`~nxtsim.learning.fixedpoint.q_update_fixed_terms`): where the fixed point really settles
  (truncating division stalls it below R / (1 - gamma)), the largest exact intermediate on the way
  and at the limit, whether it fits a ``bits``-bit long, what the brick's 32-bit run does (the
  first overflow, its term and Q), and the safe region of gamma, FP and the largest reward.
* :func:`precision_study` (5.1.3): fixed and float learners on the same random streams of a model.
* :func:`memory_study` (5.1.4): bytes of each task's tables against the NXT's 64 KB of RAM.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from nxtsim.learning.fixedpoint import (
    FP_DEFAULT,
    LONG_BITS,
    int_range,
    q_update_fixed_terms,
    q_update_float,
    to_fixed,
)

__all__ = [
    "TABLE4_GAMMAS",
    "TABLE4_PAPER",
    "NXT_RAM_BYTES",
    "converge_float",
    "converge_fixed",
    "overflow_study",
    "precision_study",
    "check_overflow_options",
    "check_precision_options",
    "memory_study",
]

TABLE4_GAMMAS = (0.5, 0.6, 0.7, 0.8, 0.9, 0.95, 0.99)
#: Table 4 as printed: Q_max in units of FP * R
TABLE4_PAPER = {0.5: 2.0, 0.6: 2.5, 0.7: 3.33, 0.8: 5.0, 0.9: 10.0, 0.95: 20.0, 0.99: 100.0}
NXT_RAM_BYTES = 64 * 1024  # the NXT's ARM7 has 64 KB of RAM
LONG_BYTES = 4  # an NXC long (Table 5: "Q-matrix cell size 4 bytes")
#: the smallest learning rate the overflow study iterates to convergence: eq. (9) takes about
#: 3200 / alpha steps at gamma 0.99 (2 million, some 8 s, at 0.001)
MIN_OVERFLOW_ALPHA = 0.001
#: the smallest FP for which every Table 4 gamma (0.99 too) stays below 1 in fixed point
MIN_OVERFLOW_FP = 100
EXACT_BITS = 128  # the width of the study's "exact" runs of eq. (10)
MAX_PRECISION_STEPS = 1_000_000  # steps of each learner in the precision study
MAX_PRECISION_SEEDS = 10_000  # learners of each arithmetic in the precision study
MAX_LOOP_STEPS = 10_000_000  # the self-loop's 30 / (alpha (1 - gamma)) steps


def converge_float(
    gamma: float, r: float = 1.0, alpha: float = 0.02, tol: float = 1e-12
) -> tuple[float, int]:
    """(limit, steps) of eq. (9) on the self-loop, iterated until a step changes Q by < tol."""
    q, steps = 0.0, 0
    while True:
        steps += 1
        new = q_update_float(q, r, q, alpha, gamma)
        if abs(new - q) < tol:
            return new, steps
        q = new


def converge_fixed(
    gamma: float,
    r: float = 1.0,
    alpha: float = 0.02,
    fp: int = FP_DEFAULT,
    bits: int = 64,
    max_steps: int = 1_000_000,
) -> dict:
    """Eq. (10) on the self-loop from Q = 0 until Q stops changing (or ``max_steps``).

    Returns ``q`` (fixed-point int), ``steps``, ``converged``, ``overflows`` (count of overflowed
    intermediates), ``first_overflow`` (step, Q before, term, exact, wrapped, or None) and the
    largest exact intermediate ``max_term`` / ``max_term_name``."""
    a_fp, g_fp, r_fp = to_fixed(alpha, fp), to_fixed(gamma, fp), to_fixed(r, fp)
    q, n_ov, first = 0, 0, None
    max_term, max_name = 0, ""
    for step in range(1, max_steps + 1):
        new, ov, terms = q_update_fixed_terms(q, r_fp, q, a_fp, g_fp, fp, bits)
        for name, v in terms.items():
            if abs(v) > max_term:
                max_term, max_name = abs(v), name
        if ov:
            n_ov += len(ov)
            if first is None:
                first = {"step": step, "q": q / fp, "term": ov[0].term, "exact": ov[0].exact,
                         "wrapped": ov[0].wrapped}  # fmt: skip
        if new == q:
            return {"q": q, "steps": step, "converged": True, "overflows": n_ov,
                    "first_overflow": first, "max_term": max_term, "max_term_name": max_name}  # fmt: skip
        q = new
    return {"q": q, "steps": max_steps, "converged": False, "overflows": n_ov,
            "first_overflow": first, "max_term": max_term, "max_term_name": max_name}  # fmt: skip


def _limit_terms(gamma: float, r: float, alpha: float, fp: int) -> tuple[int, str]:
    """Largest exact intermediate of eq. (10) with Q = V at the limit FP * R / (1 - gamma)."""
    qlim = to_fixed(r / (1.0 - gamma), fp)
    _, _, terms = q_update_fixed_terms(qlim, to_fixed(r, fp), qlim, to_fixed(alpha, fp),
                                       to_fixed(gamma, fp), fp, 128)  # fmt: skip
    name = max(terms, key=lambda k: abs(terms[k]))
    return abs(terms[name]), name


def _fits(gamma: float, r: float, alpha: float, fp: int, bits: int) -> bool:
    return _limit_terms(gamma, r, alpha, fp)[0] <= int_range(bits)[1]


def _number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _whole(v) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def max_overflow_reward(fp: int, alpha: float, gammas: Sequence[float] = TABLE4_GAMMAS) -> float:
    """The largest R_max whose eq. (10) intermediates, at the limit of the largest gamma, fit the
    study's 128-bit exact run (above it the "exact" figures would themselves wrap)."""
    lim, _ = _limit_terms(max(gammas), 1.0, alpha, fp)
    return int_range(EXACT_BITS)[1] / max(lim, 1) / 2  # / 2: margin for the run's way up


def check_overflow_options(fp: int, bits: int, alpha: float, r_max: float) -> None:
    """Raise OptionError (naming ``fp``, ``bits``, ``alpha`` or ``r_max``) for values the overflow
    study cannot honestly compute: an FP that rounds gamma 0.99 to 1 or cannot hold 1.0 in a
    ``bits``-bit long, a rate outside [0.001, 1] or one FP rounds to 0, a reward that rounds to 0
    or whose intermediates overflow even the study's 128-bit exact run."""
    from nxtsim.errors import OptionError

    if not (_whole(bits) and 8 <= bits <= 64):
        raise OptionError("bits", "must be an integer from 8 to 64", bits)
    hi = int_range(bits)[1]
    if not (_whole(fp) and MIN_OVERFLOW_FP <= fp <= hi):
        raise OptionError(
            "fp", f"must be an integer from {MIN_OVERFLOW_FP} (so that gamma 0.99 stays below 1) "
            f"to {hi} (the largest {bits}-bit long, so that 1.0 fits)", fp,
        )  # fmt: skip
    if not (_number(alpha) and MIN_OVERFLOW_ALPHA <= alpha <= 1.0 and to_fixed(alpha, fp) >= 1):
        raise OptionError(
            "alpha", f"must be in [{MIN_OVERFLOW_ALPHA:g}, 1] and at least 0.5 / FP = "
            f"{0.5 / fp:g} (smaller rates take millions of steps to converge)", alpha,
        )  # fmt: skip
    r_hi = max_overflow_reward(fp, alpha)
    if not (_number(r_max) and 0.5 / fp <= r_max <= r_hi and to_fixed(r_max, fp) >= 1):
        raise OptionError(
            "r_max", f"must be from 0.5 / FP = {0.5 / fp:g} (smaller rewards round to 0) to "
            f"{r_hi:.4g} (larger ones overflow the study's {EXACT_BITS}-bit exact run) at FP {fp}",
            r_max,
        )  # fmt: skip


def check_precision_options(
    steps: int, seeds: int, alpha: float, gamma: float, epsilon: float, fp: int
) -> None:
    """Raise OptionError for a precision-study option out of range (sizes bounded so that the
    study ends, the self-loop's 30 / (alpha (1 - gamma)) steps at most MAX_LOOP_STEPS)."""
    from nxtsim.errors import OptionError
    from nxtsim.runner.options import check_learning_parameters

    if not (_whole(steps) and 1 <= steps <= MAX_PRECISION_STEPS):
        raise OptionError("steps", f"must be an integer from 1 to {MAX_PRECISION_STEPS}", steps)
    if not (_whole(seeds) and 1 <= seeds <= MAX_PRECISION_SEEDS):
        raise OptionError("seeds", f"must be an integer from 1 to {MAX_PRECISION_SEEDS}", seeds)
    if not (_whole(fp) and 1 <= fp <= int_range(LONG_BITS)[1]):
        raise OptionError("fp", f"must be an integer from 1 to {int_range(LONG_BITS)[1]}", fp)
    check_learning_parameters(alpha=alpha, gamma=gamma, epsilon=epsilon)
    if not alpha > 0:
        raise OptionError("alpha", "must be in (0, 1]", alpha)
    if 30 / (alpha * (1 - gamma)) > MAX_LOOP_STEPS:
        name, value = ("gamma", gamma) if 1 - gamma < 1e-3 else ("alpha", alpha)
        raise OptionError(
            name, f"must leave alpha * (1 - gamma) at least {30 / MAX_LOOP_STEPS:g} (the "
            f"self-loop runs 30 / (alpha (1 - gamma)) steps, at most {MAX_LOOP_STEPS:,}; "
            f"alpha {alpha!r}, gamma {gamma!r})", value,
        )  # fmt: skip


def overflow_study(
    fp: int = FP_DEFAULT,
    bits: int = LONG_BITS,
    alpha: float = 0.02,
    r_max: float = 1.0,
    gammas: Sequence[float] = TABLE4_GAMMAS,
) -> dict:
    """Table 4 and the overflow limits (module docstring); JSON-able. The options are checked
    first (:func:`check_overflow_options`)."""
    check_overflow_options(fp, bits, alpha, r_max)
    hi = int_range(bits)[1]
    rows = [_gamma_row(g, fp, bits, alpha, r_max) for g in gammas]
    # safe region: the largest gamma (R = r_max) for several FP, the largest reward per gamma
    grid = np.round(np.arange(0.5, 0.9995, 0.0005), 4)
    fp_rows = []
    for f in sorted({100, 1000, fp, 10000, 100000}):
        ok = [float(g) for g in grid if _fits(float(g), r_max, alpha, f, bits)]
        fp_rows.append({"fp": f, "max_gamma": max(ok) if ok else None})
    r_rows = [{"gamma": g, "max_reward": round(hi / _limit_terms(g, 1.0, alpha, fp)[0], 4)}
              for g in gammas]  # fmt: skip
    return {
        "fp": fp,
        "bits": bits,
        "alpha": alpha,
        "r_max": r_max,
        "max_long": hi,
        "rows": rows,
        "safe_region": {
            "rule": "every intermediate of eq. (10) at Q = V = FP*R/(1-gamma) must be <= max_long; "
            "the largest is (FP - alpha_FP)*Q_FP or gamma_FP*V_FP, about FP^2 * R / (1 - gamma), "
            "so R / (1 - gamma) <= max_long / (FP * max(FP - alpha_FP, gamma_FP))",
            "max_gamma_by_fp": fp_rows,
            "max_reward_by_gamma": r_rows,
        },
    }


def _gamma_row(g: float, fp: int, bits: int, alpha: float, r_max: float) -> dict:
    """Table 4's row of ``gamma = g``: the float and exact fixed-point limits, the largest
    intermediate of eq. (10) on the way, and what a ``bits``-bit brick does."""
    q_float, float_steps = converge_float(g, r_max, alpha, tol=1e-12 * r_max)
    exact = converge_fixed(g, r_max, alpha, fp, bits=128)
    lim, lim_name = _limit_terms(g, r_max, alpha, fp)
    if exact["max_term"] >= lim:
        biggest, biggest_name = exact["max_term"], exact["max_term_name"]
    else:
        biggest, biggest_name = lim, lim_name
    brick = converge_fixed(g, r_max, alpha, fp, bits=bits, max_steps=max(exact["steps"], 1000))
    q_fixed = exact["q"] / fp / r_max
    return {
        "gamma": g,
        "q_max": round(q_float / r_max, 6),
        "q_max_paper": TABLE4_PAPER.get(g),
        "float_steps": float_steps,
        "q_fixed": round(q_fixed, 6),
        "truncation_bias": round(q_float / r_max - q_fixed, 6),
        "fixed_steps": exact["steps"],
        "max_intermediate": int(biggest),
        "max_intermediate_term": biggest_name,
        "fits_32bit": bool(biggest <= int_range(32)[1]),
        f"fits_{bits}bit": bool(biggest <= int_range(bits)[1]),
        "brick_overflows": brick["overflows"],
        "brick_first_overflow": brick["first_overflow"],
        "brick_q_final": brick["q"] / fp,
    }


def _self_loop(alpha: float, gamma: float, fp: int) -> dict:
    """Fixed point and float on the single-state self-loop (R = 1): truncation's downward bias."""
    from nxtsim.analysis.examples import single_state_model
    from nxtsim.analysis.vectorised import run_vectorised
    from nxtsim.learning.qlearning import Greedy

    loop = single_state_model(1.0)
    loop_steps = int(30 / (alpha * (1 - gamma)))
    lx = run_vectorised(loop, loop_steps, n_learners=1, exploration=Greedy(), alpha=alpha,
                        gamma=gamma, fp=fp)  # fmt: skip
    lf = run_vectorised(loop, loop_steps, n_learners=1, exploration=Greedy(), alpha=alpha,
                        gamma=gamma, arithmetic="float")  # fmt: skip
    return {
        "steps": loop_steps,
        "q_fixed": float(lx.q[0, 0, 0]),
        "q_float": float(lf.q[0, 0, 0]),
        "limit": 1.0 / (1.0 - gamma),
        "bias": float(lf.q[0, 0, 0] - lx.q[0, 0, 0]),
    }


def precision_study(
    model=None,
    *,
    steps: int = 2000,
    seeds: int = 20,
    seed: int = 0,
    alpha: float = 0.02,
    gamma: float = 0.9,
    epsilon: float = 0.3,
    fp: int = FP_DEFAULT,
) -> dict:
    """Fixed point against float64 on the same random streams (learner i of both runs draws the
    same uniforms). Trajectories part once a tiny Q difference changes a greedy choice, so the
    Q difference measures both rounding and that divergence. ``model`` defaults to the
    illustrative wander-1 model. Also the downward bias of truncation on the self-loop. The
    options are checked first (:func:`check_precision_options`)."""
    from nxtsim.analysis.examples import illustrative_wander1_model
    from nxtsim.analysis.model import value_iteration
    from nxtsim.analysis.vectorised import run_vectorised
    from nxtsim.learning.qlearning import EpsilonGreedy

    check_precision_options(steps, seeds, alpha, gamma, epsilon, fp)
    model = model if model is not None else illustrative_wander1_model()
    kw = dict(n_learners=seeds, seed=seed, alpha=alpha, gamma=gamma,
              exploration=EpsilonGreedy(epsilon), fp=fp)  # fmt: skip
    fx = run_vectorised(model, steps, arithmetic="fixed", **kw)
    fl = run_vectorised(model, steps, arithmetic="float", **kw)
    dq = fx.q - fl.q
    same_policy = (fx.policy == fl.policy).all(axis=1)
    sol = value_iteration(model, gamma)
    opt = np.array([[a in sol.policy_sets[s] for s, a in enumerate(p)] for p in fx.policy])
    optf = np.array([[a in sol.policy_sets[s] for s, a in enumerate(p)] for p in fl.policy])
    return {
        "model": model.provenance.get("source"),
        "steps": steps,
        "seeds": seeds,
        "alpha": alpha,
        "gamma": gamma,
        "epsilon": epsilon,
        "fp": fp,
        "max_abs_dq": float(np.abs(dq).max()),
        "mean_abs_dq": float(np.abs(dq).mean()),
        "mean_dq": float(dq.mean()),
        "max_rel_dq": float((np.abs(dq) / np.maximum(np.abs(fl.q), 1e-9)).max()),
        "policy_agreement": float(same_policy.mean()),
        "optimal_fixed": float(opt.all(axis=1).mean()),
        "optimal_float": float(optf.all(axis=1).mean()),
        "self_loop": _self_loop(alpha, gamma, fp),
    }


def memory_study(tasks: Sequence[str] | None = None, long_bytes: int = LONG_BYTES) -> dict:
    """Bytes of each task's tables on the brick with ``long_bytes``-byte cells: Q (S x A), V (S),
    Policy (S), exploration counts (S x A), frequentist counts (S x A x S')."""
    from nxtsim.controller.registry import PAPER_TASKS, controller_info

    rows = []
    for name in tasks or list(PAPER_TASKS):
        t = controller_info(name)
        S, A = t.n_states, t.n_actions
        tables = {
            "Q": S * A * long_bytes,
            "V": S * long_bytes,
            "Policy": S * long_bytes,
            "exploration": S * A * long_bytes,
            "frequentist": S * A * S * long_bytes,
        }
        core = tables["Q"] + tables["V"] + tables["Policy"] + tables["exploration"]
        total = core + tables["frequentist"]
        rows.append(
            {
                "task": t.name,
                "n_states": S,
                "n_actions": A,
                "bytes": tables,
                "learning_bytes": core,
                "total_bytes": total,
                "learning_percent": round(100.0 * core / NXT_RAM_BYTES, 3),
                "total_percent": round(100.0 * total / NXT_RAM_BYTES, 3),
            }
        )
    return {"ram_bytes": NXT_RAM_BYTES, "long_bytes": long_bytes, "rows": rows}
