"""The Simulation API and ``SimBrick``, the Brick API on the physics world (docs/design.md, "Contracts").

>>> import nxtsim
>>> sim = nxtsim.Simulation(arena="A", seed=0)
>>> b = sim.brick
>>> b.on_fwd(nxtsim.OUT_BC, 80); b.wait(250)
>>> b.motor_rotation_count(nxtsim.OUT_B) > 0
True
"""

from __future__ import annotations

import math
import zlib
from pathlib import Path
from typing import Any

import numpy as np

from nxtsim.arena.model import Arena, Pose
from nxtsim.errors import PortError, RobotConfigError, RunError
from nxtsim.robot.ports import OUTPUT_PORTS, SENSOR_PORTS, output_name, sensor_name
from nxtsim.robot.spec import SENSOR_PORT_FIELDS, RobotSpec, check_field
from nxtsim.sim.devices import (
    MODE_BRAKE,
    MODE_COAST,
    MODE_ON,
    InputValues,
    Motor,
    Sensor,
    wiring_text,
)
from nxtsim.sim.fit import check_robot_fits
from nxtsim.sim.world import World

__all__ = ["Simulation", "SimBrick", "child_rng", "MAX_SEED"]

MAX_SEED = 2**32 - 1  # seeds are 32-bit: larger ones are refused, never wrapped
NOISE_BLOCK = 64  # motor-noise draws taken from the stream at once


def child_rng(seed: int, purpose: str) -> np.random.Generator:
    """An independent generator for one purpose ("physics", "learner", ...) derived from ``seed``.

    One seed drives everything (docs/design.md, "Rules"); each part draws from its own stream so that,
    say, reading the sonar more often does not change the exploration of the learner.
    """
    if (
        isinstance(seed, bool)
        or not isinstance(seed, (int, np.integer))
        or not 0 <= seed <= MAX_SEED
    ):
        raise RunError(f"seed {seed!r} is out of range: use an integer from 0 to 2**32 - 1")
    return np.random.default_rng([int(seed), zlib.crc32(purpose.encode())])


