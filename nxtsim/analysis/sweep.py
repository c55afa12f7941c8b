"""Parameter sweeps (paper 4.4.3) on a model or in the physics simulator, on any executor.

A sweep is a grid of configurations (alpha x gamma x epsilon, plus fixed settings) cut into
*units*, each a plain JSON-able dict; ``run_one(unit) -> dict`` computes one unit and depends on
nothing else, so the units can go to any executor of :mod:`.executors` (serial, a process pool,
a Dask cluster) and the results do not depend on which.

**Model sweeps** (:func:`run_model_unit`): one unit per grid point, ``seeds`` learners stepped at
once by :func:`~nxtsim.analysis.vectorised.run_vectorised` (learner i = seed index i, the same in
every grid point: common random numbers). Per grid point:

* ``success_rate``: fraction of learners whose final greedy policy is within value iteration's
  optimal set (ties as sets, :func:`~nxtsim.analysis.model.value_iteration`, same gamma);
* ``learned_*``: ``learned_at_step`` (first step from which the policy stays optimal to the end)
  over the successful learners: mean, median, min, max;
* ``regret_mean``/``regret_std``: ``sum_s w(s) (V*(s) - V^pi(s))`` of the final policies, w = the
  model's state distribution (the data's visit frequencies), in discounted reward units;
* learning curves: the fraction of states with an optimal action, every ``record_every`` steps,
  mean and 10-90 % band over the learners (``curves.jsonl``).

**Physics sweeps** (:func:`run_physics_unit`): one unit per (grid point, seed), a full simulation
as :func:`nxtsim.runner.run.run_controller` runs it; :func:`run_sweep` runs a grid point's seeds as
batches of robots stepping together (:func:`run_physics_batch`, one batch per worker: each run is
its single run); success is the task's expected policy (Tables 5/6),
regret is not defined (no model). Results are aggregated per grid point as above.

Files in the output folder: ``results.csv`` (one row per grid point, in grid order), ``units.jsonl``
(one line per finished unit, appended as they finish: an interrupted sweep restarted with the same
folder skips the units it already has), ``curves.jsonl``, and the PNGs of :mod:`.plots`.
"""

from __future__ import annotations

import csv
import io
import itertools
import json
import math
import os
from collections.abc import Iterable, Iterator, Sequence
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np

from nxtsim.analysis.executors import map_units
from nxtsim.analysis.sweep_folder import claim_sweep_folder, sweep_identity
from nxtsim.analysis.sweep_physics import physics_batches, run_physics_batch, run_physics_unit
from nxtsim.atomic import write_atomic, writing
from nxtsim.errors import OptionError, RunError

__all__ = [
    "parse_values",
    "make_units",
    "unit_key",
    "run_one",
    "run_model_unit",
    "run_physics_unit",
    "run_physics_batch",
    "physics_batches",
    "map_units",
    "run_sweep",
    "aggregate",
    "RESULT_COLUMNS",
]

RESULT_COLUMNS = [
    "kind", "alpha", "gamma", "epsilon", "arithmetic", "algorithm", "alpha_schedule",
    "least_explored", "steps", "seeds", "success_rate", "learned_count", "learned_mean",
    "learned_median", "learned_min", "learned_max", "reached_count", "reached_mean",
    "reached_min", "reached_max", "regret_mean", "regret_std",
    "overflow_runs", "key",
]  # fmt: skip
_GRID_FIELDS = ("alpha", "gamma", "epsilon")


def parse_values(text: str | float | Sequence[float], name: str = "value") -> list[float]:
    """``"0.01,0.02"`` -> [0.01, 0.02]; ``"0.01:0.1:10"`` -> 10 values from 0.01 to 0.1
    (start:stop:count, both ends included); items may be mixed: ``"0.005,0.01:0.05:5"``."""
    if isinstance(text, (int, float)):
        return [float(text)]
    if not isinstance(text, str):
        return [float(v) for v in text]
    out: list[float] = []
    for item in text.split(","):
        item = item.strip()
        if not item:
            continue
        try:
            if ":" in item:
                start, stop, count = item.split(":")
                n = int(count)
                if n < 1:
                    raise ValueError
                out.extend(float(v) for v in np.linspace(float(start), float(stop), n))
            else:
                out.append(float(item))
        except ValueError:
            raise RunError(
                f"--{name}: {item!r} is neither a number nor a range start:stop:count "
                f"(e.g. 0.01,0.02 or 0.01:0.1:10)"
            ) from None
    if not out:
        raise RunError(f"--{name}: no values given")
    return [round(v, 12) for v in out]


