"""The physics world: a pymunk space built from an Arena, the robot's body, its wheels, the clock.

Top-down 2D in centimetres, kilograms and seconds (forces in kg cm/s^2 = 0.01 N). Each drive wheel
is held to the floor by its own friction limit: a kinematic *drive body* moves as the wheels would
carry the chassis if they did not slip, and a pivot joint at each wheel's contact point ties the
chassis to it with ``max_bias = 0`` and ``max_force = mu x the wheel's normal load``. Against a wall
the joints saturate, the chassis stays put, the wheels slip and the encoders keep counting — the
situation that made the paper add bumper penalties (4.3.1).

Time advances only through :meth:`World.advance`: fixed substeps (``substep_ms``) for pymunk, and the
wheel constraints updated at the coarser motor tick (``motor_tick_ms``), so that Python stays out of
the substep loop (docs/design.md, "Rules").
"""

from __future__ import annotations

import math

import numpy as np
import pymunk

from nxtsim.arena.model import Arena, Pose
from nxtsim.robot.spec import RobotSpec
from nxtsim.sim.devices import Battery, Motor, SensorTable, SoundField, Ultrasonic
from nxtsim.sim.devices.base import RngFor
from nxtsim.sim.sensing import ROBOT_GROUP, make_sensing
from nxtsim.sim.stepper import make_stepper, physics_path

__all__ = ["World", "ROBOT_GROUP"]

G_CM_S2 = 981.0  # gravity, cm/s^2
WALL_RADIUS_CM = 0.5  # collision radius of the enclosure's edges
_CAT_WALL = 0b01
_CAT_ROBOT = 0b10


