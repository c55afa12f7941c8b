"""``nxtsim calibrate``: the numbers that decide the contacts, fitted to real-brick logs alone.

Two fits, in order (docs/physics.md, "What one real log settles"):

1. the motors (:mod:`nxtsim.analysis.motor_fit`): the encoder traces replayed through the motor
   model give the speed per volt of each wheel, the time constants and, with two power levels,
   the deadband;
2. the contacts (:mod:`nxtsim.analysis.contact_fit`): the logged transitions P(s'|s,a) from the
   contact states, matched by simulating the log's controller with those motors, give the touch
   sensors' click force, the wall and wheel friction and the buttons' spacing.

Then the fitted robot is simulated once more (``check_steps`` steps) for the contact table beside
the log's. The result writes a robot file (``nxtsim run --robot``, ``nxtsim reproduce --robot``)
and a report saying what the logs could not pin down.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from nxtsim.analysis.contact_fit import CONTACT_BOX, MIN_CONTACT_STEPS, ContactFit, fit_contacts
from nxtsim.analysis.contacts import wilson_interval
from nxtsim.analysis.motor_fit import MotorFit, fit_motors
from nxtsim.analysis.real_log import RunLog, contact_counts, read_run
from nxtsim.errors import CalibrationError
from nxtsim.robot.spec import FIELD_RANGES, RobotSpec

__all__ = ["Calibration", "CalibrationOptions", "calibrate_runs", "contact_rows"]


@dataclass
class CalibrationOptions:
    """What the fit simulates and how much (the defaults keep it under 5 minutes on 2 cores)."""

    arena: str | None = None  # None: the arena the first log names
    seed: int = 0  # every simulation's seed and the design's (the same inputs, the same file)
    design: int = 48  # simulations per stage of the contact fit (two stages)
    sim_steps: int = 5000  # steps of each simulation in the design
    check_steps: int = 20000  # steps of the fitted robot's own contact table
    jobs: int = 2  # worker processes
    motors_only: bool = False
    progress: bool = False


@dataclass
class Calibration:
    """Everything the fit found, for the robot file, the report and the figure."""

    logs: list[RunLog]
    motors: MotorFit
    contacts: ContactFit | None
    fields: dict[str, float]  # RobotSpec fields of the fitted robot (differences from default)
    notes: dict[str, str]  # field -> why it keeps the default / what it includes
    log_counts: dict[tuple[int, int], dict[int, int]] = field(default_factory=dict)
    fit_counts: dict[tuple[int, int], dict[int, int]] = field(default_factory=dict)
    task: str = ""
    arena: str = "A"
    seconds: float = 0.0

    def not_pinned(self) -> list[str]:
        """The fields the logs could not pin down (kept at the robot description's value)."""
        out = [
            n
            for n, ok in self.motors.pinned.items()
            if not ok and n in FIELD_RANGES and n != "command_latency_ms"  # measured, not fitted
        ]
        if self.contacts is None:
            return out + list(CONTACT_BOX)
        return out + [n for n, ok in self.contacts.pinned.items() if not ok]


def contact_rows(counts: dict[tuple[int, int], dict[int, int]]) -> dict[tuple[int, int], dict]:
    """Per (s, a): n, the freed share (s' = s1) and its Wilson 95 % interval, P(s'|s,a)."""
    out = {}
    for cell, seen in sorted(counts.items()):
        n = sum(seen.values())
        freed = seen.get(1, 0)
        out[cell] = {
            "n": n,
            "freed": freed / n if n else math.nan,
            "ci": wilson_interval(freed, n),
            "next": {k: v / n for k, v in sorted(seen.items())} if n else {},
        }
    return out


def _run_units(jobs: int, progress: bool, label: str) -> Callable:
    """``run_units(fn, units)``: the units on ``jobs`` processes, with a tqdm bar if asked."""
    from nxtsim.analysis.executors import map_units

    def run(fn, units):
        bar = None
        if progress:
            from tqdm import tqdm

            bar = tqdm(total=len(units), desc=label, unit="sim", dynamic_ncols=True)
        executor = "process" if jobs > 1 else "serial"
        for _, result in map_units(fn, units, executor, jobs):
            if bar is not None:
                bar.update()
            yield result
        if bar is not None:
            bar.close()

    return run


def _contact_logs(logs: list[RunLog]) -> tuple[list[RunLog], str]:
    """The logs the contact fit can simulate: a shipped controller's, the first log's."""
    from nxtsim.controller.template import QLearningController

    controller = logs[0].controller
    if not (isinstance(controller, type) and issubclass(controller, QLearningController)):
        return [], (
            f"the controller {controller.NAME!r} of {logs[0].name} is not a shipped Q-learning "
            "controller: the contact fit simulates the controller's own code (record a run of "
            "random_walk)"
        )
    return [log for log in logs if log.controller is controller], ""


def _merge(counts_list: Iterable[dict]) -> dict[tuple[int, int], dict[int, int]]:
    merged: dict[tuple[int, int], dict[int, int]] = {}
    for counts in counts_list:
        for cell, seen in counts.items():
            into = merged.setdefault(cell, {})
            for k, v in seen.items():
                into[k] = into.get(k, 0) + v
    return merged


def _simulation(logs: list[RunLog], arena: str, robot: dict, opts: CalibrationOptions) -> dict:
    """The unit every contact simulation shares: the logs' controller, arena, step length,
    motors."""
    controller = logs[0].controller
    period = sorted(log.period_ms for log in logs)[len(logs) // 2]
    return {
        "task": controller.NAME,
        "arena": arena,
        "steps": opts.sim_steps,
        "seed": opts.seed,
        "robot": dict(robot),
        "program_ms": max(0, int(round(period - controller.STEP_TIME))),
        "index": 0,
    }


def calibrate_runs(
    folders: list[str | Path], opts: CalibrationOptions | None = None
) -> Calibration:
    """Fit the robot to the run folders ``folders`` (module docstring)."""
    opts = opts or CalibrationOptions()
    started = time.perf_counter()
    default = RobotSpec()
    if not folders:
        raise CalibrationError("give at least one run folder")
    logs = [read_run(f, default) for f in folders]
    link_ms = _link_delay_ms(logs)  # the logs' own delay, in every fit; not the robot's
    motors = fit_motors(logs, dataclasses.replace(default, command_latency_ms=link_ms))
    fields = {
        **motors.robot_fields(default),
        "battery_v": _battery(logs),
        "command_latency_ms": link_ms,
    }
    notes = _motor_notes(motors, default, link_ms)
    arena = opts.arena or str(logs[0].summary.get("arena") or "A")
    cal = Calibration(logs, motors, None, fields, notes, task=logs[0].controller.NAME, arena=arena)
    usable, why = _contact_logs(logs)
    cal.log_counts = _merge(contact_counts(log)[1] for log in usable)
    contact_steps = sum(sum(c.values()) for c in cal.log_counts.values())
    if opts.motors_only:
        why = "--motors-only"
    elif not why and contact_steps < MIN_CONTACT_STEPS:
        why = (
            f"only {contact_steps} steps begun in contact in the log(s); the contact fit needs "
            f"{MIN_CONTACT_STEPS} (a random_walk of 2500 steps in a walled arena gives ~350)"
        )
    if why:
        for name in CONTACT_BOX:
            notes[name] = f"not fitted: {why}; the default {getattr(default, name):g} kept"
    else:
        base = _simulation(usable, arena, fields, opts)
        run = _run_units(opts.jobs, opts.progress, "contact fit")
        defaults = {n: getattr(default, n) for n in CONTACT_BOX}
        cal.contacts = fit_contacts(cal.log_counts, base, defaults, run, opts.design, opts.seed)
        fields.update({n: round(v, 3) for n, v in cal.contacts.values.items()})
        notes.update(_contact_notes(cal.contacts, default))
        check = {**base, "steps": opts.check_steps, "robot": dict(fields)}
        from nxtsim.analysis.contact_fit import simulate_counts

        got = simulate_counts(check)["counts"]
        cal.fit_counts = {
            tuple(int(x) for x in key.split(",")): {int(k): v for k, v in c.items()}
            for key, c in got.items()
        }
    fields["command_latency_ms"] = default.command_latency_ms  # the robot, not the link
    cal.fields = {k: v for k, v in fields.items() if v != getattr(default, k)}
    cal.seconds = time.perf_counter() - started
    return cal


def _battery(logs: list[RunLog]) -> float:
    """The open-circuit battery voltage the first log started on, inside FIELD_RANGES."""
    r = FIELD_RANGES["battery_v"]
    low = RobotSpec().battery_empty_v + 0.1
    return round(min(max(logs[0].battery_open_v, low, r.low), r.high), 2)


def _link_delay_ms(logs: list[RunLog]) -> float:
    """The median of the logs' link delays (:attr:`RunLog.link_delay_ms`), to 0.1 ms."""
    delays = sorted(log.link_delay_ms for log in logs)
    return round(delays[len(delays) // 2], 1)


def _motor_notes(motors: MotorFit, default: RobotSpec, link_ms: float) -> dict[str, str]:
    kept = f"{default.command_latency_ms:g} ms written (a program on the brick has no link)"
    notes = {
        "command_latency_ms": (
            f"the link's delay, {link_ms:g} ms of brick time (the log's measured round trips x "
            f"its time scale), was modelled in both fits and so kept out of the time "
            f"constants; {kept}"
            if link_ms > 0
            else f"no link in the log(s); {kept}"
        ),
        "battery_v": "the open-circuit voltage the log started on (from its battery readings)",
    }
    if not motors.pinned["motor_deadband_v"]:
        se = motors.stderr["motor_deadband_v"]
        notes["motor_deadband_v"] = (
            f"not pinned down (standard error {se:.2g} V: one power level only scales the "
            f"speed); the default {default.motor_deadband_v:g} V kept"
        )
    return notes


def _contact_notes(fit: ContactFit, default: RobotSpec) -> dict[str, str]:
    notes = {}
    for name in CONTACT_BOX:
        lo, hi = fit.interval[name]
        span = f"95 % bootstrap interval {lo:.3g}..{hi:.3g}"
        if name in fit.kept_default:
            notes[name] = f"not pinned down ({span}); the default {getattr(default, name):g} kept"
        elif not fit.pinned[name]:
            notes[name] = f"not pinned down ({span}); the default lies outside it: fitted value"
        else:
            notes[name] = f"fitted ({span})"
    return notes


def summary_json(cal: Calibration) -> dict[str, Any]:
    """The calibration as one JSON-able object (``nxtsim calibrate --json``)."""

    def rows(counts):
        return [
            {"state": f"s{s}", "action": f"a{a}", "n": r["n"],
             "freed": None if r["n"] == 0 else round(r["freed"], 4),
             "ci": [round(r["ci"][0], 4), round(r["ci"][1], 4)]}
            for (s, a), r in contact_rows(counts).items()
        ]  # fmt: skip

    return {
        "logs": [log.name for log in cal.logs],
        "task": cal.task,
        "arena": cal.arena,
        "robot": cal.fields,
        "not_pinned": cal.not_pinned(),
        "notes": cal.notes,
        "motors": {
            "values": cal.motors.values,
            "stderr": cal.motors.stderr,
            "rms_deg": cal.motors.rms_deg,
            "rows": cal.motors.rows,
        },  # fmt: skip
        "contacts": None
        if cal.contacts is None
        else {
            "values": cal.contacts.values,
            "interval": cal.contacts.interval,
            "pinned": cal.contacts.pinned,
            "flat_directions": cal.contacts.flat_directions,
            "simulations": cal.contacts.simulations,
        },  # fmt: skip
        "log_table": rows(cal.log_counts),
        "fitted_table": rows(cal.fit_counts),
        "seconds": round(cal.seconds, 1),
    }
