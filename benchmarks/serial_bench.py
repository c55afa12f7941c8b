"""Serial-link figures: a step's command budget on Bluetooth-like latency, and sim vs. serial learning.

``step_budget()`` runs the wander-2 controller in real time over ``SerialBrick`` -> a real
pseudo-terminal -> the emulated brick with ``latency_ms`` (30 ms, Bluetooth's cost per change of
direction) injected in each direction, and reports a step's commands (count, replies, round trips)
and the wall time they take, against the 250 ms STEP_TIME. It measures both the read-ahead
pipeline (the default) and plain one-request-per-reading traffic (``prefetch=False``).

``compare()`` runs wander-1 for several seeds on the Simulation directly and over
SerialBrick -> pty -> emulated brick at ``time_scale`` (20x real time), and compares what they
learn.

Command line (from any folder, once nxtsim is installed)::

    python -m nxtsim.benchmarks.serial_bench budget            # ~11 s
    python -m nxtsim.benchmarks.serial_bench compare --seeds 20 --steps 2000 --jobs 4
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from typing import Any

__all__ = ["step_budget", "compare", "learn_once", "STEP_TIME_MS", "BT_LATENCY_MS"]

STEP_TIME_MS = 250  # ms: the paper's STEP_TIME
BT_LATENCY_MS = 30  # ms per direction: Bluetooth's cost of a change of direction


def _serial_run(
    controller: str,
    steps: int,
    seed: int,
    *,
    latency_ms: float = 0.0,
    time_scale: float = 1.0,
    prefetch: bool = True,
    arena: str = "A",
) -> tuple[dict[str, Any], dict[str, Any]]:
    """(summary, link stats) of one run over SerialBrick -> pty -> emulated brick."""
    import nxtsim
    from nxtsim.link.emulator import EmulatedNxt, EmulatorServer
    from nxtsim.link.serial_brick import SerialBrick
    from nxtsim.runner.run import RunOptions, run_controller

    sim = nxtsim.Simulation(arena=arena, seed=seed)
    nxt = EmulatedNxt(sim, time_scale=time_scale)
    with EmulatorServer(nxt, latency_ms=latency_ms) as server:
        with SerialBrick(server.url, time_scale=time_scale, prefetch=prefetch) as brick:
            opts = RunOptions(
                controller=controller,
                arena=arena,
                steps=steps,
                seed=seed,
                brick=f"serial:{server.device}",
                time_scale=time_scale,
            )
            result = run_controller(opts, brick=brick, plots=False, write_files=False)
            stats = brick.stats()
    return result.summary, stats


def step_budget(
    steps: int = 20, latency_ms: float = BT_LATENCY_MS, task: str = "wander-2"
) -> dict[str, Any]:
    """A wander-2 step's commands with ``latency_ms`` per direction: count, time, the budget.

    Returns ``{"latency_ms_per_direction", "step_time_ms", "pipelined": {...},
    "one_by_one": {...}}`` where each part holds the mean/p95/max commands, replies and round
    trips per step, the wall ms spent in link I/O per step, the overruns and ``fits`` (p95 of the
    I/O time within STEP_TIME).
    """
    out: dict[str, Any] = {
        "task": task,
        "latency_ms_per_direction": latency_ms,
        "step_time_ms": STEP_TIME_MS,
        "steps": steps,
    }
    for name, prefetch in (("pipelined", True), ("one_by_one", False)):
        _, st = _serial_run(task, steps, seed=0, latency_ms=latency_ms, prefetch=prefetch)
        out[name] = {
            "commands_per_step": st["commands_per_step"],
            "replies_per_step": st["replies_per_step"],
            "round_trips_per_step": st["round_trips_per_step"],
            "io_ms_per_step": st["latency_ms"],
            "overruns": st["overruns"],
            "slow_steps": st["slow_steps"],
            "fits": st["latency_ms"]["p95"] <= STEP_TIME_MS,
        }
    return out


def learn_once(args: tuple[str, int, int, float]) -> dict[str, Any]:
    """One run: ``(brick, seed, steps, time_scale)`` with brick ``"sim"`` or ``"serial"``."""
    from nxtsim.runner.run import RunOptions, run_controller

    brick, seed, steps, scale = args
    t = time.monotonic()
    if brick == "sim":
        opts = RunOptions(controller="wander-1", steps=steps, seed=seed)
        summary = run_controller(opts, plots=False, write_files=False).summary
        stats = None
    else:
        summary, stats = _serial_run("wander-1", steps, seed, time_scale=scale)
    return {
        "brick": brick,
        "seed": seed,
        "policy": "".join(v[1:] for v in summary["policy"].values()),
        "match": bool(summary["expected_policy_match"]),
        "learned_at_step": summary["learned_at_step"],
        "wall_s": round(time.monotonic() - t, 2),
        "overruns": stats["overruns"] if stats else 0,
    }


def compare(
    seeds: int = 10, steps: int = 2000, time_scale: float = 20.0, jobs: int = 2
) -> dict[str, Any]:
    """wander-1 on the Simulation vs. over the serial link, ``seeds`` runs each."""
    work = [(b, s, steps, time_scale) for s in range(seeds) for b in ("sim", "serial")]
    with ProcessPoolExecutor(max_workers=jobs) as pool:
        runs = list(pool.map(learn_once, work))
    out: dict[str, Any] = {
        "task": "wander-1",
        "steps": steps,
        "seeds": seeds,
        "time_scale": time_scale,
        "runs": runs,
    }
    for b in ("sim", "serial"):
        rs = [r for r in runs if r["brick"] == b]
        learned = [r["learned_at_step"] for r in rs if r["learned_at_step"] is not None]
        per_state = [{a: sum(r["policy"][i] == a for r in rs) for a in "1234"} for i in range(4)]
        out[b] = {
            "expected_policy_runs": sum(r["match"] for r in rs),
            "learned_at_step_median": statistics.median(learned) if learned else None,
            "policy_counts_per_state": {f"s{i + 1}": c for i, c in enumerate(per_state)},
        }
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    sub = parser.add_subparsers(dest="what", required=True)
    b = sub.add_parser("budget", help="a wander-2 step's commands with 30 ms latency per direction")
    b.add_argument("--steps", type=int, default=20)
    b.add_argument("--latency-ms", type=float, default=BT_LATENCY_MS)
    c = sub.add_parser("compare", help="wander-1 learned on the Simulation vs. over serial")
    c.add_argument("--seeds", type=int, default=10)
    c.add_argument("--steps", type=int, default=2000)
    c.add_argument("--time-scale", type=float, default=20.0)
    c.add_argument("--jobs", type=int, default=2)
    args = parser.parse_args(argv)
    if args.what == "budget":
        result = step_budget(args.steps, args.latency_ms)
    else:
        result = compare(args.seeds, args.steps, args.time_scale, args.jobs)
    json.dump(result, sys.stdout, indent=1)
    print()
    return 0


def bench_wander2_step(steps: int = 20) -> dict[str, Any]:
    """``nxtsim bench`` figures: a wander-2 step over a 30 ms-per-direction link (read-ahead on)."""
    budget = step_budget(steps=steps)
    p = budget["pipelined"]

    def mean(v: Any) -> Any:
        return v["mean"] if isinstance(v, dict) else v

    return {
        "serial_wander2_commands_per_step": mean(p["commands_per_step"]),
        "serial_wander2_replies_per_step": mean(p["replies_per_step"]),
        "serial_wander2_round_trips_per_step": mean(p["round_trips_per_step"]),
        "serial_wander2_link_ms_mean": p["io_ms_per_step"]["mean"],
        "serial_wander2_link_ms_p95": p["io_ms_per_step"]["p95"],
        "serial_step_budget_ms": budget["step_time_ms"],
        "serial_wander2_fits": p["fits"],
        "serial_wander2_link_ms_p95_one_by_one": budget["one_by_one"]["io_ms_per_step"]["p95"],
    }


if __name__ == "__main__":
    sys.exit(main())
