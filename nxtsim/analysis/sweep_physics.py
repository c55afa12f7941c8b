"""Physics sweeps: one grid point's seeds as full simulated learning runs, singly
(:func:`run_physics_unit`, through ``run_controller``) or as one batch of robots
(:func:`run_physics_batch`, through :func:`nxtsim.runner.batch.run_batch`); both give the same
result per seed. :mod:`nxtsim.analysis.sweep` maps them over an executor."""

from __future__ import annotations

from collections.abc import Sequence

__all__ = ["run_physics_unit", "run_physics_batch", "physics_batches"]


def _physics_options(unit: dict):
    from nxtsim.runner.run import RunOptions

    return RunOptions(
        controller=unit["controller"],
        arena=unit["arena"],
        steps=unit["steps"],
        seed=unit["seed"] + unit["seed_index"],
        arithmetic=unit["arithmetic"],
        alpha=unit["alpha"],
        alpha_schedule=unit.get("alpha_schedule") or None,
        gamma=unit["gamma"],
        epsilon=unit["epsilon"],
        algorithm=unit["algorithm"],
    )


def _physics_result(s: dict) -> dict:
    return {
        "learned_at_step": s.get("learned_at_step"),
        "policy_reached_at_step": s.get("policy_reached_at_step"),
        "expected_policy_match": s.get("expected_policy_match"),
        "overflow_events": int(s.get("overflow_events") or 0),
        "policy": s.get("policy"),
    }


def run_physics_unit(unit: dict) -> dict:
    """One full simulated learning run (one seed of one grid point) through ``run_controller``."""
    from nxtsim.runner.run import run_controller

    return _physics_result(
        run_controller(_physics_options(unit), write_files=False, plots=False).summary
    )


def run_physics_batch(units: Sequence[dict]) -> list[dict]:
    """Physics units of one grid point as one batch of robots
    (:func:`nxtsim.runner.batch.run_batch`); the result of :func:`run_physics_unit` each."""
    from nxtsim.runner.batch import run_batch

    return [_physics_result(r.summary) for r in run_batch([_physics_options(u) for u in units])]


def physics_batches(units: Sequence[dict], workers: int) -> list[list[dict]]:
    """Physics units cut into batches: per grid point, its seeds dealt into ``workers`` batches
    (so that every worker steps a batch of robots)."""
    groups: dict[tuple, list[dict]] = {}
    for u in units:  # a grid point: every parameter but the seed index
        groups.setdefault(
            tuple(sorted((k, repr(v)) for k, v in u.items() if k != "seed_index")), []
        ).append(u)
    return [g[k::workers] for g in groups.values() for k in range(min(workers, len(g)))]
