"""``nxtsim reproduce --claims``: the paper's claims about wander-3 (5.2.4), measured.

* **The drift ablation.** The paper: the learned policies circle the arena clockwise "because the
  robot drifts right". wander-3 runs again in A and C with the drift removed (the right motor as
  the left: same gain, no extra deadband) and mirrored (the left motor gets the right one's gain
  and extra deadband), each as robot overrides on top of the run's own robot; the clockwise share
  of each, with its 95 % Wilson interval, beside the default drift's. If the drift explained the
  sense, the mirrored robot would circle anticlockwise.
* **"C learns better than A".** The score of a run is its greedy policy's reward per step over a
  fixed evaluation: :data:`EVAL_STEPS` steps of the final policy (no exploration, no learning)
  from the arena's start pose, seeded with the run's seed, in the arena it learned in ("own")
  and in arena B, which neither learned in ("common"). Per training arena: the mean score with a
  95 % t interval, and the difference C - A with a 95 % Welch interval. The own-arena score
  compares each with its own difficulty; the common one compares the policies on equal ground.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor

from nxtsim.analysis.contacts import wilson_interval
from nxtsim.analysis.reproduce import run_case_batch
from nxtsim.robot.spec import RobotSpec

__all__ = ["EVAL_STEPS", "COMMON_ARENA", "drift_variant", "evaluate_policy", "measure_claims",
           "format_claims"]  # fmt: skip

EVAL_STEPS = 500  # greedy steps of a policy's evaluation
COMMON_ARENA = "B"  # where policies learned in A and in C are compared on equal ground
TASK, STEPS, ARENAS = "wander-3", 2000, ("A", "C")


def drift_variant(robot: dict, variant: str) -> dict:
    """``robot``'s overrides with its drift kept (``"default"``), removed or mirrored."""
    spec = RobotSpec.from_dict(dict(robot))
    if variant == "default":
        return dict(robot)
    if variant == "none":
        return {**robot, "motor_gain_right": spec.motor_gain_left,
                "motor_deadband_extra_right_v": 0.0}  # fmt: skip
    if variant == "mirrored":  # the left motor now the weaker one that needs more voltage
        extra = spec.motor_deadband_extra_right_v
        return {**robot, "motor_gain_left": spec.motor_gain_right,
                "motor_gain_right": spec.motor_gain_left,
                "motor_deadband_v": spec.motor_deadband_v + extra,
                "motor_deadband_extra_right_v": -extra}  # fmt: skip
    raise ValueError(f"unknown drift variant {variant!r}")


def evaluate_policy(args: tuple[str, int, dict, Sequence[int]]) -> float:
    """Reward per step of the greedy ``policy`` (1-based actions) over EVAL_STEPS in ``arena``."""
    arena, seed, robot, policy = args
    from nxtsim.controller.registry import load_controller
    from nxtsim.learning.step import act_and_observe, call_controller, first_state, new_controller
    from nxtsim.sim.simulation import Simulation

    cls = load_controller(TASK)
    sim = Simulation(arena=arena, seed=seed, robot=dict(robot))
    controller = new_controller(cls)
    call_controller(controller, "setup", sim.brick)
    s, total = first_state(controller, sim.brick), 0.0
    for _ in range(EVAL_STEPS):
        s, r = act_and_observe(controller, sim.brick, s, int(policy[s - 1]))
        total += r
    return total / EVAL_STEPS


def _policy_of(result: dict) -> list[int]:
    """A run's final policy as 1-based actions (its summary's ``{"s1": "a4", ...}``)."""
    by_state = {int(k.split()[0][1:]): int(v.split()[0][1:]) for k, v in result["policy"].items()}
    return [by_state[s] for s in sorted(by_state)]


def _mean_interval(values: Sequence[float]) -> tuple[float, float | None, float | None]:
    """Mean and 95 % t interval (None bounds with fewer than two values)."""
    from scipy.stats import t

    n = len(values)
    mean = sum(values) / n
    if n < 2:
        return mean, None, None
    sd = math.sqrt(sum((v - mean) ** 2 for v in values) / (n - 1))
    half = float(t.ppf(0.975, n - 1)) * sd / math.sqrt(n)
    return mean, mean - half, mean + half


def _welch(a: Sequence[float], b: Sequence[float]) -> tuple[float, float | None, float | None]:
    """mean(b) - mean(a) and its 95 % Welch interval (None bounds with fewer than two each)."""
    from scipy.stats import t

    ma, mb = sum(a) / len(a), sum(b) / len(b)
    if min(len(a), len(b)) < 2:
        return mb - ma, None, None
    va = sum((x - ma) ** 2 for x in a) / (len(a) - 1) / len(a)
    vb = sum((x - mb) ** 2 for x in b) / (len(b) - 1) / len(b)
    se = math.sqrt(va + vb)
    if se == 0:
        return mb - ma, mb - ma, mb - ma
    dof = (va + vb) ** 2 / (va**2 / (len(a) - 1) + vb**2 / (len(b) - 1))
    half = float(t.ppf(0.975, dof)) * se
    return mb - ma, mb - ma - half, mb - ma + half


