"""Calibrate the robot model's motors from a run's ``steps.csv`` — simulated or from a real brick.

docs/design.md ("The robot") asks for a model a teacher can calibrate from a real robot's log. Every log
holds, per step, the action, both encoder counts (the step's increase: the tasks zero the encoders
as a step starts) and the battery voltage. In a step whose action repeats the previous one, each
wheel turns at its steady speed (the motor lag has settled), and the motor model of
:class:`nxtsim.sim.devices.Motor` says

    |speed| = k * (|power| / 100 * V_battery - V_deadband)        (deg/s)

Fitting that line per motor gives ``k`` (``motor_speed_per_volt_dps``) and the right motor's gain
relative to the left one (``motor_gain_right``) — the drift. The deadband needs logs at two power
levels or more (wander-1 runs at 80 %, wander-2 and wander-3 at 50 %); with one level it keeps the
robot description's. The result is a robot file for ``nxtsim run --robot``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from nxtsim.errors import ModelError
from nxtsim.robot.spec import RobotSpec
from nxtsim.runner.steps_csv import read_steps

__all__ = ["MotorFit", "Calibration", "calibrate", "wheel_samples"]


@dataclass
class MotorFit:
    """One motor's fitted line: speed per volt, deadband, how well it fits."""

    k_dps_per_v: float
    deadband_v: float
    deadband_fitted: bool
    samples: int
    rms_dps: float
    power_levels: list[int]


@dataclass
class Calibration:
    """Both motors' fits and the robot-file fields they give."""

    left: MotorFit
    right: MotorFit
    sources: list[str] = field(default_factory=list)

    def robot_fields(self) -> dict[str, float]:
        """The RobotSpec fields to override (left motor is the reference, gain 1)."""
        out = {
            "motor_speed_per_volt_dps": round(self.left.k_dps_per_v, 2),
            "motor_gain_left": 1.0,
            "motor_gain_right": round(self.right.k_dps_per_v / self.left.k_dps_per_v, 4),
        }
        if self.left.deadband_fitted and self.right.deadband_fitted:
            out["motor_deadband_v"] = round(self.left.deadband_v, 3)
            out["motor_deadband_extra_right_v"] = round(
                self.right.deadband_v - self.left.deadband_v, 3
            )
        return out

    def drift_cm_per_m(
        self, power: int = 80, battery_v: float = 8.6, track_cm: float = 11.0
    ) -> float:
        """Sideways offset (cm, negative = right) after 1 m straight at ``power`` (loaded V)."""
        v_l = self.left.k_dps_per_v * (power / 100 * battery_v - self.left.deadband_v)
        v_r = self.right.k_dps_per_v * (power / 100 * battery_v - self.right.deadband_v)
        rel = (v_r - v_l) / (0.5 * (v_l + v_r))
        return 100.0**2 * rel / (2 * track_cm)  # y = L^2 * curvature / 2, curvature = rel / track

    def to_toml(self) -> str:
        """A robot file with the fitted fields and, as comments, where they came from."""
        lines = ["# nxtsim robot file: motors calibrated from " + ", ".join(self.sources)]
        for side, fit in (("left", self.left), ("right", self.right)):
            lines.append(
                f"# {side} motor: {fit.k_dps_per_v:.2f} deg/s per V, deadband "
                f"{fit.deadband_v:.3f} V ({'fitted' if fit.deadband_fitted else 'kept'}), "
                f"{fit.samples} steady steps at power {fit.power_levels}, rms {fit.rms_dps:.1f} deg/s"
            )
        lines += [f"{k} = {v!r}" for k, v in self.robot_fields().items()]
        return "\n".join(lines) + "\n"


