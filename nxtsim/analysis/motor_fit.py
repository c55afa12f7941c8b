"""The motors fitted to the encoder traces: every logged step replayed through the motor model.

Each row of a log says what the step asked of the wheels (the action's ``WHEEL_POWERS``), under
which battery voltage, and how far each wheel turned (the encoder increase, when it was read). The
motor model of :class:`nxtsim.sim.devices.Motor` is a first-order lag toward

    target = sign(power) * k * (|power| / 100 * V - V_deadband)      (deg/s; 0 when unpowered)

with the time constant ``motor_time_constant_ms`` while powered and ``brake_time_constant_ms``
when a power of 0 brakes the wheel (the wander tasks' stop is ``Off``, a brake). A command
takes effect ``command_latency_ms`` into its step (a link's delay: over direct commands the
encoders are sampled at the step's start and the command follows; 0 for NXC on the brick). The
lag's exact solution over one step of length W, starting from the speed the previous step left,
gives the step's count; so the whole log is replayed for a candidate (k_left, k_right, tau,
tau_brake, deadband) and scipy's ``least_squares`` (trust-region reflective, bounded by FIELD_RANGES) fits
the counts of the rows whose encoders were read.

A parameter is *pinned down* when its 95 % interval (1.96 standard errors from the fit's
Jacobian, the linearised profile) reaches at most ``PIN_FRACTION`` of its value either side. One
power level cannot separate the deadband from the speed per volt (both only scale the steady
speed): then the deadband keeps the robot description's value, is reported as not pinned down,
and the others are fitted again with it fixed. The latency is never fitted: a step's count
only sees latency + time constant (a delayed command and a slower lag lose the same degrees),
so the robot description's latency is used as given: ``nxtsim calibrate`` gives the link's
delay it measured (:attr:`nxtsim.analysis.real_log.RunLog.link_delay_ms`), so that the time
constants found are the motor's own.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from nxtsim.analysis.real_log import RunLog
from nxtsim.errors import CalibrationError
from nxtsim.robot.spec import FIELD_RANGES, RobotSpec

__all__ = ["MotorFit", "fit_motors", "replay_counts", "MOTOR_PARAMETERS", "PIN_FRACTION"]

#: the fitted figures, in the order of the parameter vector
MOTOR_PARAMETERS = (
    "motor_speed_per_volt_dps",
    "motor_speed_per_volt_right_dps",  # k of the right wheel; written as motor_gain_right
    "motor_time_constant_ms",
    "brake_time_constant_ms",
    "motor_deadband_v",
    "command_latency_ms",
)
_RANGE_OF = {"motor_speed_per_volt_right_dps": "motor_speed_per_volt_dps"}
PIN_FRACTION = 0.25  # a 95 % interval within this share of the value either side pins it
MIN_FRESH = 100  # rows with read encoders below which the motors are not fitted


@dataclass
class MotorFit:
    """The fitted motor figures, their standard errors and which the logs pinned down."""

    values: dict[str, float]
    stderr: dict[str, float]
    pinned: dict[str, bool]
    rows: int  # rows whose counts were fitted
    rms_deg: float  # rms of the fitted counts' residuals
    observed: list[np.ndarray] = field(default_factory=list)  # per log: (n, 2), nan unfitted
    predicted: list[np.ndarray] = field(default_factory=list)  # per log: (n, 2)

    def robot_fields(self, robot: RobotSpec) -> dict[str, float]:
        """The RobotSpec fields the fit sets (the left wheel is the reference, gain 1)."""
        v = self.values
        out = {
            "motor_speed_per_volt_dps": round(v["motor_speed_per_volt_dps"], 2),
            "motor_gain_left": 1.0,
            "motor_gain_right": round(
                v["motor_speed_per_volt_right_dps"] / v["motor_speed_per_volt_dps"], 4
            ),
            "motor_time_constant_ms": round(v["motor_time_constant_ms"], 1),
            "brake_time_constant_ms": round(v["brake_time_constant_ms"], 1),
        }
        if self.pinned["motor_deadband_v"]:
            out["motor_deadband_v"] = round(v["motor_deadband_v"], 3)
        return out

    def drift_cm_per_m(
        self, power: int = 80, battery_v: float = 8.6, track_cm: float = 11.0
    ) -> float:
        """Sideways offset (cm, negative = right) after 1 m straight at ``power`` on a loaded
        battery of ``battery_v``: the two wheels' fitted speeds make a circle of curvature
        (v_r - v_l) / (mean v x track), and y = L^2 x curvature / 2."""
        v = self.values
        effective = power / 100 * battery_v - v["motor_deadband_v"]
        v_l = v["motor_speed_per_volt_dps"] * effective
        v_r = v["motor_speed_per_volt_right_dps"] * effective
        return 100.0**2 * ((v_r - v_l) / (0.5 * (v_l + v_r))) / (2 * track_cm)


def _lag(speed: float, target: float, tau: float, ms: float) -> tuple[float, float]:
    """(degrees turned, speed at the end) of the first-order lag run for ``ms`` ms."""
    decay = math.exp(-ms / tau)
    return (target * ms + (speed - target) * tau * (1.0 - decay)) * 0.001, target + (
        speed - target
    ) * decay


def replay_counts(log: RunLog, theta: np.ndarray, extra_deadband_right_v: float) -> np.ndarray:
    """(n, 2) the encoder increase of every row of ``log`` under the motor figures ``theta``.

    A step lasts its row's window (:attr:`RunLog.window_ms`); its command takes effect
    ``latency`` ms into it (the link's delay: the encoders are sampled at the step's start, the
    command follows), so the previous command runs until then."""
    k_l, k_r, tau_on, tau_brake, deadband, latency = (float(x) for x in theta)
    powers = log.wheel_powers()
    late = np.minimum(latency, log.window_ms).tolist()
    rest = np.maximum(log.window_ms - latency, 0.0).tolist()
    out = np.zeros((len(powers), 2))
    for side, k, dead in ((0, k_l, deadband), (1, k_r, deadband + extra_deadband_right_v)):
        p = powers[:, side]
        v_eff = np.maximum(np.abs(p) / 100.0 * log.battery_v - dead, 0.0)
        targets = (np.sign(p) * k * v_eff).tolist()
        taus = np.where(p != 0, tau_on, tau_brake).tolist()
        column = out[:, side]
        speed, target, tau = 0.0, 0.0, tau_brake
        for i in range(len(p)):
            turned = 0.0
            if late[i] > 0.0:
                turned, speed = _lag(speed, target, tau, late[i])
            target, tau = targets[i], taus[i]
            more, speed = _lag(speed, target, tau, rest[i])
            column[i] = turned + more
    return out


def _residuals(
    theta: np.ndarray, logs: list[RunLog], extra: float, fixed: dict[int, float]
) -> np.ndarray:
    full = _full(theta, fixed)
    parts = []
    for log in logs:
        pred = replay_counts(log, full, extra)
        parts.append((pred - log.enc)[log.fresh].ravel())
    return np.concatenate(parts)


def _full(theta: np.ndarray, fixed: dict[int, float]) -> np.ndarray:
    out, j = [], 0
    for i in range(len(MOTOR_PARAMETERS)):
        if i in fixed:
            out.append(fixed[i])
        else:
            out.append(theta[j])
            j += 1
    return np.array(out, dtype=float)


def _bounds(free: list[int], period_ms: float) -> tuple[list[float], list[float]]:
    lo = [FIELD_RANGES[_RANGE_OF.get(MOTOR_PARAMETERS[i], MOTOR_PARAMETERS[i])].low for i in free]
    hi = [FIELD_RANGES[_RANGE_OF.get(MOTOR_PARAMETERS[i], MOTOR_PARAMETERS[i])].high for i in free]
    if "command_latency_ms" in [MOTOR_PARAMETERS[i] for i in free]:  # within one step
        j = [MOTOR_PARAMETERS[i] for i in free].index("command_latency_ms")
        hi[j] = min(hi[j], period_ms)
    return lo, hi


def _start(logs: list[RunLog], robot: RobotSpec) -> np.ndarray:
    """A first guess: each wheel's median steady speed per effective volt, the robot's lags."""
    ks = []
    for side in (0, 1):
        ratios = []
        for log in logs:
            p = np.abs(log.wheel_powers()[:, side])
            same = np.r_[False, log.a[1:] == log.a[:-1]] & log.fresh & (p > 0)
            v_eff = p / 100.0 * log.battery_v - robot.motor_deadband_v
            ok = same & (v_eff > 0.2)
            speed = np.abs(log.enc[:, side]) * 1000.0 / log.window_ms
            ratios += list(speed[ok] / v_eff[ok])
        ks.append(float(np.median(ratios)) if ratios else robot.motor_speed_per_volt_dps)
    return np.array(
        [
            *ks,
            robot.motor_time_constant_ms,
            robot.brake_time_constant_ms,
            robot.motor_deadband_v,
            robot.command_latency_ms,
        ]
    )


def _solve(
    logs: list[RunLog], robot: RobotSpec, start: np.ndarray, fixed: dict[int, float]
) -> tuple[np.ndarray, dict[int, float], np.ndarray]:
    from scipy.optimize import least_squares

    free = [i for i in range(len(MOTOR_PARAMETERS)) if i not in fixed]
    lo, hi = _bounds(free, min(log.period_ms for log in logs))
    x0 = np.clip(start[free], np.array(lo) + 1e-6, np.array(hi) - 1e-6)
    extra = robot.motor_deadband_extra_right_v
    res = least_squares(
        _residuals, x0, bounds=(lo, hi), args=(logs, extra, fixed), x_scale="jac", method="trf"
    )
    dof = max(1, res.fun.size - len(free))
    sigma2 = float(res.fun @ res.fun) / dof
    try:
        cov = np.linalg.pinv(res.jac.T @ res.jac) * sigma2
        se = np.sqrt(np.maximum(np.diag(cov), 0.0))
    except np.linalg.LinAlgError:  # pragma: no cover - pinv does not raise on real input
        se = np.full(len(free), np.inf)
    return _full(res.x, fixed), dict(zip(free, se, strict=True)), res.fun


def fit_motors(logs: list[RunLog], robot: RobotSpec | None = None) -> MotorFit:
    """Fit the motor figures to the encoder counts of ``logs`` (module docstring)."""
    robot = robot or RobotSpec()
    fresh = sum(int(log.fresh.sum()) for log in logs)
    if fresh < MIN_FRESH:
        raise CalibrationError(
            f"only {fresh} steps with their encoder counts read (no bumper pressed at the "
            f"step's end); the motor fit needs {MIN_FRESH}: give a longer log"
        )
    start = _start(logs, robot)
    names = MOTOR_PARAMETERS
    dead, late = names.index("motor_deadband_v"), names.index("command_latency_ms")
    fixed = {late: robot.command_latency_ms}  # the counts fix latency + lag, not the split
    theta, se, resid = _solve(logs, robot, start, fixed)
    pinned = {n: _pinned(n, theta[i], se.get(i, math.inf)) for i, n in enumerate(names)}
    if not pinned["motor_deadband_v"]:
        kept = se.get(dead, math.inf)
        theta, se, resid = _solve(logs, robot, theta, {**fixed, dead: robot.motor_deadband_v})
        se[dead] = kept
        pinned = {n: _pinned(n, theta[i], se.get(i, math.inf)) for i, n in enumerate(names)}
        pinned["motor_deadband_v"] = False
    values = {n: float(theta[i]) for i, n in enumerate(names)}
    extra = robot.motor_deadband_extra_right_v
    observed = [np.where(log.fresh[:, None], log.enc, np.nan) for log in logs]
    predicted = [replay_counts(log, theta, extra) for log in logs]
    rms = float(np.sqrt(np.mean(resid**2)))
    stderr = {n: float(se.get(i, math.inf)) for i, n in enumerate(names)}
    return MotorFit(values, stderr, pinned, fresh, rms, observed, predicted)


def _pinned(name: str, value: float, se: float) -> bool:
    """1.96 standard errors within PIN_FRACTION of the value (or of 5 % of the allowed range,
    for a value near 0)."""
    r = FIELD_RANGES[_RANGE_OF.get(name, name)]
    scale = max(abs(value), 0.05 * (r.high - r.low))
    return bool(math.isfinite(se) and 1.96 * se <= PIN_FRACTION * scale)
