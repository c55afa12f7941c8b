"""The NXT servo motor with its encoder (an actuator of the device table).

Every figure comes from :class:`nxtsim.robot.RobotSpec` (docs/physics.md). The model is plain
Python and knows nothing of pymunk: the world asks it for wheel speeds and hands it what the
physics measured.
"""

from __future__ import annotations

import math

from nxtsim.robot.spec import RobotSpec

__all__ = ["Motor", "MODE_ON", "MODE_BRAKE", "MODE_COAST"]

MODE_ON = "on"
MODE_BRAKE = "brake"  # NXC Off(): windings shorted, the wheel stops fast
MODE_COAST = "coast"  # NXC Coast()/Float(): no power, the wheel runs down slowly


class Motor:
    """An NXT servo motor driven open-loop (NXC ``OnFwd``/``OnRev``), with its encoder.

    Wheel speed follows a first-order lag, ``speed(t) = target + (s0 - target) exp(-t / tau)``
    (integrated exactly by :meth:`run_through` at the world's motor ticks), toward
    ``gain * k * (V_eff - V_deadband)`` where ``V_eff = |power| / 100 * V_battery``
    (docs/physics.md: ~700 deg/s loaded at power 100 on a full battery). The encoder counts the
    wheel's rotation in whole degrees, whatever the body does: a wheel slipping against a wall
    keeps counting (paper 4.3.1).
    """

    __slots__ = (
        "gain",
        "deadband_v",
        "k_dps_per_v",
        "tau_on_ms",
        "tau_brake_ms",
        "tau_coast_ms",
        "power",
        "mode",
        "noise_factor",
        "speed_dps",
        "angle_deg",
        "zero_deg",
        "idle_a",
        "full_a",
        "draw_a",
        "lag_tau_ms",
        "duty",
        "speed_per_v",
    )

    def __init__(self, spec: RobotSpec, gain: float, extra_deadband_v: float = 0.0):
        self.gain = gain
        self.deadband_v = spec.motor_deadband_v + extra_deadband_v
        self.k_dps_per_v = spec.motor_speed_per_volt_dps
        self.tau_on_ms = spec.motor_time_constant_ms
        self.tau_brake_ms = spec.brake_time_constant_ms
        self.tau_coast_ms = spec.coast_time_constant_ms
        self.power = 0  # -100..100 %
        self.mode = MODE_COAST  # a fresh brick's motors are unpowered
        self.noise_factor = 1.0
        self.speed_dps = 0.0  # wheel speed now, deg/s
        self.angle_deg = 0.0  # total wheel rotation, deg
        self.zero_deg = 0.0  # angle at the last reset of the rotation count
        self.idle_a = spec.motor_idle_current_a  # A, powered at any power
        self.full_a = spec.motor_current_a  # A more at power 100
        self._settle()

    def _settle(self) -> None:
        """Work out what the command fixes, once per command: the current it draws (A), the
        lag's time constant (ms), the duty (``|power| / 100``, 0 unpowered) and the speed per
        effective volt (deg/s per V); :meth:`lag` and :meth:`current_a` only read them."""
        powered = self.mode == MODE_ON and self.power != 0
        self.draw_a = self.idle_a + self.full_a * abs(self.power) * 0.01 if powered else 0.0
        mode = self.mode
        self.lag_tau_ms = (
            self.tau_coast_ms if mode == MODE_COAST
            else self.tau_brake_ms if mode == MODE_BRAKE else self.tau_on_ms
        )  # fmt: skip
        self.duty = abs(self.power) * 0.01 if powered else 0.0
        self.speed_per_v = self.gain * self.noise_factor * self.k_dps_per_v

    def command(self, power: int, mode: str, noise_factor: float = 1.0) -> None:
        """Set power (-100..100) and mode (on, brake, coast)."""
        self.power = power
        self.mode = mode
        self.noise_factor = noise_factor
        self._settle()

    def target_dps(self, battery_v: float) -> float:
        """Steady-state wheel speed (deg/s) for the current command at ``battery_v``."""
        return self.lag(battery_v)[0]

    def lag(self, battery_v: float) -> tuple[float, float]:
        """(target speed deg/s, time constant ms) of the first-order lag under the command."""
        if self.duty:  # powered: the speed follows the voltage past the deadband
            v_eff = self.duty * battery_v - self.deadband_v
            if v_eff > 0.0:
                s = self.speed_per_v * v_eff
                return (s if self.power > 0 else -s), self.lag_tau_ms
        return 0.0, self.lag_tau_ms

    def run_through(self, durations_ms: list[float], target_dps: float, tau_ms: float) -> list:
        """Run the lag toward ``target_dps`` with time constant ``tau_ms`` (what :meth:`lag`
        gave) through each of ``durations_ms`` in turn (a run's motor ticks): the exact solution
        of the first-order lag moves :attr:`speed_dps`, and the speed's mean over each interval
        moves :attr:`angle_deg`. Returns each interval's mean speed (deg/s)."""
        exp, speed, angle = math.exp, self.speed_dps, self.angle_deg
        means = []
        for dt_ms in durations_ms:
            decay = exp(-dt_ms / tau_ms)
            mean_dps = target_dps + (speed - target_dps) * tau_ms / dt_ms * (1.0 - decay)
            speed = target_dps + (speed - target_dps) * decay
            angle += mean_dps * dt_ms * 0.001
            means.append(mean_dps)
        self.speed_dps, self.angle_deg = speed, angle
        return means

    def rotation_count(self) -> int:
        """Whole degrees since the last reset (NXC ``MotorRotationCount``)."""
        return math.floor(self.angle_deg - self.zero_deg)

    def reset(self) -> None:
        """Zero the rotation count (NXC ``ResetRotationCount``)."""
        self.zero_deg = self.angle_deg

    def current_a(self) -> float:
        """Current drawn (A) under the present command."""
        return self.draw_a
