"""``nxtsim bench``: the performance figures of docs/design.md ("Rules"), as text or one JSON object.

Every physics figure (:data:`REALTIME`) is also given as a ratio to the minimal competent pymunk
loop of :mod:`nxtsim.benchmarks.baseline_bench`, measured in the same process just before that
figure (``<figure>_over_baseline``, e.g. ``wander1_over_baseline``), so that a loaded or slow
machine still shows what nxtsim costs over any pymunk program of the task;
``baseline_steps_per_s`` is the best of those baseline runs.
"""

from __future__ import annotations

import argparse
import importlib
import json
import sys

NAME = "bench"
HELP = "measure simulation, learning and model speed (targets: docs/design.md, Rules)"

STEP_MS = 250  # ms of simulated time per control step

#: key -> (module in nxtsim.benchmarks, function, keyword arguments, target, unit)
FIGURES = {
    "startup": (
        "startup_bench",
        "startup_times",
        {},
        None,
        "whole processes against the minimal pymunk script",
    ),
    "baseline_steps_per_s": ("baseline_bench", "baseline_rate", {}, None, "control steps/s"),
    # absolute rates depend on the machine: their targets are the ratios to the baseline
    "physics_steps_per_s": ("physics_bench", "physics_rate", {}, None, "control steps/s"),
    "physics_sonar_steps_per_s": (
        "physics_bench",
        "physics_rate",
        {"sonar": True},
        None,
        "control steps/s",
    ),
    "wander1_steps_per_s": (
        "physics_bench",
        "learning_rate",
        {"controller": "wander-1"},
        None,
        "learning steps/s",
    ),
    "wander3_steps_per_s": (
        "physics_bench",
        "learning_rate",
        {"controller": "wander-3"},
        None,
        "learning steps/s",
    ),
    "physics_parallel_speedup_2_procs": ("physics_bench", "parallel_speedup", {}, 1.7, "x"),
    "model_q_updates_per_s": ("model_bench", "bench_model_q_updates", {}, 5e7, "Q-updates/s"),
    "physics_sweep_speedup_2_workers": ("model_bench", "bench_physics_sweep_speedup", {}, 1.7, "x"),
    "viewer_over_headless": (
        "viewer_bench",
        "bench_viewer",
        {},
        0.5,
        "x the headless learning rate",
    ),
    "vm_instructions_per_s": ("vm_bench", "vm_rates", {}, 1e6, "instructions/s (one core)"),
    "calibrate_2500_steps_wall_s": (
        "calibrate_bench",
        "calibrate_wall_s",
        {},
        300,
        "s of wall time for nxtsim calibrate on a 2500-step log (2 processes)",
    ),
    "serial_wander2_link_ms_p95": (
        "serial_bench",
        "bench_wander2_step",
        {},
        250,
        "ms of link I/O per step",
    ),
}
#: figures whose target is a ceiling (time, latency) rather than a floor (a rate)
LOWER_IS_BETTER = ("serial_wander2_link_ms_p95", "calibrate_2500_steps_wall_s")
#: targets of the ratios to the baseline (docs/design.md, "Rules": what users feel comes first)
OVER_BASELINE_TARGETS = {"wander1_over_baseline": 0.5}
#: upper bounds of the parts of a figure of several keys (the start-up's whole processes)
PART_TARGETS = {"default_run_over_minimal": 2.0, "default_run_plots_over_minimal": 4.0,
                "startup_s": 0.3}  # fmt: skip
REALTIME = (
    "physics_steps_per_s",
    "physics_sonar_steps_per_s",
    "wander1_steps_per_s",
    "wander3_steps_per_s",
)


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument(
        "--only",
        nargs="+",
        metavar="KEY",
        choices=sorted(FIGURES),
        help="measure only these figures",
    )


def over_baseline_key(key: str) -> str:
    """``wander1_steps_per_s`` -> ``wander1_over_baseline``."""
    return key.replace("_steps_per_s", "_over_baseline")


def measure(keys=None, echo=None) -> dict:
    """Run the benchmarks; returns the figures (skipped ones say why under ``skipped``)."""
    from nxtsim.benchmarks.baseline_bench import baseline_rate

    out: dict = {}
    skipped: dict = {}
    baselines: list[float] = []
    parts: dict[str, list[str]] = {}  # the keys of the figures that give several
    for key in keys or FIGURES:
        module_name, func, kwargs, _, _ = FIGURES[key]
        try:
            module = importlib.import_module(f"nxtsim.benchmarks.{module_name}")
            fn = getattr(module, func)
        except (ImportError, AttributeError) as exc:
            skipped[key] = f"not available: {exc}"
            continue
        if key in REALTIME:  # the baseline just before the figure: the same load on the machine
            baselines.append(baseline_rate())
        value = fn(**kwargs)
        if isinstance(value, dict):  # a figure of several keys
            out.update(value)
            parts[key] = list(value)
        else:
            out[key] = value
        if key == "baseline_steps_per_s":
            baselines.append(value)
        if key in REALTIME:
            out[key.replace("_steps_per_s", "_realtime_factor")] = value * STEP_MS / 1000.0
            out[over_baseline_key(key)] = value / baselines[-1]
        if baselines:
            out["baseline_steps_per_s"] = max(baselines)
        if echo:
            echo(key, out, parts.get(key, [key]))
    if skipped:
        out["skipped"] = skipped
    return out


def run(args: argparse.Namespace) -> int:
    def echo(key, out, produced):
        if not args.json and produced != [key]:
            for name in produced:
                goal = PART_TARGETS.get(name)
                note = (
                    ""
                    if goal is None
                    else (
                        f" (target at most {goal:g})"
                        + (
                            "  ok"
                            if isinstance(out[name], (int, float)) and out[name] <= goal
                            else "  missed"
                        )
                    )
                )
                value = out[name]
                shown = f"{value:>14,.3f}" if isinstance(value, (int, float)) else f"{value!s:>14}"
                print(f"{name:<36} {shown}{note}", flush=True)
        elif not args.json:
            _, _, _, target, unit = FIGURES[key]
            value = out.get(key)
            if isinstance(value, (int, float)):
                mark = (
                    ""
                    if target is None
                    else (
                        "  ok"
                        if (value <= target if key in LOWER_IS_BETTER else value >= target)
                        else "  below target"
                    )
                )
                tgt = "" if target is None else f" (target {target:,g})"
                print(f"{key:<36} {value:>14,.1f} {unit}{tgt}{mark}", flush=True)
                ratio = out.get(over_baseline_key(key)) if key in REALTIME else None
                if ratio is not None:
                    name = over_baseline_key(key)
                    goal = OVER_BASELINE_TARGETS.get(name)
                    note = (
                        ""
                        if goal is None
                        else (
                            f" (target {goal:g})" + ("  ok" if ratio >= goal else "  below target")
                        )
                    )
                    print(f"{name:<36} {ratio:>14,.3f} x the minimal pymunk loop{note}", flush=True)

    figures = measure(args.only, echo)
    if args.json:
        json.dump(figures, sys.stdout, indent=1)
        print()
    elif figures.get("skipped"):
        for k, why in figures["skipped"].items():
            print(f"{k:<36} skipped: {why}")
    return 0