class World:
    """A pymunk space with the arena's solids and one robot; owns simulated time.

    ``rng`` is the physics stream (motor and sonar noise); ``rng_for(purpose)`` gives any other
    device its own stream (:func:`nxtsim.sim.simulation.child_rng`). The sensors are in
    :attr:`sensors`, built from the robot's wiring (:class:`~nxtsim.sim.devices.SensorTable`).
    """

    def __init__(self, arena: Arena, spec: RobotSpec, rng: np.random.Generator, rng_for: RngFor):
        self.arena = arena
        self.spec = spec
        self.rng = rng
        self.time_ms = 0.0
        self._physics_ms = 0.0
        self._pending: list[tuple[float, Motor, int, str, float]] = []  # delayed motor commands
        self._tick_ms, self._substep_ms = float(spec.motor_tick_ms), float(spec.substep_ms)
        self._per_track = 1.0 / spec.track_cm
        self.space = space = pymunk.Space()
        space.iterations = 10
        space.collision_slop = 0.05  # cm
        self._deg_to_cm = spec.wheel_circumference_cm / 360.0
        self._substep_s = spec.substep_ms / 1000.0
        self._build_arena(arena)
        self._build_robot(spec)
        #: steps Chipmunk through the process's physics path (:mod:`nxtsim.sim.stepper`)
        self.stepper = make_stepper(space, self.body, self.drive)
        #: what the sensors read from the space (the bar's buttons, its contacts, the sonar's rays)
        self.sensing = make_sensing(physics_path(), space, self.body, self.bumper_shapes, spec,
                                    self._touch_impulse)  # fmt: skip
        self.motor_ticks = 0  #: motor ticks run so far
        self.left_motor = Motor(spec, spec.motor_gain_left)
        self.right_motor = Motor(spec, spec.motor_gain_right, spec.motor_deadband_extra_right_v)
        self.battery = Battery(spec)
        #: what a sound sensor hears: the arena's ambient level, tones, scripted events
        self.sound = SoundField(arena.ambient_sound_db)
        self.sensors = SensorTable(spec, self, rng_for)
        #: the ultrasonic sensor (the viewer shows its last reading), None without one
        self.sonar = self.sensors.first(Ultrasonic)
        self.place_robot(arena.start)

    # ------------------------------------------------------------------ construction
    def _build_arena(self, arena: Arena) -> None:
        static = self.space.static_body
        shapes = []
        enc = arena.enclosure
        for i in range(len(enc)):
            seg = pymunk.Segment(static, enc[i], enc[(i + 1) % len(enc)], WALL_RADIUS_CM)
            shapes.append(seg)
        for poly in arena.solid_polygons():
            shapes.append(pymunk.Poly(static, poly))
        for s in shapes:
            s.friction = 1.0  # pymunk multiplies the two shapes' coefficients: the robot's decides
            s.elasticity = 0.0
            s.filter = pymunk.ShapeFilter(categories=_CAT_WALL)
        self.space.add(*shapes)
        self.wall_shapes = shapes

    def _build_robot(self, spec: RobotSpec) -> None:
        cog_x = spec.caster_x_cm * (1.0 - spec.axle_load_fraction)  # weight split axle/caster
        length = spec.bumper_x_cm - spec.chassis_back_cm
        width = 2 * spec.chassis_half_width_cm
        moment = spec.mass_kg * (length**2 + width**2) / 12.0
        body = pymunk.Body(spec.mass_kg, moment)
        body.center_of_gravity = (cog_x, 0.0)
        hw = spec.chassis_half_width_cm
        chassis = pymunk.Poly(
            body,
            [
                (spec.chassis_back_cm, -hw),
                (spec.chassis_front_cm, -hw),
                (spec.chassis_front_cm, hw),
                (spec.chassis_back_cm, hw),
            ],
        )
        bx, bw = spec.bumper_x_cm, spec.bumper_half_width_cm
        wa = math.radians(spec.bumper_wing_angle_deg)
        wing_dx, wing_dy = spec.bumper_wing_cm * math.cos(wa), spec.bumper_wing_cm * math.sin(wa)
        self.bumper_points = [
            (bx - wing_dx, bw + wing_dy),
            (bx, bw),
            (bx, -bw),
            (bx - wing_dx, -bw - wing_dy),
        ]
        bar_r = 0.4
        bar = pymunk.Segment(body, (bx, bw), (bx, -bw), bar_r)
        wing_l = pymunk.Segment(body, (bx, bw), self.bumper_points[0], bar_r)
        wing_r = pymunk.Segment(body, (bx, -bw), self.bumper_points[3], bar_r)
        tails = []  # the short wings going straight back from the angled ends
        if spec.bumper_tail_cm > 0:
            for tip in (self.bumper_points[0], self.bumper_points[3]):
                end = (tip[0] - spec.bumper_tail_cm, tip[1])
                tails.append(pymunk.Segment(body, tip, end, bar_r))
        arm = pymunk.Poly(
            body, [(spec.chassis_front_cm, -2), (bx, -2), (bx, 2), (spec.chassis_front_cm, 2)]
        )
        self.bumper_shapes = (bar, wing_l, wing_r, *tails)
        # the plunger threshold as the impulse of one substep (kg cm/s); 1 N = 100 kg cm/s^2
        self._touch_impulse = spec.touch_force_n * 100.0 * self._substep_s
        self.robot_shapes = (chassis, arm, *self.bumper_shapes)
        robot_filter = pymunk.ShapeFilter(group=ROBOT_GROUP, categories=_CAT_ROBOT)
        for s in self.robot_shapes:
            s.friction = spec.wall_friction  # times the wall's 1.0: the bar-wall coefficient
            s.elasticity = 0.0
            s.filter = robot_filter
        drive = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
        self.body, self.drive = body, drive
        self.space.add(body, drive, *self.robot_shapes)
        self.wheel_joints: list[pymunk.PivotJoint] = []
        self._caster: pymunk.PivotJoint | None = None
        self._make_joints()

    def _make_joints(self) -> None:
        """(Re)create the friction joints: new joints carry no cached impulse from before."""
        spec, body, drive = self.spec, self.body, self.drive
        if self.wheel_joints:
            self.space.remove(*self.wheel_joints, self._caster)
        half = spec.track_cm / 2
        wheel_force = spec.wheel_mu * spec.mass_kg * spec.axle_load_fraction / 2 * G_CM_S2
        self.wheel_joints = []
        for y in (half, -half):
            j = pymunk.PivotJoint(drive, body, (0.0, y), (0.0, y))
            j.max_bias = 0.0  # friction only: no position correction
            j.max_force = wheel_force
            self.wheel_joints.append(j)
        caster = pymunk.PivotJoint(
            self.space.static_body, body, (0.0, 0.0), (spec.caster_x_cm, 0.0)
        )
        caster.max_bias = 0.0
        caster.max_force = (
            spec.caster_rolling_mu * spec.mass_kg * (1 - spec.axle_load_fraction) * G_CM_S2
        )
        self._caster = caster
        self.space.add(*self.wheel_joints, caster)

    # ------------------------------------------------------------------ robot pose
    def place_robot(self, pose: Pose) -> None:
        """Put the robot at ``pose`` (cm, degrees), at rest."""
        b = self.body
        b.angle = math.radians(pose.heading)  # first: turning moves the origin about the cog
        b.position = (pose.x, pose.y)
        b.velocity = (0.0, 0.0)
        b.angular_velocity = 0.0
        self.left_motor.speed_dps = self.right_motor.speed_dps = 0.0
        self._make_joints()
        self.space.reindex_shapes_for_body(b)
        self.stepper.tick(0.0, 0.0, 1, self._substep_s)  # at rest: settles contacts, moves nothing
        self.sensing.moved()

    def pose(self) -> tuple[float, float, float]:
        """(x cm, y cm, heading degrees in [0, 360)) of the axle centre."""
        x, y = self.body.position
        return (x, y, math.degrees(self.body.angle) % 360.0)

    # ------------------------------------------------------------------ sensing (delegated)
    def bumpers(self) -> tuple[int, int]:
        """(left, right) touch readings now (:meth:`.Sensing.bumpers`)."""
        return self.sensing.bumpers()

    def cast_rays(self, origin, angles, reach_cm: float) -> list[tuple[float, float]]:
        """The sonar's fan now (:meth:`.Sensing.cast_rays`)."""
        return self.sensing.cast_rays(origin, angles, reach_cm)

    def to_world(self, p: tuple[float, float]) -> tuple[float, float]:
        """A body-frame point (cm) in arena coordinates now."""
        return self.sensing.to_world(p)

    def penetration_cm(self) -> float:
        """How deep (cm) the robot's shapes sink into any solid now (0 if none)."""
        return self.sensing.penetration_cm(self.robot_shapes)

    # ------------------------------------------------------------------ time
    def command(self, motor: Motor, power: int, mode: str, noise: float = 1.0) -> None:
        """Give ``motor`` a new setting, ``command_latency_ms`` from now (at once when 0).

        The latency stands for the link between a controller on a computer and the brick (~30 ms
        per direction over Bluetooth): an NXC program on the brick, as in the paper, has none.
        """
        latency = self.spec.command_latency_ms
        if latency <= 0:
            motor.command(power, mode, noise)
        else:
            self._pending.append((self.time_ms + latency, motor, power, mode, noise))

    def advance(self, ms: float) -> None:
        """Run the world for ``ms`` milliseconds of simulated time.

        Delayed motor commands (:meth:`command`) take effect at their time; between them the
        settings are constant and :meth:`_run` does the work.
        """
        if ms <= 0:
            return
        end = self.time_ms + ms
        pending = self._pending
        while pending and pending[0][0] <= end + 1e-9:
            due, motor, power, mode, noise = pending.pop(0)
            if due > self.time_ms:
                self._run(due - self.time_ms)
            motor.command(power, mode, noise)
        if end > self.time_ms + 1e-9:
            self._run(end - self.time_ms)

    def _run(self, ms: float) -> None:
        """Run ``ms`` ms with the motors' settings fixed.

        The battery's voltage and each wheel's target speed and lag are worked out once. Each
        motor tick (to the next multiple of ``motor_tick_ms``, or to the end) runs each motor's
        exact first-order lag (:meth:`~nxtsim.sim.devices.Motor.run_through`); the mean wheel speeds
        over the tick drive the drive body through the physics substeps that end in the tick.
        """
        left, right, battery = self.left_motor, self.right_motor, self.battery
        current = battery.current_a((left, right))
        volts = battery.supply(current)
        (target_l, tau_l), (target_r, tau_r) = left.lag(volts), right.lag(volts)
        tick_ms, substep_ms = self._tick_ms, self._substep_ms
        t, end, physics_ms = self.time_ms, self.time_ms + ms, self._physics_ms
        durations, substeps = [], []  # each motor tick's ms, and the substeps that end in it
        while t < end - 1e-9:
            # to the next tick boundary; one closer than 1e-9 of a tick is taken as reached (a
            # float remainder there would give a tick too short to move the clock: no end)
            boundary = (math.floor(t / tick_ms + 1e-9) + 1) * tick_ms
            dt = min(boundary - t, end - t)
            t += dt
            n = int((t - physics_ms) / substep_ms + 1e-9)
            physics_ms += n * substep_ms
            durations.append(dt)
            substeps.append(n)
        self.time_ms, self._physics_ms = t, physics_ms
        means_l = left.run_through(durations, target_l, tau_l)
        means_r = right.run_through(durations, target_r, tau_r)
        cm_per_deg, per_track, tick, substep_s = (
            self._deg_to_cm,
            self._per_track,
            self.stepper.tick,
            self._substep_s,
        )
        for mean_l, mean_r, n in zip(means_l, means_r, substeps, strict=True):
            speed = 0.5 * (mean_l + mean_r) * cm_per_deg
            tick(speed, (mean_r - mean_l) * cm_per_deg * per_track, n, substep_s)
        self.motor_ticks += len(durations)
        self.sensing.moved()
        battery.drain(current, ms)