class SimBrick:
    """The Brick API (NXC-flavoured, integers in and out) on a simulated robot."""

    def __init__(self, sim: Simulation):
        self._sim = sim
        world = sim.world
        spec = sim.spec
        self._motors: dict[int, Motor] = {
            spec.left_motor: world.left_motor,
            spec.right_motor: world.right_motor,
        }
        self._spec = spec
        self._world = world
        self._noise_rng = child_rng(sim.seed, "motor-noise")
        # the ports whose motors are all attached, resolved once (the hot path of every command)
        self._attached = {
            code: [self._motors[p] for p in singles]
            for code, singles in OUTPUT_PORTS.items()
            if all(p in self._motors for p in singles)
        }
        self._noise: list[float] = []  # the motor-noise stream's next draws, last first
        #: brick time (ms) the sonar reads have taken so far: NXC's SensorUS costs
        #: ``sonar_read_ms`` of brick time each call; the Fig. 1 step charges a step's reads as
        #: program time (:func:`nxtsim.learning.step.program_time_ms`)
        self.read_time_ms = 0
        self._us_read_ms = spec.sonar_read_ms
        # each sensor's read by port and Brick method, resolved once (every step reads them)
        self._reads = {
            method: {port: d.read for port, d in world.sensors.by_port.items()
                     if d.READ_WITH == method}
            for method in ("sensor", "sensor_us")
        }  # fmt: skip

    # --------------------------------------------------------------- motors
    def _motors_of(self, port: int) -> list[Motor]:
        motors = self._attached.get(port) if isinstance(port, int) else None
        if motors is not None:
            return motors
        try:
            singles = OUTPUT_PORTS[port]
        except (KeyError, TypeError):
            raise PortError(
                f"output port {port!r} does not exist: use OUT_A, OUT_B, OUT_C, OUT_AB, "
                "OUT_AC, OUT_BC or OUT_ABC"
            ) from None
        motors = [self._motors[p] for p in singles if p in self._motors]
        if len(motors) != len(singles):
            missing = [output_name(p) for p in singles if p not in self._motors]
            raise PortError(
                f"nothing is attached to {', '.join(missing)}: this robot's motors are on "
                f"{output_name(self._spec.left_motor)} (left wheel) and "
                f"{output_name(self._spec.right_motor)} (right wheel)"
            )
        return motors

    def _power(self, port: int, power: int, sign: int) -> None:
        if not (type(power) is int and -100 <= power <= 100) and (  # the common case first
            not isinstance(power, (int, np.integer))
            or isinstance(power, bool)
            or not -100 <= power <= 100
        ):
            raise PortError(
                f"power for {output_name(port)} must be an integer in -100..100, got {power!r}"
            )
        sigma = self._spec.motor_noise
        command = self._world.command
        for m in self._motors_of(port):
            noise = 1.0 + sigma * self._next_noise() if sigma else 1.0
            command(m, sign * int(power), MODE_ON, noise)

    def _next_noise(self) -> float:
        """The motor-noise stream's next standard normal: drawn in blocks, the same numbers in
        the same order as one draw per command (numpy fills a block draw by draw)."""
        noise = self._noise
        if not noise:
            noise.extend(reversed(self._noise_rng.standard_normal(NOISE_BLOCK).tolist()))
        return noise.pop()

    def on_fwd(self, port: int, power: int) -> None:
        """Run the motor(s) on ``port`` forward at ``power`` % (NXC ``OnFwd``)."""
        self._power(port, power, 1)

    def on_rev(self, port: int, power: int) -> None:
        """Run the motor(s) on ``port`` backward at ``power`` % (NXC ``OnRev``)."""
        self._power(port, power, -1)

    def off(self, port: int) -> None:
        """Brake the motor(s) on ``port`` (NXC ``Off``)."""
        for m in self._motors_of(port):
            self._world.command(m, 0, MODE_BRAKE)

    def coast(self, port: int) -> None:
        """Let the motor(s) on ``port`` run freely (NXC ``Coast``/``Float``)."""
        for m in self._motors_of(port):
            self._world.command(m, 0, MODE_COAST)

    def motor_rotation_count(self, port: int) -> int:
        """Whole degrees since the last reset of the motor on a single port."""
        motors = self._motors_of(port)
        if len(motors) != 1:
            raise PortError(
                f"motor_rotation_count needs a single port (OUT_A, OUT_B or OUT_C), got {output_name(port)}"
            )
        return motors[0].rotation_count()

    def reset_rotation_count(self, port: int) -> None:
        """Zero the rotation count of the motor(s) on ``port``."""
        for m in self._motors_of(port):
            m.reset()

    # --------------------------------------------------------------- time
    def wait(self, ms: int) -> None:
        """Advance simulated time by ``ms`` milliseconds."""
        if not (type(ms) is int and ms >= 0) and (  # the common case first
            isinstance(ms, bool) or not isinstance(ms, (int, np.integer)) or ms < 0
        ):
            raise PortError(f"wait needs a whole number of milliseconds >= 0, got {ms!r}")
        self._world.advance(ms)

    def current_tick(self) -> int:
        """Milliseconds of simulated time since the start."""
        return int(self._world.time_ms)

    # --------------------------------------------------------------- sensors
    def sensor(self, port: int) -> int:
        """The sensor on ``port`` as NXC's ``Sensor()`` reads it: a touch sensor 1 pressed,
        0 released; a light sensor its light in percent (0..100)."""
        read = self._reads["sensor"].get(port) if type(port) is int else None
        return read() if read is not None else self._sensor_on(port, "sensor").read()

    def sensor_us(self, port: int) -> int:
        """The ultrasonic sensor: integer cm, ``US_NO_ECHO`` (255) when there is no echo. Each
        read adds ``sonar_read_ms`` to :attr:`read_time_ms` (the brick time SensorUS takes)."""
        read = self._reads["sensor_us"].get(port) if type(port) is int else None
        value = read() if read is not None else self._sensor_on(port, "sensor_us").read()
        self.read_time_ms += self._us_read_ms
        return value

    def _sensor_on(self, port: int, method: str) -> Sensor:
        device = self._world.sensors.get(port) if isinstance(port, int) else None
        if device is None:
            if port not in SENSOR_PORTS:
                raise PortError(f"sensor port {port!r} does not exist: use S1, S2, S3 or S4")
            raise PortError(
                f"nothing is attached to sensor port {sensor_name(port)}: this robot has "
                f"{wiring_text(self._spec)}"
            )
        if device.READ_WITH != method:
            raise PortError(
                f"{sensor_name(port)} has the {device.KIND} sensor, which {method}() does not "
                f"read: read it with {device.READ_WITH}({sensor_name(port)})"
            )
        return device

    def battery_level(self) -> int:
        """Battery voltage in mV, in ~14 mV steps."""
        return self._world.battery.level_mv()

    # --------------------------------------------------------------- the firmware's view
    def input_values(self, port: int, sensor_type: int, sensor_mode: int) -> InputValues:
        """The input module's fields (raw, normalized, scaled) of sensor port ``port`` (0..3)
        set to ``sensor_type``/``sensor_mode``, as the device there makes them: what the VM's
        GETIN and the emulator's GETINPUTVALUES read (an open input where nothing answers)."""
        return self._world.sensors.input_values(port, sensor_type, sensor_mode)

    def play_tone(self, frequency_hz: int, duration_ms: int) -> None:
        """The brick's speaker plays a tone (NXC ``PlayTone``): a sound sensor hears it."""
        self._world.sound.play_tone(self._world.time_ms, frequency_hz, duration_ms)

    def input_device_note(self, port: int, sensor_type: int) -> str | None:
        """None when the device on ``port`` answers ``sensor_type``; else why it does not."""
        return self._world.sensors.mismatch(port, sensor_type)


