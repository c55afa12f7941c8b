"""``nxtsim reproduce --vary``: the paper's results under the numbers nobody has measured.

Each run draws every estimated robot field (:data:`nxtsim.robot.sources.ESTIMATED`, less those a
``--robot`` file pins) from its documented range, so each run has a robot of its own:

* **The draw.** Seeds are grouped in blocks of :data:`BLOCK` (0-19, 20-39, ...). Each block is one
  Latin hypercube of :data:`BLOCK` points over every estimated field
  (``scipy.stats.qmc.LatinHypercube``, seeded from the block), and seed ``s`` takes its point
  ``s % BLOCK``. So the same seed always gives the same robot (whatever ``--seeds`` and
  ``--first-seed`` are), and 20 seeds of one block spread every parameter evenly over its range.
  Pinning a field drops its column but leaves the others' draws as they were.
* **The rates.** Each experiment (Table 5 = wander-1, Table 6 = wander-2, the wander-3 clockwise
  share in A and in C) is a rate k/n with its 95 % Wilson score interval
  (:func:`nxtsim.analysis.contacts.wilson_interval`).
* **The sensitivity ranking.** For each parameter and experiment: Spearman's rank correlation
  between the parameter's drawn value and the run's 0/1 outcome. With a 0/1 outcome it is the
  point-biserial correlation of the ranks: the difference of the mean ranks of the runs that
  succeeded and those that failed, scaled to -1..1 (a normalised Mann-Whitney U). It is chosen
  because it needs no model (a logistic fit on 20 runs and 30 parameters would not converge), it
  does not depend on the parameter's units or scale, and on a Latin hypercube the parameters are
  nearly uncorrelated, so each correlation reads one parameter's own effect. With n runs and no
  effect, |rho| exceeds ``1.96 / sqrt(n - 1)`` one time in 20 (:func:`noise_level`): with 30
  parameters, one or two pass it by chance, so the ranking says where to measure first, not what
  is proven. Parameters are ranked by their largest |rho| over the experiments.
"""

from __future__ import annotations

import math
import zlib
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from nxtsim.analysis.contacts import wilson_interval
from nxtsim.analysis.reproduce import CASES, Case
from nxtsim.robot.sources import ESTIMATED, estimated_fields
from nxtsim.robot.spec import RobotSpec

__all__ = [
    "BLOCK",
    "draw_robots",
    "experiments",
    "sensitivity",
    "noise_level",
    "spearman",
    "format_vary_report",
    "plot_sensitivity",
]

BLOCK = 20  # seeds per Latin hypercube


def _block_points(block: int) -> np.ndarray:
    """The hypercube of one block of seeds: BLOCK x len(ESTIMATED) points in [0, 1)."""
    from scipy.stats import qmc  # only --vary needs scipy

    rng = np.random.default_rng([block, zlib.crc32(b"reproduce --vary")])
    try:
        sampler = qmc.LatinHypercube(len(ESTIMATED), rng=rng)
    except TypeError:  # scipy before 1.15 names it seed
        sampler = qmc.LatinHypercube(len(ESTIMATED), seed=rng)
    return sampler.random(BLOCK)


def draw_robots(seeds: Sequence[int], pinned: frozenset[str] = frozenset()) -> dict[int, dict]:
    """Each seed's drawn estimated fields (name -> value), less the ``pinned`` ones."""
    default = RobotSpec()
    blocks: dict[int, np.ndarray] = {}
    names = list(ESTIMATED)
    kept = estimated_fields(pinned)
    robots = {}
    for seed in seeds:
        block, row = divmod(int(seed), BLOCK)
        if block not in blocks:
            blocks[block] = _block_points(block)
        point = blocks[block][row]
        robot = {}
        for name in kept:
            est = ESTIMATED[name]
            value = est.low + float(point[names.index(name)]) * (est.high - est.low)
            robot[name] = round(value) if isinstance(getattr(default, name), int) else value
        robots[int(seed)] = robot
    return robots


def _ranks(x: np.ndarray) -> np.ndarray:
    """Ranks 1..n of ``x``, ties sharing their mean rank."""
    order = np.argsort(x, kind="stable")
    ranks = np.empty(len(x))
    ranks[order] = np.arange(1, len(x) + 1)
    for value in np.unique(x):
        tie = x == value
        ranks[tie] = ranks[tie].mean()
    return ranks


def spearman(x: Sequence[float], y: Sequence[float]) -> float | None:
    """Spearman's rank correlation of ``x`` and ``y``; None when either is constant."""
    rx, ry = _ranks(np.asarray(x, dtype=float)), _ranks(np.asarray(y, dtype=float))
    sx, sy = rx.std(), ry.std()
    if sx == 0 or sy == 0:
        return None
    return float(((rx - rx.mean()) * (ry - ry.mean())).mean() / (sx * sy))


def noise_level(n: int) -> float:
    """The |rho| that no effect exceeds 19 times in 20 over ``n`` runs (1.96 / sqrt(n - 1))."""
    return 1.96 / math.sqrt(n - 1) if n > 1 else 1.0


