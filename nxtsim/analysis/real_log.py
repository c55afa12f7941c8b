"""A run folder read for calibration: what a real brick's log holds, and nothing it does not.

A real brick's ``steps.csv`` has the columns of a simulated one with the pose empty. Over a link
(``nxtsim run --brick serial:DEV``) the encoder columns hold the counts the controller last *read*: the
wander tasks read them only when no bumper is pressed at the step's end, so a contact row repeats
the count of an earlier step. The battery is read every ``BATTERY_EVERY_REAL`` steps. This module
turns a folder into arrays the fits use (:class:`RunLog`) and says clearly what is missing:

* ``fresh``: the rows whose encoder counts belong to the step (no bumper pressed at the row);
* ``battery_v``: the loaded battery voltage of every step, from the readings there are and the
  robot description's sag under load;
* the contact transitions P(s'|s,a) of the states in which a bumper is pressed (:func:`contact_counts`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from nxtsim.errors import CalibrationError
from nxtsim.robot.spec import RobotSpec
from nxtsim.runner.steps_csv import read_steps

__all__ = ["RunLog", "read_run", "contact_counts", "MIN_STEPS"]

MIN_STEPS = 200  # rows below which a log cannot calibrate anything
NEED = ("time_ms", "s", "a", "sp", "enc_left", "enc_right", "battery_mv")


@dataclass
class RunLog:
    """One run folder's steps, as arrays (one entry per row)."""

    folder: Path
    controller: Any  # the controller class (a shipped one, or a RecordedController)
    summary: dict[str, Any]
    s: np.ndarray  # state at the step's start (1-based)
    a: np.ndarray  # action (1-based)
    sp: np.ndarray  # state at the step's end
    enc: np.ndarray  # (n, 2) encoder increases left, right (deg); nan when not logged
    fresh: np.ndarray  # bool: the row's encoder counts were read in that step
    pressed: np.ndarray  # bool: a bumper was pressed at the row's observation
    battery_v: np.ndarray  # loaded battery voltage during the step (V)
    battery_open_v: float  # the battery's open-circuit voltage at the log's start (V)
    battery_readings: int  # rows with a new battery reading
    period_ms: float  # the median time between rows (the step and the loop's own time)
    window_ms: np.ndarray  # each row's encoder window: its time since the row before (simulated
    #                       log; a real brick's clock jitters with the link: the median period)

    @property
    def real(self) -> bool:
        """True for a log from a brick other than the Simulation's own."""
        return str(self.summary.get("brick") or "sim") != "sim"

    @property
    def name(self) -> str:
        return self.folder.name or str(self.folder)

    @property
    def link_delay_ms(self) -> float:
        """Brick time (ms) from a step's readings to its motor command taking effect: 0 for a
        program on the brick or a simulated log; over a link, the step's measured round trip
        (summary.json ``link.latency_ms``, wall ms) times the link's ``time_scale``. SerialBrick
        reads the step's sensors in one burst at the step's start and sends the motors when the
        reply is back, so the command lands about one round trip after the readings."""
        link = self.summary.get("link")
        if not self.real or not isinstance(link, dict):
            return 0.0
        latency, scale = link.get("latency_ms"), link.get("time_scale", 1.0)
        mean = latency.get("mean") if isinstance(latency, dict) else None
        ok = all(isinstance(x, int | float) and math.isfinite(x) and x >= 0 for x in (mean, scale))
        return float(mean) * float(scale) if ok else 0.0

    def wheel_powers(self) -> np.ndarray:
        """(n, 2) the powers (%) each row's action asked of the left and right wheel."""
        powers = self.controller.WHEEL_POWERS
        return np.array([powers[int(a)] for a in self.a], dtype=float)


def _label(text: str, prefix: str, path: Path, line: int, column: str) -> int:
    try:
        if not text.startswith(prefix):
            raise ValueError
        return int(text[len(prefix) :])
    except ValueError:
        raise CalibrationError(
            f"{path}, line {line}: column {column}: {text!r} is not a label like {prefix}2"
        ) from None


