"""Virtual NXT figures for ``nxtsim bench`` (issue 11).

``vm_rates()`` returns:

- ``vm_instructions_per_s``: bytecode instructions the VM runs per wall second on one core, on
  ``vm_loop.rxe`` (nbc-compiled NXC: a counting loop with a modulo, 15 instructions an iteration,
  no device access); best of three runs. Target >= 1,000,000.
- ``vm_wander1_steps_per_s``: learning steps per wall second of the course's NXC wander-1
  (``nxc/wander1.rxe``, 2000 steps of 250 ms) run by ``nxtsim run`` with physics, trace.csv and
  brick files written. Target >= 500 (2000 steps in under 4 s). Absent when the repository has
  no ``nxc/wander1.rxe``.

Command line (from the repository root)::

    python -m benchmarks.vm_bench
"""

from __future__ import annotations

import json
import tempfile
import time
from pathlib import Path

__all__ = ["vm_rates", "WANDER1_STEPS"]

LOOP_PROGRAM = Path(__file__).with_name("vm_loop.rxe")
WANDER1_STEPS = 2000  # learning steps the NXC wander-1 runs (its N_STEPS)
WANDER1_LIMIT_S = 900  # s of brick time: 2000 steps of 250 ms and the program's own time


def _wander1_program() -> Path | None:
    for base in (Path(__file__).resolve().parent.parent, Path.cwd()):
        p = base / "nxc" / "wander1.rxe"
        if p.is_file():
            return p
    return None


def vm_instructions_rate(repeats: int = 3) -> float:
    """Instructions per wall second of the dispatch loop (best of ``repeats``)."""
    import nxtsim
    from nxtsim.vm import VM, load_rxe

    prog = load_rxe(LOOP_PROGRAM)
    best = 0.0
    for _ in range(repeats):
        vm = VM(prog, nxtsim.Simulation(arena="A", seed=0).brick)
        t0 = time.perf_counter()
        vm.run(10**9)
        best = max(best, vm.instructions / (time.perf_counter() - t0))
    return best


def vm_wander1_rate() -> float | None:
    """Learning steps per wall second of the NXC wander-1 with physics (None if absent)."""
    from nxtsim.runner.vm_run import run_program

    prog = _wander1_program()
    if prog is None:
        return None
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        run_program(prog, out=Path(tmp) / "run", time_limit_s=WANDER1_LIMIT_S, plots=False)
        return WANDER1_STEPS / (time.perf_counter() - t0)


def vm_rates() -> dict:
    """Both figures (the wander-1 one only where nxc/wander1.rxe exists)."""
    out = {"vm_instructions_per_s": vm_instructions_rate()}
    steps = vm_wander1_rate()
    if steps is not None:
        out["vm_wander1_steps_per_s"] = steps
    return out


if __name__ == "__main__":
    print(json.dumps(vm_rates(), indent=1))