def wheel_samples(
    steps_csv: str | Path, wheel_powers: dict[int, tuple[int, int]], step_ms: int
) -> dict[str, list[tuple[int, float, float]]]:
    """(|power|, loaded battery V, |speed| deg/s) per wheel from the steady steps of a log."""
    path = Path(steps_csv)
    out: dict[str, list[tuple[int, float, float]]] = {"left": [], "right": []}
    need = ("time_ms", "a", "battery_mv", "enc_left", "enc_right")
    steps = read_steps(path, need, error=ModelError, purpose="a learning run's calibration")
    prev_a, prev_t = None, None
    for line, row in steps:
        try:  # a step lasts from the row before to this one (wander-2's sonar read varies it)
            t = int(row["time_ms"])
            window_ms = t - prev_t if prev_t is not None and t > prev_t else step_ms
        except ValueError:
            t, window_ms = None, step_ms
        prev_t = t
        try:
            a = int(row["a"].lstrip("a"))
        except ValueError:
            raise ModelError(
                f"{path}, line {line}: column a: {row['a']!r} is not an action label like a4"
            ) from None
        if a not in wheel_powers:
            raise ModelError(
                f"{path}, line {line}: action a{a} has no wheel powers "
                f"(the task declares a1..a{max(wheel_powers)})"
            )
        if a == prev_a and row["enc_left"] and row["enc_right"] and row["battery_mv"]:
            volts = int(row["battery_mv"]) / 1000.0
            for side, power, enc in (
                ("left", wheel_powers[a][0], row["enc_left"]),
                ("right", wheel_powers[a][1], row["enc_right"]),
            ):
                if power:
                    out[side].append((abs(power), volts, abs(int(enc)) * 1000.0 / window_ms))
        prev_a = a
    return out


def _fit(samples: list[tuple[int, float, float]], default_deadband: float) -> MotorFit:
    p = np.array([s[0] for s in samples], dtype=float)
    x = p / 100.0 * np.array([s[1] for s in samples])
    y = np.array([s[2] for s in samples])
    levels = sorted({int(v) for v in p})
    if len(levels) >= 2:
        k, c = np.polyfit(x, y, 1)
        deadband, fitted = -c / k, True
    else:
        deadband, fitted = default_deadband, False
        k = float(np.sum(y * (x - deadband)) / np.sum((x - deadband) ** 2))
    rms = float(np.sqrt(np.mean((y - k * (x - deadband)) ** 2)))
    return MotorFit(float(k), float(deadband), fitted, len(samples), rms, levels)


def calibrate(
    logs: list[tuple[str | Path, type]], robot: RobotSpec | None = None, min_samples: int = 20
) -> Calibration:
    """Fit both motors from ``logs``: (steps.csv, task class with ``WHEEL_POWERS``) pairs."""
    robot = robot or RobotSpec()
    merged: dict[str, list] = {"left": [], "right": []}
    sources = []
    for path, cls in logs:
        powers = getattr(cls, "WHEEL_POWERS", None)
        if not powers:
            raise ModelError(
                f"task {cls.NAME!r} declares no WHEEL_POWERS: nxtsim cannot tell what "
                "its actions asked of the wheels"
            )
        # a row's encoders count from execute_action to the row: the step and the program's time
        got = wheel_samples(path, powers, cls.STEP_TIME + getattr(cls, "PROGRAM_TIME_MS", 0))
        for side in merged:
            merged[side] += got[side]
        sources.append(f"{Path(path).parent.name or path} ({cls.NAME})")
    for side, samples in merged.items():
        if len(samples) < min_samples:
            raise ModelError(
                f"only {len(samples)} steady steps of the {side} wheel (an action "
                f"repeated with the wheel powered); {min_samples} are needed: give a "
                "longer log or more logs"
            )
    left = _fit(merged["left"], robot.motor_deadband_v)
    right = _fit(merged["right"], robot.motor_deadband_v + robot.motor_deadband_extra_right_v)
    if not (math.isfinite(left.k_dps_per_v) and left.k_dps_per_v > 0):
        raise ModelError("the left wheel's speed does not grow with power: cannot fit the motor")
    return Calibration(left, right, sources)