def unit_key(unit: dict) -> str:
    """A stable text key of a unit (its parameters, without paths or executor details)."""
    keep = {k: v for k, v in sorted(unit.items()) if k not in ("model", "record_every")}
    return json.dumps(keep, sort_keys=True, separators=(",", ":"))


def _grid_key(unit: dict) -> str:
    return unit_key({k: v for k, v in unit.items() if k != "seed_index"})


#: the learner options of a sweep and their defaults (make_units)
LEARNING_DEFAULTS = {"arithmetic": "fixed", "algorithm": "q", "alpha_schedule": "constant",
                     "least_explored": 0.0}  # fmt: skip


def make_units(
    kind: str,
    *,
    alphas: Sequence[float],
    gammas: Sequence[float],
    epsilons: Sequence[float],
    seeds: int,
    steps: int,
    seed: int = 0,
    model: str | None = None,
    controller: str | None = None,
    arena: str = "A",
    record_every: int = 0,
    **learning,
) -> list[dict]:
    """The units of a sweep, in grid order (alpha slowest, then gamma, epsilon, seed).

    ``learning`` may set the options of :data:`LEARNING_DEFAULTS` (``arithmetic``, ``algorithm``,
    ``alpha_schedule``, ``least_explored``), the same for every unit."""
    if kind not in ("model", "physics"):
        raise RunError(f"sweep kind must be 'model' or 'physics', got {kind!r}")
    unknown = sorted(set(learning) - set(LEARNING_DEFAULTS))
    if unknown:
        raise OptionError(unknown[0], f"is not a sweep option (those of the learner: "
                          f"{', '.join(LEARNING_DEFAULTS)})", learning[unknown[0]])  # fmt: skip
    opts = {**LEARNING_DEFAULTS, **learning}
    arithmetic, algorithm = opts["arithmetic"], opts["algorithm"]
    alpha_schedule, least_explored = opts["alpha_schedule"], opts["least_explored"]
    from nxtsim.runner.options import check_learning_parameters

    if seeds < 1:
        raise OptionError("seeds", "must be >= 1", seeds)
    if steps < 1:
        raise OptionError("steps", "must be >= 1", steps)
    if not (isinstance(record_every, int) and record_every >= 0):
        raise OptionError("record_every", "must be an integer >= 0 (0: no learning curve)",
                          record_every)  # fmt: skip
    check_learning_parameters(
        arithmetic=arithmetic, algorithm=algorithm, alpha_schedule=alpha_schedule
    )
    for name, values in (("gamma", gammas), ("alpha", alphas), ("epsilon", epsilons)):
        for value in values:
            check_learning_parameters(**{name: value})
    units = []
    for alpha, gamma, eps in itertools.product(alphas, gammas, epsilons):
        base = dict(kind=kind, alpha=float(alpha), gamma=float(gamma), epsilon=float(eps),
                    arithmetic=arithmetic, algorithm=algorithm, alpha_schedule=alpha_schedule,
                    least_explored=float(least_explored), steps=int(steps), seeds=int(seeds),
                    seed=int(seed))  # fmt: skip
        if kind == "model":
            units.append({**base, "model": str(model), "record_every": int(record_every)})
        else:
            for i in range(seeds):
                units.append({**base, "controller": controller, "arena": arena, "seed_index": i})
    return units


# ------------------------------------------------------------------ unit runners
@lru_cache(maxsize=8)
def _load_model(path: str, mtime: float):
    from nxtsim.analysis.model import FrequentistModel

    return FrequentistModel.load(path)


