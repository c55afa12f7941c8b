"""The contact numbers fitted to a log's contact transitions P(s'|s,a), by simulation.

The simulator of the transitions is the contact study (:func:`nxtsim.analysis.contacts.
contact_study`): the log's task, uniformly random actions, in the arena, with the motors the
encoder fit found. For a candidate robot it gives counts of s' per (contact state, action).

The simulated likelihood of the log's counts is noisy (each simulation is a random walk), so it
is not optimised point by point. Instead (a response-surface fit):

1. the simulator runs at ``design`` points of a Latin hypercube over :data:`CONTACT_BOX` (scipy's
   ``qmc``, seeded), every point with the same seed (common random numbers: the same actions);
2. each (state, action) cell's next-state probabilities are a softmax of quadratics in the box
   coordinates, fitted by weighted least squares to the empirical logits of all the points;
3. scipy's ``differential_evolution`` (seeded, polished by L-BFGS-B) minimises the negative
   log-likelihood of the log's counts under that smooth surrogate;
4. a second design in a box around the first optimum refines the surrogate where it matters,
   and the fit is made again there.

The intervals count both noises: the fit is repeated ``BOOTSTRAP_ROUNDS`` times on the log's
counts resampled (multinomial, per cell) and every simulation's counts resampled, on the
surrogate over the whole box (seeded). A parameter is *pinned down* when its 95 % bootstrap
interval covers at most ``PIN_SHARE`` of the box (in box coordinates, log scale for the force and
the wheel friction). Otherwise the log does not settle it: the robot description's value is kept
when it is inside that interval (the others are refitted with it fixed). The flat directions are
the principal axes of the bootstrap's spread that reach across half the box. The profiles drawn
(the deviance 2 x (NLL - min) on the whole-box surrogate, the others minimised) count the log's
noise only.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

__all__ = [
    "CONTACT_BOX",
    "ContactFit",
    "Surrogate",
    "fit_contacts",
    "simulate_counts",
    "MIN_CONTACT_STEPS",
    "PIN_SHARE",
]

#: name -> (low, high, log scale): the search box, inside FIELD_RANGES (a test checks it)
CONTACT_BOX: dict[str, tuple[float, float, bool]] = {
    "touch_force_n": (0.3, 8.0, True),
    "wall_friction": (0.0, 1.5, False),
    "wheel_mu": (0.3, 1.8, True),
    "bumper_overlap_cm": (0.3, 5.0, False),  # > 0: sensing divides by the spacing
}
MIN_CONTACT_STEPS = 150  # steps begun in contact below which the contact numbers keep defaults
PIN_SHARE = 0.5  # a 95 % profile interval covering more of the box leaves the parameter unpinned
CHI2_95 = 3.841  # chi-square quantile, 1 degree of freedom
REFINE_HALF = 0.2  # half-width of the refining box (in box coordinates)
BOOTSTRAP_ROUNDS = 40  # refits on resampled counts for the intervals

Counts = dict[tuple[int, int], dict[int, int]]


def to_value(name: str, u: float) -> float:
    """The parameter value at box coordinate ``u`` (0..1)."""
    lo, hi, log = CONTACT_BOX[name]
    return (
        float(math.exp(math.log(lo) + u * (math.log(hi) - math.log(lo))))
        if log
        else (lo + u * (hi - lo))
    )


def to_unit(name: str, value: float) -> float:
    """The box coordinate of ``value`` (may fall outside 0..1)."""
    lo, hi, log = CONTACT_BOX[name]
    if log:
        return (math.log(max(value, 1e-9)) - math.log(lo)) / (math.log(hi) - math.log(lo))
    return (value - lo) / (hi - lo)


def simulate_counts(unit: dict[str, Any]) -> dict[str, Any]:
    """One simulation (a process-pool unit): the contact study's counts of s' per (s, a)."""
    from nxtsim.analysis.contacts import contact_study

    study = contact_study(
        unit["task"], unit["arena"], unit["steps"], unit["seed"], robot=unit["robot"],
        program_ms=unit["program_ms"],
    )  # fmt: skip
    counts: dict[str, dict[str, int]] = {}
    for x in study.samples:
        cell = counts.setdefault(f"{x.state},{x.action}", {})
        cell[str(x.next_state)] = cell.get(str(x.next_state), 0) + 1
    return {"index": unit["index"], "counts": counts}


def _features(u: np.ndarray) -> np.ndarray:
    """Quadratic features of box coordinates ``u`` (m, d): 1, u_i, u_i u_j (i <= j)."""
    u = np.atleast_2d(u)
    d = u.shape[1]
    cols = [np.ones(len(u))] + [u[:, i] for i in range(d)]
    cols += [u[:, i] * u[:, j] for i in range(d) for j in range(i, d)]
    return np.column_stack(cols)


@dataclass
class Surrogate:
    """Per cell: the next states, the reference one, and the quadratic logits' coefficients."""

    cells: dict[tuple[int, int], tuple[list[int], int, np.ndarray]]

    @classmethod
    def fit(
        cls, points: np.ndarray, sims: list[Counts], log: Counts, ridge: float = 1e-3
    ) -> Surrogate:
        """Weighted least squares of each cell's empirical logits over the design ``points``."""
        phi = _features(points)
        penalty = ridge * np.eye(phi.shape[1])
        penalty[0, 0] = 0.0
        cells = {}
        for cell in log:
            states = sorted(set(log[cell]).union(*(sim.get(cell, {}) for sim in sims)))
            m = np.array([[sim.get(cell, {}).get(k, 0) for k in states] for sim in sims], float)
            ref = int(np.argmax(m.sum(axis=0)))
            beta = np.zeros((len(states), phi.shape[1]))
            for k in range(len(states)):
                if k == ref:
                    continue
                y = np.log((m[:, k] + 0.5) / (m[:, ref] + 0.5))
                w = 1.0 / (1.0 / (m[:, k] + 0.5) + 1.0 / (m[:, ref] + 0.5))
                a = phi.T @ (phi * w[:, None]) + penalty
                beta[k] = np.linalg.solve(a, phi.T @ (w * y))
            cells[cell] = (states, ref, beta)
        return cls(cells)

    def probabilities(self, u: np.ndarray, cell: tuple[int, int]) -> dict[int, float]:
        states, _, beta = self.cells[cell]
        eta = beta @ _features(u)[0]
        p = np.exp(eta - eta.max())
        return dict(zip(states, (p / p.sum()).tolist(), strict=True))

    def nll(self, u: np.ndarray, log: Counts) -> float:
        """Negative log-likelihood of the log's counts at box coordinates ``u``."""
        phi = _features(u)[0]
        total = 0.0
        for cell, (states, _, beta) in self.cells.items():
            eta = beta @ phi
            logp = eta - eta.max() - math.log(np.exp(eta - eta.max()).sum())
            seen = log[cell]
            total -= sum(seen.get(k, 0) * logp[i] for i, k in enumerate(states))
        return float(total)