def _summary(folder: Path) -> dict[str, Any]:
    """The run's summary.json; for an interrupted run (steps.csv but no summary.json) its
    run.json, saying so on stderr. Read through the run-folder reader: a link out of the folder,
    a pipe or a device is refused, never followed or waited on."""
    import sys

    from nxtsim.files import parse_json_object, read_run_folder_text, short_path

    shown = short_path(folder)
    name = "summary.json"
    text = read_run_folder_text(folder, name, "run summary", CalibrationError)
    if text is None:
        name = "run.json"
        text = read_run_folder_text(folder, name, "run options", CalibrationError)
        if text is None:
            raise CalibrationError(
                f"{shown}: no summary.json: calibrate needs the run's summary (the controller and its "
                "wheel powers); give the folder nxtsim run wrote"
            )
        print(f"{shown}: an interrupted run (steps.csv but no summary.json): calibrating from "
              "the steps it logged", file=sys.stderr)  # fmt: skip
    return parse_json_object(text, f"{shown}/{name}", CalibrationError)


def read_run(folder: str | Path, robot: RobotSpec | None = None) -> RunLog:
    """The run in ``folder`` (its steps.csv and summary.json), checked for what calibration needs."""
    from nxtsim.controller.recorded import controller_of_run
    from nxtsim.files import run_folder_file, short_path

    folder = Path(folder)
    if not folder.is_dir():
        raise CalibrationError(f"{short_path(folder)}: no such run folder")
    path = run_folder_file(folder, "steps.csv", CalibrationError)  # a link out of it is refused
    if path is None:
        raise CalibrationError(
            f"{short_path(folder)}: no steps.csv: not a run folder (nxtsim run writes steps.csv "
            "and summary.json into its --out folder)"
        )
    summary = _summary(folder)
    controller = controller_of_run(summary)
    powers = getattr(controller, "WHEEL_POWERS", None)
    if not powers:
        raise CalibrationError(
            f"{folder}: controller {controller.NAME!r} declares no WHEEL_POWERS: nxtsim cannot tell what its "
            "actions asked of the wheels (record a run of random_walk)"
        )
    robot = robot or RobotSpec()
    bumper_cols = [f"sensor_S{robot.left_bumper + 1}", f"sensor_S{robot.right_bumper + 1}"]
    need = (*NEED, *bumper_cols)
    rows = []
    for line, row in read_steps(path, need, error=CalibrationError, purpose="calibration"):
        a = _label(row["a"], "a", path, line, "a")
        if a not in powers:
            raise CalibrationError(
                f"{path}, line {line}: action a{a} has no wheel powers "
                f"(the controller declares a1..a{max(powers)})"
            )
        rows.append((line, row, a))
    if len(rows) < MIN_STEPS:
        raise CalibrationError(
            f"{path}: {len(rows)} steps; calibration needs at least {MIN_STEPS} (the teacher's "
            "procedure runs random_walk for 2500 steps)"
        )
    return _arrays(folder, path, controller, summary, rows, bumper_cols, robot)


def _number(text: str) -> float:
    try:
        return float(text) if text.strip() else np.nan
    except ValueError:
        return np.nan