def _schedule(unit: dict):
    from nxtsim.learning.qlearning import alpha_schedule_named

    return alpha_schedule_named(unit.get("alpha_schedule", "constant"), unit["alpha"])


def _stats(learned: list[int | None], seeds: int) -> dict:
    done = [x for x in learned if x is not None]
    return {
        "success_rate": len(done) / seeds if seeds else 0.0,
        "learned_count": len(done),
        "learned_mean": float(np.mean(done)) if done else None,
        "learned_median": float(np.median(done)) if done else None,
        "learned_min": int(min(done)) if done else None,
        "learned_max": int(max(done)) if done else None,
    }


def _reached(reached: list[int | None]) -> dict:
    """How many runs reached the expected policy at some step, and when (physics sweeps; the
    vectorised learner tracks only ``learned_at_step``)."""
    done = [x for x in reached if x is not None]
    return {
        "reached_count": len(done),
        "reached_mean": float(np.mean(done)) if done else None,
        "reached_min": int(min(done)) if done else None,
        "reached_max": int(max(done)) if done else None,
    }


def run_model_unit(unit: dict) -> dict:
    """One grid point of a model sweep (see the module docstring)."""
    from nxtsim.analysis.model import regret, value_iteration
    from nxtsim.analysis.vectorised import run_vectorised
    from nxtsim.learning.qlearning import Exploration

    path = unit["model"]
    model = _load_model(path, os.path.getmtime(path))
    sol = value_iteration(model, unit["gamma"])
    res = run_vectorised(
        model,
        unit["steps"],
        n_learners=unit["seeds"],
        seed=unit["seed"],
        alpha=_schedule(unit),
        gamma=unit["gamma"],
        exploration=Exploration(unit["epsilon"], unit.get("least_explored", 0.0)),
        arithmetic=unit["arithmetic"],
        algorithm=unit["algorithm"],
        expected=sol.policy_sets,
        record_every=unit.get("record_every", 0),
    )
    rg = regret(model, res.policy, unit["gamma"], sol)
    out = {**_stats(res.learned_at_list(), unit["seeds"])}
    out["regret_mean"] = float(rg.mean())
    out["regret_std"] = float(rg.std())
    out["overflow_runs"] = int((res.overflow_count > 0).sum())
    if res.curve_steps is not None and res.curve_match is not None and res.curve_steps.size:
        cm = res.curve_match
        out["curve"] = {
            "steps": res.curve_steps.tolist(),
            "mean": cm.mean(axis=0).round(6).tolist(),
            "p10": np.percentile(cm, 10, axis=0).round(6).tolist(),
            "p90": np.percentile(cm, 90, axis=0).round(6).tolist(),
        }
    return out


def _finished(todo: Sequence[dict], executor, workers: int | None) -> Iterator[tuple[dict, dict]]:
    """``(unit, result)`` of every unit to do: physics units in batches, model units one each."""
    physics = [u for u in todo if u.get("kind") == "physics"]
    others = [u for u in todo if u.get("kind") != "physics"]
    yield from map_units(run_one, others, executor, workers)
    n = 1 if executor in (None, "serial") else workers or os.cpu_count() or 1
    for batch, results in map_units(run_physics_batch, physics_batches(physics, n), executor,
                                    workers):  # fmt: skip
        yield from zip(batch, results, strict=True)


def run_one(unit: dict) -> dict:
    """Run one unit of either kind; the function every executor maps."""
    if unit.get("kind") == "physics":
        return run_physics_unit(unit)
    return run_model_unit(unit)