@dataclass
class ContactFit:
    """The fitted contact numbers, their profile intervals and what the log settles."""

    values: dict[str, float]
    interval: dict[str, tuple[float, float]]
    pinned: dict[str, bool]
    kept_default: list[str]
    deviance_min: float
    profiles: dict[str, tuple[list[float], list[float]]]  # values, deviance
    flat_directions: list[dict[str, float]] = field(default_factory=list)
    simulations: int = 0
    note: str = ""


def _optimise(
    sur: Surrogate, log: Counts, box: np.ndarray, seed: int, fixed: dict[int, float]
) -> tuple[np.ndarray, float]:
    """Minimise the surrogate NLL over the free coordinates inside ``box`` (d, 2)."""
    from scipy.optimize import differential_evolution

    free = [i for i in range(len(box)) if i not in fixed]

    def full(x: np.ndarray) -> np.ndarray:
        u = np.array([fixed.get(i, 0.0) for i in range(len(box))])
        u[free] = x
        return u

    if not free:  # every coordinate fixed: nothing to search
        u = full(np.zeros(0))
        return u, sur.nll(u, log)

    res = differential_evolution(
        lambda x: sur.nll(full(x), log), [tuple(box[i]) for i in free], seed=seed, tol=1e-7,
        popsize=20, maxiter=300, polish=True,
    )  # fmt: skip
    return full(res.x), float(res.fun)


def _run_design(points: np.ndarray, base_unit: dict[str, Any], run_units: Callable) -> list[Counts]:
    units = []
    for i, u in enumerate(points):
        robot = dict(base_unit["robot"])
        robot.update({n: to_value(n, float(x)) for n, x in zip(CONTACT_BOX, u, strict=True)})
        units.append({**base_unit, "robot": robot, "index": i})
    out: list[Counts] = [{} for _ in units]
    for result in run_units(simulate_counts, units):
        out[result["index"]] = {
            tuple(int(x) for x in key.split(",")): {int(k): v for k, v in cell.items()}
            for key, cell in result["counts"].items()
        }
    return out