def _arrays(
    folder: Path,
    path: Path,
    controller: Any,
    summary: dict[str, Any],
    rows: list[tuple[int, dict[str, str], int]],
    bumper_cols: list[str],
    robot: RobotSpec,
) -> RunLog:
    """The columns of ``rows`` (line, row, action) as a :class:`RunLog`."""
    n = len(rows)
    s, sp, a = np.zeros(n, int), np.zeros(n, int), np.zeros(n, int)
    enc, t, mv = np.full((n, 2), np.nan), np.zeros(n), np.full(n, np.nan)
    pressed = np.zeros(n, bool)
    for i, (line, row, act) in enumerate(rows):
        s[i] = _label(row["s"], "s", path, line, "s")
        sp[i] = _label(row["sp"], "s", path, line, "sp")
        a[i] = act
        enc[i] = (_number(row["enc_left"]), _number(row["enc_right"]))
        t[i] = _number(row["time_ms"])
        mv[i] = _number(row["battery_mv"])
        pressed[i] = any(_number(row[c]) == 1 for c in bumper_cols)
    period = float(np.nanmedian(np.diff(t))) if n > 1 else float(controller.STEP_TIME)
    if not np.isfinite(period) or period <= 0:
        raise CalibrationError(f"{path}: column time_ms does not grow from row to row")
    fresh = ~pressed & np.isfinite(enc).all(axis=1)
    volts, open_v, readings = _battery(path, t, mv, _powers(controller, a), robot)
    window = np.full(n, period)
    if str(summary.get("brick") or "sim") == "sim":  # exact times: each step's own length
        window = np.diff(t, prepend=t[0] - period)
        window = np.where(window > 0, window, period)
    return RunLog(
        folder, controller, summary, s, a, sp, enc, fresh, pressed, volts, open_v, readings, period,
        window,
    )  # fmt: skip


def _powers(controller: Any, a: np.ndarray) -> np.ndarray:
    return np.array([controller.WHEEL_POWERS[int(x)] for x in a], dtype=float)


def _battery(
    path: Path, t: np.ndarray, mv: np.ndarray, powers: np.ndarray, robot: RobotSpec
) -> tuple[np.ndarray, float, int]:
    """Every step's loaded battery voltage (V), the open-circuit voltage at the log's start, and
    the number of readings used.

    A reading counts where the column changes (a real brick's log repeats the last reading in
    every row). The sag under load is the robot description's (``battery_internal_ohm`` times the
    current the step's wheel powers draw): the open-circuit voltage, reading plus sag, is a
    straight line in time fitted to the readings; each step's voltage is that line less its sag.
    """
    have = np.isfinite(mv)
    if not have.any():
        raise CalibrationError(
            f"{path}: column battery_mv is empty in every row: the motor fit needs the battery "
            "(nxtsim run reads it every 40 steps on a real brick)"
        )
    new = have & np.r_[True, mv[1:] != mv[:-1]]
    sag = robot.battery_internal_ohm * _current_a(powers, robot)
    open_v = mv[new] / 1000.0 + sag[new]
    x = (t[new] - t[0]) / 1e6
    if len(x) >= 3 and np.ptp(x) > 0:
        slope, start = np.polyfit(x, open_v, 1)
    else:
        slope, start = 0.0, float(np.mean(open_v))
    return start + slope * (t - t[0]) / 1e6 - sag, float(start), int(new.sum())


def _current_a(powers: np.ndarray, robot: RobotSpec) -> np.ndarray:
    """The current (A) each step's wheel powers draw, as the simulated battery counts it."""
    on = powers != 0
    wheels = on * robot.motor_idle_current_a + np.abs(powers) / 100.0 * robot.motor_current_a
    return robot.brick_current_a + wheels.sum(axis=1)


def contact_counts(log: RunLog) -> tuple[list[int], dict[tuple[int, int], dict[int, int]]]:
    """The contact states of ``log`` and its counts of s' per (contact state, action).

    A contact state is one whose observations mostly had a bumper pressed (as the contact
    study's :func:`~nxtsim.analysis.contacts.contact_study` decides it in the simulator)."""
    states = sorted(set(log.s) | set(log.sp))
    contact = []
    for state in states:
        seen = log.sp == state
        if seen.any() and 2 * int(log.pressed[seen].sum()) > int(seen.sum()):
            contact.append(int(state))
    counts: dict[tuple[int, int], dict[int, int]] = {}
    for s, a, sp in zip(log.s, log.a, log.sp, strict=True):
        if int(s) in contact:
            cell = counts.setdefault((int(s), int(a)), {})
            cell[int(sp)] = cell.get(int(sp), 0) + 1
    return contact, counts
