"""The paper's results side by side with the simulator's (``nxtsim reproduce``).

Over K seeds, in batches of robots stepping together (:func:`nxtsim.runner.batch.run_batch`: each
robot's run is its single run), the batches spread over parallel processes:

* wander-1 in arena A, 2000 steps: the share of runs whose final policy matches Table 5, and
  ``learned_at_step`` (mean, min, max) of those;
* wander-2 in arena A, 2000 steps: the same against Table 6 and the paper's 531 steps (128 to 1154);
* wander-3 in arenas A and C, 2000 steps: the share of runs that circle clockwise (net signed
  turning of the heading below zero), and the longest stretch stuck without moving (the paper:
  "every test achieved sequences of movements ... that prevented the robot from getting stuck").
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass

__all__ = ["Case", "CASES", "run_case", "run_case_batch", "reproduce", "format_report"]

#: robot overrides: one dict for every run of a batch, or one dict per run
Robots = dict | Sequence[dict]

STUCK_CM = 0.5  # a step that moves the axle less than this ...
STUCK_DEG = 2.0  # ... and turns less than this is a step stuck without moving


@dataclass(frozen=True)
class Case:
    """One of the paper's experiments: the task, arena and steps, the paper's words, and what a run
    is counted on: ``"policy"`` (its final policy matches the task's table) or ``"clockwise"``
    (its net signed turning is below zero); ``key`` names it in ``--json`` and the ranking."""

    task: str
    arena: str
    steps: int
    paper: str
    key: str = ""
    expected: str = ""
    outcome: str = "policy"

    def succeeded(self, result: dict) -> bool:
        """Whether one run's figures (:func:`run_case`) count as this experiment's outcome."""
        if self.outcome == "clockwise":
            return result["net_turn_deg"] < 0
        return bool(result["match"])


CASES = [
    Case(
        "wander-1",
        "A",
        2000,
        "Table 5 learned on the robot (2000 steps); about a third of wander-2's 531 steps",
        "table5",
        "Table 5",
    ),
    Case(
        "wander-2",
        "A",
        2000,
        "Table 6 learned in 531 steps on average (128 to 1154)",
        "table6",
        "Table 6",
    ),
    Case(
        "wander-3",
        "A",
        2000,
        "no single policy; most runs circle clockwise (robot drifts right)",
        "clockwise_A",
        "clockwise",
        "clockwise",
    ),
    Case(
        "wander-3",
        "C",
        2000,
        "no single policy; most runs circle clockwise; C learns better than A",
        "clockwise_C",
        "clockwise",
        "clockwise",
    ),
]


class _Motion:
    """A run's net signed turning (deg) and longest stretch stuck without moving (steps)."""

    def __init__(self, pose: tuple[float, float, float]):
        self.last, self.turn, self.stuck, self.longest = pose, 0.0, 0, 0

    def step(self, pose: tuple[float, float, float]) -> None:
        x, y, h = pose
        x0, y0, h0 = self.last
        dh = (h - h0 + 180.0) % 360.0 - 180.0
        self.turn += dh
        if math.hypot(x - x0, y - y0) < STUCK_CM and abs(dh) < STUCK_DEG:
            self.stuck += 1
            self.longest = max(self.longest, self.stuck)
        else:
            self.stuck = 0
        self.last = pose


def _figures(task: str, arena: str, seed: int, s: dict, motion: _Motion) -> dict:
    return {
        "task": task,
        "arena": arena,
        "seed": seed,
        "match": s["expected_policy_match"],
        "learned_at_step": s["learned_at_step"],
        "policy_reached_at_step": s.get("policy_reached_at_step"),
        "policy": s["policy"],
        "net_turn_deg": motion.turn,
        "longest_stuck_steps": motion.longest,
    }


def run_case(args: tuple[str, str, int, int] | tuple[str, str, int, int, dict]) -> dict:
    """One run: its summary figures, net signed turning (deg) and longest stuck stretch (steps)."""
    task, arena, steps, seed, robot = (*args, {})[:5]
    from nxtsim.runner.run import RunOptions, run_controller
    from nxtsim.runner.setup import build_simulation

    opts = RunOptions(controller=task, arena=arena, steps=steps, seed=seed, robot=dict(robot))
    sim = build_simulation(opts)
    motion = _Motion(sim.robot_pose())
    result = run_controller(opts, sim=sim, on_step=lambda info: motion.step(sim.robot_pose()),
                      write_files=False)  # fmt: skip
    return _figures(task, arena, seed, result.summary, motion)


def run_case_batch(args: tuple[str, str, int, Sequence[int], Robots]) -> list[dict]:
    """The runs of one case over ``seeds`` as one batch; the figures of :func:`run_case` each.
    The robot overrides are one dict for every run, or one dict per seed (``reproduce --vary``)."""
    task, arena, steps, seeds, robot = args
    from nxtsim.runner.batch import run_batch
    from nxtsim.runner.run import RunOptions
    from nxtsim.runner.setup import build_simulation

    robots = [robot] * len(seeds) if isinstance(robot, dict) else list(robot)
    options = [RunOptions(controller=task, arena=arena, steps=steps, seed=seed,
                          robot=dict(r)) for seed, r in zip(seeds, robots, strict=True)]  # fmt: skip
    sims = [build_simulation(o) for o in options]
    motions = [_Motion(sim.robot_pose()) for sim in sims]
    runs = run_batch(options, on_step=lambda st: motions[st.index].step(st.sim.robot_pose()),
                     sims=sims)  # fmt: skip
    return [_figures(task, arena, seed, run.summary, motion)
            for seed, run, motion in zip(seeds, runs, motions, strict=True)]  # fmt: skip


def reproduce(
    seeds: int = 20,
    workers: int | None = None,
    progress: bool = False,
    robot: dict | None = None,
    first_seed: int = 0,
    robots: dict[int, dict] | None = None,
) -> list[dict]:
    """Every case over ``seeds`` seeds from ``first_seed``, on the default robot or ``robot``'s
    overrides; ``robots`` maps a seed to that run's own overrides on top (``--vary``)."""
    workers = workers or os.cpu_count() or 1
    seed_list = list(range(first_seed, first_seed + seeds))
    chunks = [seed_list[k::workers] for k in range(min(workers, seeds))]  # one batch per worker
    base = robot or {}
    per_seed = {seed: {**base, **(robots or {}).get(seed, {})} for seed in seed_list}
    jobs = [(c.task, c.arena, c.steps, chunk, [per_seed[s] for s in chunk] if robots else base)
            for c in CASES for chunk in chunks]  # fmt: skip
    if workers == 1:
        it = map(run_case_batch, jobs)
        batches = list(_progress(it, len(jobs)) if progress else it)
    else:
        with ProcessPoolExecutor(workers) as pool:
            it = pool.map(run_case_batch, jobs, chunksize=1)
            batches = list(_progress(it, len(jobs)) if progress else it)
    order = {(c.task, c.arena): i for i, c in enumerate(CASES)}
    results = [r for batch in batches for r in batch]
    return sorted(results, key=lambda r: (order[(r["task"], r["arena"])], r["seed"]))


def _progress(it, total: int):
    """``it`` with a progress bar on stderr (one tick per finished batch of runs)."""
    from tqdm import tqdm

    return tqdm(it, total=total, unit="batch", desc="reproduce")


def _stats(values: list[int]) -> str:
    if not values:
        return "-"
    return f"{sum(values) / len(values):.0f} ({min(values)} to {max(values)})"


def format_report(results: list[dict], seeds: int, first_seed: int = 0) -> str:
    """The markdown table of the paper's figures next to the simulator's."""
    lines = [
        f"Simulator figures over {seeds} seeds ({first_seed}..{first_seed + seeds - 1}), "
        "fixed point.",
        "",
        "| task | arena | steps | paper | simulator: expected policy | simulator: learned at step "
        "mean (min to max) | first reached at step mean (min to max) | clockwise | "
        "longest stuck (steps) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for c in CASES:
        rows = [r for r in results if r["task"] == c.task and r["arena"] == c.arena]
        n = len(rows)
        if c.task == "wander-3":
            cw = sum(r["net_turn_deg"] < 0 for r in rows)
            stuck = [r["longest_stuck_steps"] for r in rows]
            lines.append(
                f"| {c.task} | {c.arena} | {c.steps} | {c.paper} | (none declared) | - | - | "
                f"{cw}/{n} ({100 * cw / n:.0f} %) | {_stats(stuck)} |"
            )
        else:
            ok = [r for r in rows if r["match"]]
            learned = [r["learned_at_step"] for r in ok if r["learned_at_step"]]
            reached = [r["policy_reached_at_step"] for r in rows if r["policy_reached_at_step"]]
            cw = sum(r["net_turn_deg"] < 0 for r in rows)
            lines.append(
                f"| {c.task} | {c.arena} | {c.steps} | {c.paper} | {len(ok)}/{n} "
                f"({100 * len(ok) / n:.0f} %) | {_stats(learned)} | {_stats(reached)} | {cw}/{n} | "
                f"{_stats([r['longest_stuck_steps'] for r in rows])} |"
            )
    lines.append("")
    lines.append("Policies learned that differ from the paper's tables (count):")
    lines.append("")
    for c in CASES:
        if c.task == "wander-3":
            continue
        counts: dict[str, int] = {}
        for r in results:
            if r["task"] == c.task and r["arena"] == c.arena and not r["match"]:
                key = " ".join(f"{s}->{a}" for s, a in r["policy"].items())
                counts[key] = counts.get(key, 0) + 1
        for key, k in sorted(counts.items(), key=lambda kv: -kv[1]):
            lines.append(f"- {c.task} in {c.arena}: `{key}` x {k}")
    return "\n".join(lines) + "\n"
