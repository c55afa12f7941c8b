"""How fast a learning run could be while Chipmunk solves the robot's contacts: the ceiling.

The fast path (:mod:`nxtsim.sim.freespace`) skips the solver only where no robot shape can reach
a solid. Wherever a shape touches one, Chipmunk must step the tick, and those steps alone cost
time that no amount of work on the Python around them can remove. This bench measures, in one
process:

* ``<task>_touching_tick_share``: the share of a learning run's time in motor ticks (50 ms) that
  begin or end with a robot shape touching a wall or obstacle (Chipmunk's own shape query; the
  run is the learning figures' own, ``nxtsim run`` with the task's defaults, seed 0, 10,000
  steps, its waits cut into motor ticks to look). Chipmunk must step at least these ticks (a
  tick touching only in its middle is not counted: the share is a lower bound);
* ``<task>_chipmunk_us_per_substep``: Chipmunk's step of this world, robot pressed against a wall
  (the C call alone, no Python around it), in microseconds;
* ``<task>_ceiling_over_baseline``: the bench baseline's time per control step over the time the
  touching ticks' substeps alone take per control step. No implementation that steps touching
  ticks with Chipmunk can beat this ratio, even if everything else cost nothing;
* ``<task>_rest_us_per_step_at_target``: what is left per control step, at the issue's target
  ratio (``target``), for everything else: the free ticks, the motors, the sensors, the
  learner and the log.

Command line: ``nxtsim bench --json --only wander1_ceiling wander3_ceiling``.
"""

from __future__ import annotations

import math
import tempfile
import time
from itertools import repeat

__all__ = ["chipmunk_ceiling", "touching_tick_share", "chipmunk_contact_substep_s"]

TICKS_PER_WAIT_MS = 50  # the motor tick (RobotSpec.motor_tick_ms) the run is looked at by
PRESS_MS = 1000  # ms of driving into the wall before timing, so the bar is pressed
TIMED_SUBSTEPS = 20000  # Chipmunk steps timed per measurement
REPEATS = 3  # best of
#: the learning figures' run (physics_bench.learning_loop: seed 0, 10,000 steps): the ceiling is
#: that run's; how much of it touches a wall depends on what the seed learns (wander-3: 3-42 %)
LEARNING_BENCH_STEPS = 10000


class _TickLookingBrick:
    """The Simulation's brick with every wait cut into motor ticks, each followed by a look at
    whether a robot shape touches a solid (which changes no state)."""

    def __init__(self, sim):
        self._sim = sim
        self.ms = 0  # simulated time looked at
        self.touching_ms = 0  # of which in ticks that begin or end touching
        self._was_touching = _touches(sim.world)

    def __getattr__(self, name):
        return getattr(self._sim.brick, name)

    def wait(self, ms: int) -> None:
        brick = self._sim.brick
        while ms > 0:
            chunk = min(ms, TICKS_PER_WAIT_MS)
            brick.wait(chunk)
            ms -= chunk
            touching = _touches(self._sim.world)
            self.ms += chunk
            self.touching_ms += chunk if touching or self._was_touching else 0
            self._was_touching = touching


def _touches(world) -> bool:
    body = world.body
    for shape in world.robot_shapes:
        for hit in world.space.shape_query(shape):
            if hit.shape is not None and hit.shape.body is not body:
                return True
    return False


def touching_tick_share(controller: str = "wander-1", arena: str = "A", steps: int = 3000,
                        seed: int = 0) -> tuple[float, float]:  # fmt: skip
    """(share of a learning run's simulated time in motor ticks that begin or end with the robot
    touching a solid, substeps per control step), the task run with its defaults."""
    from nxtsim.runner.run import RunOptions, run_task
    from nxtsim.runner.setup import build_simulation

    opts = RunOptions(controller=controller, arena=arena, steps=steps, seed=seed,
                      checkpoint_every=0)  # fmt: skip
    with tempfile.TemporaryDirectory() as tmp:
        opts.out = f"{tmp}/run"
        sim = build_simulation(opts)
        brick = _TickLookingBrick(sim)
        run_task(opts, brick=brick, sim=sim, plots=False)
    substeps_per_step = sim.world.time_ms / sim.world.spec.substep_ms / steps
    return brick.touching_ms / brick.ms, substeps_per_step


def chipmunk_contact_substep_s(arena: str = "A") -> float:
    """Seconds per Chipmunk step of the world with the robot driven into a wall (best of 3)."""
    from nxtsim import OUT_BC
    from nxtsim.sim.simulation import Simulation

    sim = Simulation(arena=arena, seed=0)
    world = sim.world
    x0, y0, x1, y1 = sim.arena.bounds
    gap = world.spec.bumper_x_cm + 3.0  # cm from the axle to the wall ahead: the bar 3 cm off it
    sim.place_robot(0.5 * (x0 + x1), y1 - gap, 90.0)  # facing the wall
    sim.brick.on_fwd(OUT_BC, 80)
    sim.brick.wait(PRESS_MS)
    if not _touches(world):
        raise RuntimeError("the robot did not reach the wall: the measurement is not in contact")
    space, dt = world.space, world.spec.substep_ms / 1000.0
    try:
        from pymunk._chipmunk import lib

        c_step, c_space = lib.cpSpaceStep, space._space
    except (ImportError, AttributeError):  # pragma: no cover - pymunk without its cffi layout
        c_step, c_space = (lambda s, d: space.step(d)), None
    best = math.inf
    for _ in range(REPEATS):
        t0 = time.perf_counter()
        for _ in repeat(None, TIMED_SUBSTEPS):
            c_step(c_space, dt)
        best = min(best, (time.perf_counter() - t0) / TIMED_SUBSTEPS)
    return best


def chipmunk_ceiling(controller: str = "wander-1", arena: str = "A", target: float = 1.0) -> dict:
    """The bench figures of the module docstring, keyed ``wander1_...`` for ``wander-1``."""
    from nxtsim.benchmarks.baseline_bench import baseline_rate

    key = controller.replace("-", "")
    share, substeps = touching_tick_share(controller, arena, steps=LEARNING_BENCH_STEPS)
    substep_s = chipmunk_contact_substep_s(arena)
    baseline_step_s = 1.0 / baseline_rate()
    touching_s = share * substeps * substep_s  # per control step
    return {
        f"{key}_touching_tick_share": share,
        f"{key}_chipmunk_us_per_substep": substep_s * 1e6,
        f"{key}_ceiling_over_baseline": baseline_step_s / touching_s if touching_s else math.inf,
        f"{key}_rest_us_per_step_at_target": (baseline_step_s / target - touching_s) * 1e6,
    }
