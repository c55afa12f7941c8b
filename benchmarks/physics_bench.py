"""Physics and learning-loop speed (docs/design.md ("Rules") targets).

* ``physics_steps_per_s``: 250 ms control steps of a bumper-reading loop, no sonar (>= 20,000).
* ``physics_sonar_steps_per_s``: the same, reading the sonar every step (>= 10,000).
* ``wander1_steps_per_s`` / ``wander3_steps_per_s``: the full learning loop, fixed point, with
  steps.csv written (>= 20,000 / >= 10,000).
* ``physics_parallel_speedup_2_procs``: two processes running the physics loop at once, their
  summed rate over one process's rate (target: nearly 2).
"""

from __future__ import annotations

import tempfile
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np

__all__ = [
    "physics_loop",
    "learning_loop",
    "physics_rate",
    "learning_rate",
    "parallel_speedup",
    "best_of",
]

STEP_MS = 250  # ms per control step
REPEATS = 3  # the machine is shared and noisy: each figure is the best of this many runs


def best_of(fn, *args, repeats: int = REPEATS, **kwargs) -> float:
    """The largest of ``repeats`` measurements (the one least disturbed by other work)."""
    return max(fn(*args, **kwargs) for _ in range(repeats))


def physics_rate(steps: int = 20000, sonar: bool = False, arena: str = "A") -> float:
    """``nxtsim bench``'s physics figure: the best of three :func:`physics_loop` runs."""
    return best_of(physics_loop, steps, sonar, arena)


def learning_rate(controller: str = "wander-1", steps: int = 10000) -> float:
    """``nxtsim bench``'s learning-loop figure: the best of three :func:`learning_loop` runs."""
    return best_of(learning_loop, controller, steps)


def physics_loop(steps: int = 20000, sonar: bool = False, arena: str = "A", seed: int = 0) -> float:
    """Control steps per second of a random-action loop reading both bumpers (and the sonar)."""
    import nxtsim
    from nxtsim import OUT_B, OUT_BC, OUT_C, S2, S3, S4

    sim = nxtsim.Simulation(arena=arena, seed=seed)
    b = sim.brick
    actions = np.random.default_rng(seed).integers(0, 4, steps).tolist()
    t0 = time.perf_counter()
    for a in actions:
        if a == 0:
            b.off(OUT_BC)
        elif a == 1:
            b.on_rev(OUT_C, 80)
            b.on_fwd(OUT_B, 80)
        elif a == 2:
            b.on_fwd(OUT_C, 80)
            b.on_rev(OUT_B, 80)
        else:
            b.on_fwd(OUT_BC, 80)
        b.wait(STEP_MS)
        b.sensor(S2)
        b.sensor(S3)
        if sonar:
            b.sensor_us(S4)
    return steps / (time.perf_counter() - t0)


def learning_loop(controller: str = "wander-1", steps: int = 10000, seed: int = 0) -> float:
    """Learning steps per second of ``nxtsim run`` (fixed point, steps.csv written, no plots)."""
    from nxtsim.runner.run import RunOptions, run_controller

    with tempfile.TemporaryDirectory() as tmp:
        result = run_controller(
            RunOptions(
                controller=controller, steps=steps, seed=seed, out=f"{tmp}/run", checkpoint_every=0
            ),
            plots=False,
        )
    return result.steps_per_s


PARALLEL_STEPS = 40000  # control steps per process (~2 s: shorter runs are mostly noise)
WARM_UP_STEPS = 200  # control steps each worker runs before the timing: imports, arena grids


def _physics_worker(seed: int, steps: int = PARALLEL_STEPS) -> float:
    return physics_loop(steps=steps, seed=seed)


def parallel_speedup(workers: int = 2) -> float:
    """Summed rate of ``workers`` processes running the physics loop at once, over one process.

    Every worker is started and warmed up (imports, the arena's clearance grid) before the
    timing, as the single process is: the pool starts its processes on demand, so one warm-up
    task would leave the others' start-up inside the timed part.
    """
    physics_loop(steps=WARM_UP_STEPS, seed=99)
    single = physics_loop(steps=PARALLEL_STEPS, seed=0)
    with ProcessPoolExecutor(workers) as pool:
        list(pool.map(_physics_worker, [99] * workers, [WARM_UP_STEPS] * workers))
        t0 = time.perf_counter()
        list(pool.map(_physics_worker, range(workers)))
        wall = time.perf_counter() - t0
    return workers * PARALLEL_STEPS / wall / single