def _pool_map(fn, jobs: list, workers: int) -> list:
    if workers == 1:
        return [fn(j) for j in jobs]
    with ProcessPoolExecutor(workers) as pool:
        return list(pool.map(fn, jobs, chunksize=1))


def measure_claims(
    results: list[dict], robots: dict[int, dict], workers: int | None = None
) -> dict:
    """The drift ablation and the C-against-A scores, from ``reproduce``'s ``results`` (its
    wander-3 runs are the default drift's) and each seed's robot overrides ``robots``."""
    workers = workers or os.cpu_count() or 1
    seeds = sorted(robots)
    chunks = [seeds[k::workers] for k in range(min(workers, len(seeds)))]
    variants = ("none", "mirrored")
    jobs = [(TASK, arena, STEPS, chunk, [drift_variant(robots[s], v) for s in chunk])
            for v in variants for arena in ARENAS for chunk in chunks]  # fmt: skip
    batches = _pool_map(run_case_batch, jobs, workers)
    runs = {("default", a): [r for r in results if r["task"] == TASK and r["arena"] == a]
            for a in ARENAS}  # fmt: skip
    for i, (job, batch) in enumerate(zip(jobs, batches, strict=True)):
        variant = variants[i // (len(ARENAS) * len(chunks))]
        runs.setdefault((variant, job[1]), []).extend(batch)
    drift = []
    for variant in ("default", "none", "mirrored"):
        for arena in ARENAS:
            rows = runs[(variant, arena)]
            k = sum(r["net_turn_deg"] < 0 for r in rows)
            drift.append({"drift": variant, "arena": arena, "clockwise": k, "runs": len(rows),
                          "ci": list(wilson_interval(k, len(rows)))})  # fmt: skip
    return {"drift_ablation": drift, "c_better_than_a": _scores(runs, robots, workers)}


def _scores(runs: dict, robots: dict[int, dict], workers: int) -> dict:
    """Each wander-3 run's greedy score in its own arena and in COMMON_ARENA, and the C - A
    differences."""
    trained = [(a, r) for a in ARENAS for r in runs[("default", a)]]
    jobs = [(where, r["seed"], robots[r["seed"]], _policy_of(r))
            for a, r in trained for where in (a, COMMON_ARENA)]  # fmt: skip
    values = _pool_map(evaluate_policy, jobs, workers)
    score: dict[tuple[str, str], list[float]] = {}
    for (a, _), own, common in zip(trained, values[0::2], values[1::2], strict=True):
        score.setdefault((a, "own"), []).append(own)
        score.setdefault((a, "common"), []).append(common)
    out: dict = {"eval_steps": EVAL_STEPS, "common_arena": COMMON_ARENA, "by_arena": []}
    for a in ARENAS:
        for where in ("own", "common"):
            mean, lo, hi = _mean_interval(score[(a, where)])
            out["by_arena"].append({"trained_in": a, "evaluated_in": a if where == "own" else
                                    COMMON_ARENA, "mean": mean, "ci": [lo, hi],
                                    "scores": score[(a, where)]})  # fmt: skip
    for where in ("own", "common"):
        diff, lo, hi = _welch(score[("A", where)], score[("C", where)])
        out[f"difference_{where}"] = {"c_minus_a": diff, "ci": [lo, hi]}
    return out


def _span(ci: list, fmt: str) -> str:
    lo, hi = ci
    return "-" if lo is None else f"{lo:{fmt}} to {hi:{fmt}}"


def format_claims(claims: dict) -> str:
    """The markdown of :func:`measure_claims`."""
    lines = ["", "wander-3's clockwise share by drift (paper 5.2.4: 'the robot drifts right'):", "",
             "| drift | arena | clockwise | 95 % interval |", "|---|---|---|---|"]  # fmt: skip
    for d in claims["drift_ablation"]:
        lo, hi = d["ci"]
        lines.append(f"| {d['drift']} | {d['arena']} | {d['clockwise']}/{d['runs']} | "
                     f"{100 * lo:.0f}-{100 * hi:.0f} % |")  # fmt: skip
    sc = claims["c_better_than_a"]
    lines += ["", f"'C learns better than A': the greedy policy's reward per step over "
              f"{sc['eval_steps']} steps, in its own arena and in {sc['common_arena']}:", "",
              "| trained in | evaluated in | mean reward per step | 95 % interval |",
              "|---|---|---|---|"]  # fmt: skip
    for e in sc["by_arena"]:
        lines.append(f"| {e['trained_in']} | {e['evaluated_in']} | {e['mean']:.3f} | "
                     f"{_span(e['ci'], '.3f')} |")  # fmt: skip
    for where in ("own", "common"):
        d = sc[f"difference_{where}"]
        lines.append(f"\nC - A, {where} arena: {d['c_minus_a']:+.3f} "
                     f"(95 %: {_span(d['ci'], '+.3f')})")  # fmt: skip
    return "\n".join(lines) + "\n"