class Simulation:
    """A simulated NXT robot in an arena: ``sim.brick`` is its Brick, time moves by ``brick.wait``.

    Parameters
    ----------
    arena:
        A built-in arena name (``"A"``, ``"B"``, ``"C"``), the path of an arena file, or an Arena.
    seed:
        Drives every random part: motor and sensor noise here, exploration in the learners.
    robot:
        A :class:`RobotSpec`, a dict of overrides, a robot TOML file, or None for the default
        robot (with the arena file's ``[robot]`` overrides applied).
    """

    def __init__(
        self,
        arena: str | Path | Arena = "A",
        seed: int = 0,
        robot: RobotSpec | dict[str, Any] | str | Path | None = None,
    ):
        self.arena = arena if isinstance(arena, Arena) else Arena.load(arena)
        if isinstance(arena, Arena):
            arena.validate()  # one built in Python: the loader's checks before pymunk sees it
        self.seed = int(seed)
        if isinstance(robot, RobotSpec):
            spec = robot
        elif isinstance(robot, dict):
            base = dict(self.arena.robot)
            if "sensors" in robot:  # the robot's own sensor list replaces the arena's wiring
                for key in (*SENSOR_PORT_FIELDS, "light_sensor_port"):
                    base.pop(key, None)
            spec = RobotSpec.from_dict({**base, **robot})
        elif robot is not None:
            spec = RobotSpec.load(robot)
        else:
            spec = RobotSpec.from_dict(
                self.arena.robot, source=f"{self.arena.source or self.arena.name} [robot]"
            )
        check_robot_fits(
            spec, self.arena, source=str(robot) if isinstance(robot, (str, Path)) else "robot"
        )
        self.spec = spec
        self.world = World(
            self.arena,
            spec,
            child_rng(self.seed, "physics"),
            lambda purpose: child_rng(self.seed, purpose),
        )
        self.brick = SimBrick(self)

    def place_robot(self, x: float, y: float, heading: float = 90.0) -> None:
        """Put the robot's axle centre at (x, y) cm, facing ``heading`` degrees (0 = +x, CCW).

        A pose that is not finite, or that would put the robot (partly) outside the enclosure or
        into an obstacle or wall, is refused (RobotConfigError) before the physics sees it: pymunk
        would otherwise push the robot out of the solid, somewhere else than asked.
        """
        values = {"x": x, "y": y, "heading": heading}
        for name, v in values.items():
            if (
                isinstance(v, bool)
                or not isinstance(v, (int, float, np.integer, np.floating))
                or not math.isfinite(v)
            ):
                raise RobotConfigError(f"place_robot: {name} must be a finite number, got {v!r}")
        pose = Pose(float(x), float(y), float(heading))
        check_robot_fits(self.spec, self.arena, source="place_robot", pose=pose)
        self.world.place_robot(pose)

    def robot_pose(self) -> tuple[float, float, float]:
        """(x_cm, y_cm, heading_deg) of the axle centre — simulator only."""
        return self.world.pose()

    def schedule_sound(self, at_s: float, kind: str) -> None:
        """A scripted sound event (``"clap"``, ``"shout"``, ...: :data:`~nxtsim.sim.devices.sound.SOUND_EVENTS`)
        ``at_s`` seconds of brick time after the start; a sound sensor hears it."""
        from nxtsim.sim.devices.sound import SOUND_EVENTS

        if kind not in SOUND_EVENTS:
            raise RunError(
                f"sound event {kind!r} is not known: use one of {', '.join(SOUND_EVENTS)}"
            )
        self.world.sound.schedule(at_s, kind)

    def set_battery(self, volts: float) -> None:
        """Fit batteries of ``volts`` open-circuit voltage (9.4 fresh, ~7 low)."""
        check_field("battery_v", volts, source="battery")
        self.world.battery.set_voltage(volts)

    @property
    def time_ms(self) -> float:
        """Simulated time since the start (ms)."""
        return self.world.time_ms