# ------------------------------------------------------------------ aggregation and files
def aggregate(units: Sequence[dict], results: dict[str, dict]) -> list[dict]:
    """Rows of ``results.csv`` in grid order from the finished units' results (by unit key)."""
    rows: dict[str, dict] = {}
    groups: dict[str, list[dict]] = {}
    for u in units:
        gk = _grid_key(u)
        if gk not in rows:
            rows[gk] = {c: u.get(c) for c in RESULT_COLUMNS if c in u}
            rows[gk]["key"] = gk
            groups[gk] = []
        r = results.get(unit_key(u))
        if r is not None:
            groups[gk].append(r)
    out = []
    for gk, row in rows.items():
        rs = groups[gk]
        if not rs:
            continue
        if row["kind"] == "model":
            r = rs[0]
            row.update({k: r.get(k) for k in RESULT_COLUMNS if k in r})
        else:
            if len(rs) < row["seeds"]:
                continue  # not all seeds of this grid point are done yet
            row.update(_stats([r.get("learned_at_step") for r in rs], row["seeds"]))
            row.update(_reached([r.get("policy_reached_at_step") for r in rs]))
            row.update(regret_mean=None, regret_std=None)
            row["overflow_runs"] = sum(1 for r in rs if r.get("overflow_events"))
        out.append(row)
    return out


def _read_units(path: Path) -> dict[str, dict]:
    done: dict[str, dict] = {}
    if not path.exists():
        return done
    for line in path.read_text().splitlines():
        try:
            rec = json.loads(line)
            done[rec["key"]] = rec["result"]
        except (ValueError, KeyError, TypeError):
            continue  # a line cut by an interruption: that unit runs again
    return done


def _fmt(v) -> str:
    if v is None:
        return ""
    if isinstance(v, float):
        return repr(round(v, 10)) if math.isfinite(v) else str(v)
    return str(v)


def write_results(path: Path, rows: Iterable[dict]) -> None:
    """``results.csv``, written whole or not at all."""
    text = io.StringIO(newline="")
    w = csv.writer(text)
    w.writerow(RESULT_COLUMNS)
    for r in rows:
        w.writerow([_fmt(r.get(c)) for c in RESULT_COLUMNS])
    write_atomic(path, text.getvalue())


def run_sweep(
    units: Sequence[dict],
    out: str | os.PathLike | None,
    *,
    executor: Any = "serial",
    workers: int | None = None,
    progress: bool = False,
    plots: bool = True,
    force: bool = False,
) -> list[dict]:
    """Run the units not yet in ``out/units.jsonl``, write ``results.csv`` (after each unit and
    at the end), ``curves.jsonl`` and the plots; returns the rows of ``results.csv``.

    A folder holding another sweep's results (other model, parameters or code, see
    :mod:`nxtsim.analysis.sweep_folder`) is refused, or with ``force`` emptied and recomputed.
    """
    outdir = Path(out) if out is not None else None
    done: dict[str, dict] = {}
    if outdir is not None:
        outdir.mkdir(parents=True, exist_ok=True)
        claim_sweep_folder(outdir, sweep_identity(units), force=force)
        done = _read_units(outdir / "units.jsonl")
    todo = [u for u in units if unit_key(u) not in done]
    bar = None
    if progress and todo:
        from tqdm import tqdm

        bar = tqdm(total=len(units), initial=len(units) - len(todo), unit="unit", desc="sweep")
    log = open(outdir / "units.jsonl", "a") if outdir is not None else None
    try:
        for u, r in _finished(todo, executor, workers):
            key = unit_key(u)
            done[key] = r
            if log is not None:
                with writing(log.name):
                    log.write(json.dumps({"key": key, "result": r}) + "\n")
                    log.flush()
                write_results(outdir / "results.csv", aggregate(units, done))
            if bar is not None:
                bar.update(1)
    finally:
        if log is not None:
            with writing(log.name):
                log.close()
        if bar is not None:
            bar.close()
    rows = aggregate(units, done)
    if outdir is not None:
        write_results(outdir / "results.csv", rows)
        lines = [json.dumps({"key": _grid_key(u), **{k: u[k] for k in _GRID_FIELDS},
                             "curve": r["curve"]})
                 for u in units if (r := done.get(unit_key(u))) and r.get("curve")]  # fmt: skip
        write_atomic(outdir / "curves.jsonl", "".join(line + "\n" for line in lines))
        if plots and rows:
            from nxtsim.analysis.plots import plot_sweep, sweep_subject

            with writing(outdir):
                curves = [json.loads(line) for line in lines]  # as a reader of the file sees them
                plot_sweep(rows, curves, outdir, subject=sweep_subject(units))
    return rows