def fit_contacts(
    log: Counts,
    base_unit: dict[str, Any],
    defaults: dict[str, float],
    run_units: Callable,
    design: int = 48,
    seed: int = 0,
) -> ContactFit:
    """Fit :data:`CONTACT_BOX`'s parameters to ``log``'s counts (module docstring).

    ``base_unit``: the simulation every design point shares (task, arena, steps, seed, the robot
    fields already fitted, program_ms); ``run_units(fn, units)`` yields ``fn(unit)`` per unit."""
    from scipy.stats import qmc

    names = list(CONTACT_BOX)
    d = len(names)
    full_box = np.array([[0.0, 1.0]] * d)
    p1 = qmc.LatinHypercube(d=d, seed=seed).random(design)
    s1 = _run_design(p1, base_unit, run_units)
    u1, _ = _optimise(Surrogate.fit(p1, s1, log), log, full_box, seed, {})
    box = np.column_stack([np.clip(u1 - REFINE_HALF, 0, 1), np.clip(u1 + REFINE_HALF, 0, 1)])
    p2 = box[:, 0] + qmc.LatinHypercube(d=d, seed=seed + 1).random(design) * (box[:, 1] - box[:, 0])
    s2 = _run_design(p2, base_unit, run_units)
    inside = np.all((p1 >= box[:, 0]) & (p1 <= box[:, 1]), axis=1)
    local = Surrogate.fit(
        np.vstack([p2, p1[inside]]), s2 + [s for s, ok in zip(s1, inside, strict=True) if ok], log
    )
    u, best = _optimise(local, log, box, seed, {})
    points, sims = np.vstack([p1, p2]), s1 + s2
    spread = _bootstrap(points, sims, log, u, seed)
    interval, pinned = {}, {}
    for j, name in enumerate(names):
        lo, hi = np.percentile(spread[:, j], [2.5, 97.5])
        lo, hi = min(lo, u[j]), max(hi, u[j])
        interval[name] = (to_value(name, lo), to_value(name, hi))
        pinned[name] = bool(hi - lo <= PIN_SHARE)
    kept, fixed = [], {}
    for j, name in enumerate(names):
        ud = to_unit(name, defaults[name])
        lo, hi = (to_unit(name, v) for v in interval[name])
        if not pinned[name] and lo <= ud <= hi:
            fixed[j] = ud
            kept.append(name)
    glob = Surrogate.fit(points, sims, log)
    if fixed:
        u, best = _optimise(glob, log, full_box, seed, fixed)
    values = {
        n: defaults[n] if n in kept else to_value(n, float(u[j])) for j, n in enumerate(names)
    }
    profiles = {n: _profile(glob, log, full_box, j, u, n) for j, n in enumerate(names)}
    return ContactFit(values, interval, pinned, kept, 2 * best, profiles,
                      _flat_directions(spread, names), 2 * design)  # fmt: skip


def _resample(counts: Counts, rng: np.random.Generator) -> Counts:
    """The same number of steps per cell, drawn from the cell's own frequencies."""
    out: Counts = {}
    for cell, seen in counts.items():
        keys = sorted(seen)
        n = sum(seen.values())
        draw = rng.multinomial(n, [seen[k] / n for k in keys]) if n else [0] * len(keys)
        out[cell] = {k: int(v) for k, v in zip(keys, draw, strict=True)}
    return out


def _bootstrap(
    points: np.ndarray,
    sims: list[Counts],
    log: Counts,
    u0: np.ndarray,
    seed: int,
    rounds: int = BOOTSTRAP_ROUNDS,
) -> np.ndarray:
    """The fit repeated on resampled log counts and resampled simulations (both noises), each
    time on the surrogate over the whole box from ``u0``: (rounds, d) box coordinates."""
    from scipy.optimize import minimize

    rng = np.random.default_rng([seed, 17])
    bounds = [(0.0, 1.0)] * len(u0)
    out = []
    for _ in range(rounds):
        log_b = _resample(log, rng)
        sur = Surrogate.fit(points, [_resample(s, rng) for s in sims], log_b)
        starts = [u0, *rng.random((2, len(u0)))]
        tries = [minimize(sur.nll, x0, args=(log_b,), method="L-BFGS-B", bounds=bounds)
                 for x0 in starts]  # fmt: skip
        out.append(min(tries, key=lambda r: r.fun).x)
    return np.array(out)


def _profile(
    sur: Surrogate,
    log: Counts,
    box: np.ndarray,
    j: int,
    u_best: np.ndarray,
    name: str,
    points: int = 11,
) -> tuple[list[float], list[float]]:
    """The deviance profile of coordinate ``j``: each grid value fixed, the others minimised
    (L-BFGS-B from the best point and from the previous grid value's solution)."""
    from scipy.optimize import minimize

    grid = np.linspace(box[j, 0], box[j, 1], points)
    free = [i for i in range(len(box)) if i != j]
    bounds = [tuple(box[i]) for i in free]
    nll, warm = [], u_best[free]
    for g in grid:

        def f(x: np.ndarray, g: float = float(g)) -> float:
            u = np.empty(len(box))
            u[j], u[free] = g, x
            return sur.nll(u, log)

        tries = [minimize(f, x0, method="L-BFGS-B", bounds=bounds) for x0 in (u_best[free], warm)]
        best = min(tries, key=lambda r: r.fun)
        warm = best.x
        nll.append(float(best.fun))
    low = min(min(nll), sur.nll(u_best, log))
    return [to_value(name, g) for g in grid], [round(2 * (v - low), 3) for v in nll]


def _flat_directions(spread: np.ndarray, names: list[str]) -> list[dict[str, float]]:
    """The principal axes of the bootstrap's spread (box coordinates) whose 95 % extent (2
    standard deviations either side) exceeds half the box: directions the log leaves open."""
    cov = np.cov(spread.T)
    eigval, eigvec = np.linalg.eigh(cov)
    out = []
    for lam, vec in sorted(zip(eigval, eigvec.T, strict=True), key=lambda t: -t[0]):
        if 4 * math.sqrt(max(lam, 0.0)) > PIN_SHARE:
            vec = vec if vec[np.argmax(np.abs(vec))] > 0 else -vec
            out.append({n: round(float(v), 2) for n, v in zip(names, vec, strict=True)})
    return out