def _rows_of(results: list[dict], case: Case) -> list[dict]:
    return [r for r in results if r["task"] == case.task and r["arena"] == case.arena]


def experiments(results: list[dict]) -> list[dict]:
    """Each paper experiment as a rate: matched of runs, its 95 % Wilson interval, and the runs."""
    out = []
    for case in CASES:
        rows = _rows_of(results, case)
        outcomes = [int(case.succeeded(r)) for r in rows]
        k, n = sum(outcomes), len(outcomes)
        lo, hi = wilson_interval(k, n)
        out.append({
            "key": case.key, "task": case.task, "arena": case.arena, "expected": case.expected,
            "matched": k, "runs": n, "rate": k / n if n else None, "ci": [lo, hi],
            "seeds": [r["seed"] for r in rows], "outcomes": outcomes,
        })  # fmt: skip
    return out


def sensitivity(results: list[dict], robots: dict[int, dict]) -> list[dict]:
    """Each drawn parameter's Spearman rho with each experiment's outcome, strongest first."""
    exps = experiments(results)
    names = [name for name in ESTIMATED if any(name in r for r in robots.values())]
    ranking = []
    for name in names:
        entry: dict = {"parameter": name, "low": ESTIMATED[name].low,
                       "high": ESTIMATED[name].high}  # fmt: skip
        for exp in exps:
            values = [robots[seed][name] for seed in exp["seeds"]]
            entry[exp["key"]] = spearman(values, exp["outcomes"])
        strengths = [abs(entry[e["key"]]) for e in exps if entry[e["key"]] is not None]
        entry["max_abs_rho"] = max(strengths) if strengths else 0.0
        ranking.append(entry)
    return sorted(ranking, key=lambda e: -e["max_abs_rho"])


def format_vary_report(exps: list[dict], ranking: list[dict], seeds: int, first_seed: int) -> str:
    """The markdown: each experiment's rate and interval, then the ranking's top rows."""
    n = max((e["runs"] for e in exps), default=0)
    lines = [
        f"Simulator figures over {seeds} seeds ({first_seed}..{first_seed + seeds - 1}), each run "
        f"with its own robot: every estimated parameter drawn from its range (Latin hypercube).",
        "",
        "| task | arena | paper's result | runs that show it | rate | 95 % interval |",
        "|---|---|---|---|---|---|",
    ]
    for e in exps:
        lo, hi = e["ci"]
        lines.append(f"| {e['task']} | {e['arena']} | {e['expected']} | {e['matched']}/{e['runs']}"
                     f" | {100 * (e['rate'] or 0):.0f} % | {100 * lo:.0f}-{100 * hi:.0f} % |")  # fmt: skip
    keys = [e["key"] for e in exps]
    lines += [
        "",
        f"Sensitivity: Spearman's rho of each parameter's draw with each run's outcome (+: a higher "
        f"value makes the result more likely); |rho| above {noise_level(n):.2f} would happen by "
        f"chance 1 time in 20 over {n} runs.",
        "",
        "| parameter | range | " + " | ".join(keys) + " |",
        "|---|---|" + "---|" * len(keys),
    ]
    for entry in ranking[:12]:
        rhos = " | ".join("-" if entry[k] is None else f"{entry[k]:+.2f}" for k in keys)
        lines.append(f"| `{entry['parameter']}` | {entry['low']:g} to {entry['high']:g} | {rhos} |")
    return "\n".join(lines) + "\n"


def plot_sensitivity(
    exps: list[dict], ranking: list[dict], path: str | Path, top: int = 12
) -> None:
    """``sensitivity.png``: one panel per experiment, the ``top`` parameters' rho as bars, the
    chance level dashed."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = ranking[:top][::-1]
    n = max((e["runs"] for e in exps), default=0)
    fig, axes = plt.subplots(1, len(exps), figsize=(3.2 * len(exps) + 2.5, 0.42 * len(rows) + 1.8),
                             sharey=True)  # fmt: skip
    for ax, e in zip(np.atleast_1d(axes), exps, strict=True):
        rho = [r[e["key"]] or 0.0 for r in rows]
        ax.barh(range(len(rows)), rho, color=["tab:blue" if v >= 0 else "tab:red" for v in rho])
        for x in (-noise_level(n), noise_level(n)):
            ax.axvline(x, color="grey", linestyle="--", linewidth=0.8)
        ax.axvline(0, color="black", linewidth=0.6)
        ax.set_xlim(-1, 1)
        lo, hi = e["ci"]
        ax.set_title(f"{e['task']} {e['arena']}: {e['expected']}\n{e['matched']}/{e['runs']} "
                     f"(95 %: {100 * lo:.0f}-{100 * hi:.0f} %)", fontsize=9)  # fmt: skip
        ax.set_xlabel("Spearman rho with the outcome")
    np.atleast_1d(axes)[0].set_yticks(range(len(rows)), [r["parameter"] for r in rows], fontsize=8)
    from nxtsim.atomic import save_figure

    fig.suptitle(f"What moves the paper's results ({n} runs; dashed: chance level, p = 0.05)")
    fig.tight_layout()
    save_figure(fig, path, dpi=110)  # whole or not at all
    plt.close(fig)
