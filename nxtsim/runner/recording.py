"""The Brick the controller is given during a run: every call forwarded, the last readings kept.

The log shows what the controller saw; on a real brick this costs no extra command.
:func:`log_tail` gives the columns of ``steps.csv`` after the step's own (encoders, sensors,
battery, pose): from the Simulation itself when there is one, otherwise from the readings the
controller made, with the wheels of the configured wiring (``RobotSpec.left_motor`` and
``right_motor``).
"""

from __future__ import annotations

from collections.abc import Callable

__all__ = ["RecordingBrick", "log_tail", "tail_writer"]

#: what the run reads back from the brick after each step
_KEPT = frozenset({"inner", "sensors", "counts", "battery", "_sealed"})


class RecordingBrick:
    """Forwards every Brick call and remembers the last values the controller read.

    The calls that return nothing to remember go straight to the brick's own methods.
    """

    def __init__(self, brick):
        self.inner = brick
        self.sensors: list = [None, None, None, None]
        self.counts: dict[int, int] = {}
        self.battery: int | None = None
        self.on_fwd = brick.on_fwd
        self.on_rev = brick.on_rev
        self.off = brick.off
        self.coast = brick.coast
        self.wait = brick.wait
        self.reset_rotation_count = brick.reset_rotation_count
        self.current_tick = brick.current_tick
        self._sealed = True

    def __setattr__(self, name, value):
        """The brick's methods and the readings it keeps cannot be replaced by a controller (``brick.wait
        = None`` would break the run's own wait); a controller keeps its values on ``self``."""
        sealed = self.__dict__.get("_sealed", False)
        if sealed and (name in _KEPT or callable(getattr(self, name, None))):
            raise AttributeError(
                f"brick.{name} belongs to the brick and cannot be replaced: a controller calls the "
                "brick's methods and keeps its own values on self"
            )
        object.__setattr__(self, name, value)

    def motor_rotation_count(self, port):
        v = self.inner.motor_rotation_count(port)
        self.counts[port] = v
        return v

    def sensor(self, port):
        v = self.inner.sensor(port)
        if 0 <= port < 4:
            self.sensors[port] = v
        return v

    def sensor_us(self, port):
        v = self.inner.sensor_us(port)
        if 0 <= port < 4:
            self.sensors[port] = v
        return v

    def battery_level(self):
        v = self.inner.battery_level()
        object.__setattr__(self, "battery", v)
        return v

    def __getattr__(self, name):  # anything else a special brick offers
        return getattr(self.inner, name)


def _text(v) -> str:
    return "" if v is None else str(v)


def tail_writer(brick: RecordingBrick, sim, spec) -> Callable[[], str]:
    """:func:`log_tail` of ``brick``, ``sim`` and ``spec`` as a function of no arguments, with
    what does not change during a run (the motors, the bumper ports, the world) looked up once:
    the run loop calls it every step."""
    if sim is None:
        return lambda: log_tail(brick, None, spec)
    spec, world = sim.spec, sim.world
    left_motor, right_motor = world.left_motor, world.right_motor  # spec's left and right wheels
    left_port, right_port = spec.left_bumper, spec.right_bumper
    bumpers, battery, pose = world.bumpers, world.battery, world.pose

    def tail() -> str:
        sensors = list(brick.sensors)
        sensors[left_port], sensors[right_port] = bumpers()
        x, y, h = pose()
        s1, s2, s3, s4 = sensors
        return (
            f"{left_motor.rotation_count()},{right_motor.rotation_count()},"
            f"{'' if s1 is None else str(s1)},{'' if s2 is None else str(s2)},"
            f"{'' if s3 is None else str(s3)},{'' if s4 is None else str(s4)},"
            f"{battery.level_mv()},{x:.2f},{y:.2f},{h:.2f}"
        )

    return tail


def log_tail(brick: RecordingBrick, sim, spec) -> str:
    """The steps.csv columns enc_left..heading_deg of the step just done, as CSV text.

    ``sim`` is the Simulation (None on a real brick); ``spec`` the RobotSpec of the wiring."""
    if sim is not None:
        return tail_writer(brick, sim, spec)()
    sensors = brick.sensors
    return (
        f"{_text(brick.counts.get(spec.left_motor))},{_text(brick.counts.get(spec.right_motor))},"
        f"{_text(sensors[0])},{_text(sensors[1])},{_text(sensors[2])},{_text(sensors[3])},"
        f"{_text(brick.battery)},,,"
    )
