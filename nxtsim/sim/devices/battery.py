"""The brick's six AA cells: open-circuit voltage falling with the charge used, sag under load.

Every figure comes from :class:`nxtsim.robot.RobotSpec` (docs/physics.md). The world puts the
motors' current on the battery before it runs (:meth:`Battery.supply`) and drains the charge
after (:meth:`Battery.drain`).
"""

from __future__ import annotations

from collections.abc import Iterable

from nxtsim.robot.spec import RobotSpec
from nxtsim.sim.devices.motor import Motor

__all__ = ["Battery"]


class Battery:
    """Six AA cells: open-circuit voltage falling linearly with the charge used, sag under load."""

    __slots__ = ("spec", "open_v", "used_mah", "load_a")

    def __init__(self, spec: RobotSpec):
        self.spec = spec
        self.open_v = spec.battery_v
        self.used_mah = 0.0
        self.load_a = spec.brick_current_a

    def set_voltage(self, volts: float) -> None:
        """Put in batteries of ``volts`` open-circuit voltage (e.g. 7.0 for a low battery)."""
        self.open_v = float(volts)
        self.used_mah = 0.0

    def current_a(self, motors: Iterable[Motor]) -> float:
        """The current (A) the brick and ``motors`` draw under their present commands."""
        total = self.spec.brick_current_a
        for m in motors:
            total += m.draw_a  # Motor.current_a, without the call
        return total

    def supply(self, current_a: float) -> float:
        """Load the battery with ``current_a``; its terminal voltage (V) under that load."""
        self.load_a = current_a
        return self.voltage

    @property
    def voltage(self) -> float:
        """Terminal voltage under the present load (V)."""
        s = self.spec
        drop = (s.battery_v - s.battery_empty_v) * self.used_mah / s.battery_capacity_mah
        return max(0.0, self.open_v - drop - self.load_a * s.battery_internal_ohm)

    def drain(self, current_a: float, dt_ms: float) -> None:
        """Draw ``current_a`` for ``dt_ms``."""
        self.load_a = current_a
        self.used_mah += current_a * dt_ms / 3600.0

    def level_mv(self) -> int:
        """What ``BatteryLevel()`` reports: mV in steps of ~14 mV."""
        step = self.spec.battery_step_mv
        return int(round(self.voltage * 1000.0 / step) * step)
