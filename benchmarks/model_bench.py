"""Off-line study figures for ``nxtsim bench``.

``bench_model_q_updates(seconds)``: vectorised fixed-point Q-updates per second on one core
(issue 4's ``model_q_updates_per_s``, target >= 10 million): wander-1-sized model (4 x 4, the
illustrative one), epsilon-greedy 30 %, alpha 0.02, gamma 0.9, FP 10000, 32-bit wrap emulation,
``n_learners`` learners stepped at once. The time includes creating each learner's generators
and pre-drawing its uniforms, as a sweep pays them.

``bench_physics_sweep_speedup(workers)``: wall time of a small physics sweep (wander-1, arena A)
run serially over the time with a process pool of ``workers``
(``physics_sweep_speedup_2_workers``, target >= 1.7).

Command line (from the repository root)::

    python -m benchmarks.model_bench            # ~15 s
"""

from __future__ import annotations

import json
import time

__all__ = ["bench_model_q_updates", "bench_physics_sweep_speedup"]


def bench_model_q_updates(seconds: float = 3.0, n_learners: int = 4000) -> float:
    """Vectorised fixed-point Q-updates per second (one process)."""
    from nxtsim.analysis.examples import illustrative_wander1_model
    from nxtsim.analysis.vectorised import run_vectorised

    model = illustrative_wander1_model()
    t0 = time.perf_counter()
    run_vectorised(model, 50, n_learners=n_learners)  # warm-up and calibration
    per_step = (time.perf_counter() - t0) / 50
    steps = max(100, int(seconds / per_step))
    t0 = time.perf_counter()
    run_vectorised(model, steps, n_learners=n_learners, seed=1)
    return n_learners * steps / (time.perf_counter() - t0)


def bench_physics_sweep_speedup(workers: int = 2, runs: int = 4, steps: int = 8000) -> float:
    """Serial wall time / process-pool wall time of the same physics sweep units."""
    from nxtsim.analysis.sweep import make_units, map_units, run_one

    units = make_units("physics", alphas=[0.02], gammas=[0.9], epsilons=[0.3], seeds=runs,
                       steps=steps, controller="wander-1", arena="A")  # fmt: skip
    t0 = time.perf_counter()
    serial = dict((json.dumps(u, sort_keys=True), r) for u, r in map_units(run_one, units))
    t_serial = time.perf_counter() - t0
    t0 = time.perf_counter()
    pool = dict(
        (json.dumps(u, sort_keys=True), r) for u, r in map_units(run_one, units, "process", workers)
    )
    t_pool = time.perf_counter() - t0
    if serial != pool:
        raise AssertionError("process-pool results differ from serial ones")
    return t_serial / t_pool


if __name__ == "__main__":
    print(json.dumps({
        "model_q_updates_per_s": round(bench_model_q_updates()),
        "physics_sweep_speedup_2_workers": round(bench_physics_sweep_speedup(2), 3),
    }))  # fmt: skip
