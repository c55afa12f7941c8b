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
from itertools import repeat

import numpy as np
import pymunk

try:  # pymunk's C layer: Space.step's Python wrapper costs as much as the C step itself
    from pymunk._chipmunk import ffi as _ffi
    from pymunk._chipmunk import lib as _cp
except ImportError:  # pragma: no cover - a pymunk without the cffi module layout
    _ffi = _cp = None

from nxtsim.arena.model import Arena, Pose
from nxtsim.robot.spec import RobotSpec
from nxtsim.sim.chipmunk_state import address, body_words, layout_ok
from nxtsim.sim.devices import Battery, Motor, SensorTable, Ultrasonic
from nxtsim.sim.devices.base import RngFor
from nxtsim.sim.freespace import Clearance, outline_samples
from nxtsim.sim.sensing import FAN_ABI_OK, WorldSensing
from nxtsim.sim.ticks import TickRunner, motor_plan

__all__ = ["World", "ROBOT_GROUP"]

G_CM_S2 = 981.0  # gravity, cm/s^2
WALL_RADIUS_CM = 0.5  # collision radius of the enclosure's edges
ROBOT_GROUP = 1  # shape-filter group of the robot's own shapes (the sonar ignores them)
_CAT_WALL = 0b01
_CAT_ROBOT = 0b10


class World(WorldSensing):
    """A pymunk space with the arena's solids and one robot; owns simulated time.

    ``rng`` is the physics stream (motor and sonar noise); ``rng_for(purpose)`` gives any other
    device its own stream (:func:`nxtsim.sim.simulation.child_rng`). The sensors are in
    :attr:`sensors`, built from the robot's wiring (:class:`~nxtsim.sim.devices.SensorTable`).
    """

    def __init__(
        self, arena: Arena, spec: RobotSpec, rng: np.random.Generator, rng_for: RngFor
    ):
        self.arena = arena
        self.spec = spec
        self.rng = rng
        self.time_ms = 0.0
        self._physics_ms = 0.0
        self._pending: list[tuple[float, Motor, int, str, float]] = []  # delayed motor commands
        self._plan = np.empty((16, 3))  # a run's motor ticks: speed cm/s, spin rad/s, substeps
        self._tick_ms, self._substep_ms = float(spec.motor_tick_ms), float(spec.substep_ms)
        self._per_track = 1.0 / spec.track_cm
        self.space = space = pymunk.Space()
        space.iterations = 10
        space.collision_slop = 0.05  # cm
        self._deg_to_cm = spec.wheel_circumference_cm / 360.0
        self._substep_s = spec.substep_ms / 1000.0
        self._build_arena(arena)
        self._build_robot(spec)
        #: run the motor ticks in one compiled loop (:mod:`.ticks`), the ones in which nothing can
        #: be touched through the replica of Chipmunk's step (:mod:`.freesolver`); False steps
        #: Chipmunk through every tick from Python (the reference the fast path is tested against)
        self.fast_path = True
        #: with :attr:`fast_path`, False steps Chipmunk through every tick from the compiled loop
        self.free_space = True
        self.clearance = Clearance.of(arena, WALL_RADIUS_CM)
        self._solver: TickRunner | None = None
        if _cp is not None and layout_ok():
            self._solver = TickRunner(
                self.space, self.body, self.drive, outline_samples(self.robot_shapes),
                self.body.center_of_gravity, self.clearance,
            )  # fmt: skip
            self._solver.bind_joints(self.wheel_joints, self._caster)
            self._fixed = np.array([self._tick_ms, self._substep_ms, self._deg_to_cm,
                                    self._per_track, self._substep_s])  # fmt: skip
            self._out = np.zeros(9)  # what a run gives back (:func:`~.ticks.run_motors`)
            self._solver.bind_motors(self._fixed, self._plan, self._out)  # compiled now
        # compiled (or loaded) now, not in the first step: an emulated brick's clock runs on
        motor_plan(0.0, 0.0, self._tick_ms, self._substep_ms, 0.0, (0.0,) * 4, (0.0,) * 4,
                   self._deg_to_cm, self._per_track, self._plan)  # fmt: skip
        self._c_bar = None  # (body address, its words, the bar's shape addresses) when readable
        if self._solver is not None:
            self._c_bar = (
                address(self._c_body), body_words(self._c_body),
                np.array([address(s._shape) for s in self.bumper_shapes], dtype=np.int64),
            )  # fmt: skip
        self._fan = None  # cast_rays' compiled fan, when Chipmunk's structs are readable
        if self._solver is not None and FAN_ABI_OK:
            self.bind_ray_fan(self._c_bar[1])
        self._free = False  # the last tick ran in free space: no contacts now
        #: motor ticks run so far, and those of them run free (the rest were stepped by Chipmunk)
        self.motor_ticks = self.free_ticks = 0
        self.left_motor = Motor(spec, spec.motor_gain_left)
        self.right_motor = Motor(spec, spec.motor_gain_right, spec.motor_deadband_extra_right_v)
        self.battery = Battery(spec)
        self._sonar_filter = pymunk.ShapeFilter(group=ROBOT_GROUP)
        self._touch_cache_ms = -1.0
        self._touch = (0, 0)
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
        self._bumper_set = set(self.bumper_shapes)
        self._push = np.zeros(2)  # the push on the two buttons (WorldSensing.bumpers)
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
        if _cp is not None:
            self._c_space, self._c_body, self._c_drive = self.space._space, body._body, drive._body
            self._c_bumpers = {shape._shape for shape in self.bumper_shapes}
            self._c_pair = (_ffi.new("cpShape *[1]"), _ffi.new("cpShape *[1]"))
            self._c_ray_info = _ffi.new("cpSegmentQueryInfo *")
            sonar_filter = _ffi.new("cpShapeFilter *", pymunk.ShapeFilter(group=ROBOT_GROUP))
            self._c_sonar_filter = sonar_filter[0]  # converted once, not per ray
            self._c_sonar_keep = sonar_filter  # owns the struct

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
        if getattr(self, "_solver", None) is not None:
            self._solver.bind_joints(self.wheel_joints, caster)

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
        self._sync_drive(0.0, 0.0)
        self.space.reindex_shapes_for_body(b)
        self.space.step(self._substep_s)  # at rest: settles contacts, moves nothing
        self._touch_cache_ms = -1.0
        self._free = False

    def pose(self) -> tuple[float, float, float]:
        """(x cm, y cm, heading degrees in [0, 360)) of the axle centre."""
        if _cp is not None:  # what pymunk's getters return, without their Python wrappers
            cb = self._c_body
            pos = _cp.cpBodyGetPosition(cb)
            return (pos.x, pos.y, math.degrees(_cp.cpBodyGetAngle(cb)) % 360.0)
        x, y = self.body.position  # pragma: no cover - a pymunk without the cffi layout
        return (x, y, math.degrees(self.body.angle) % 360.0)

    # ------------------------------------------------------------------ time
    def _sync_drive(self, v_left: float, v_right: float) -> None:
        """Lay the drive body on the chassis and give it the motion the wheels ask for."""
        v = 0.5 * (v_left + v_right)
        omega = (v_right - v_left) / self.spec.track_cm
        if _cp is not None:
            cb, cd = self._c_body, self._c_drive
            pos = _cp.cpBodyGetPosition(cb)
            angle = _cp.cpBodyGetAngle(cb)
            _cp.cpBodySetPosition(cd, (pos.x, pos.y))
            _cp.cpBodySetAngle(cd, angle)
            _cp.cpBodySetVelocity(cd, (v * math.cos(angle), v * math.sin(angle)))
            _cp.cpBodySetAngularVelocity(cd, omega)
            return
        body, drive = self.body, self.drive
        angle = body.angle
        drive.position = body.position
        drive.angle = angle
        drive.velocity = (v * math.cos(angle), v * math.sin(angle))
        drive.angular_velocity = omega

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

        The battery voltage, the wheels' target speeds and lags are worked out once; each motor
        tick then runs the exact first-order lag (see :class:`~nxtsim.sim.devices.Motor`), which
        gives the tick's mean wheel speeds (:func:`~.ticks.motor_plan`), and :meth:`_move` moves
        the chassis through the ticks; on the fast path both in one compiled call
        (:attr:`~.ticks.TickRunner.drive`).
        """
        left, right, battery = self.left_motor, self.right_motor, self.battery
        current = battery.current_a((left, right))
        volts = battery.supply(current)
        plan = self._plan
        if len(plan) < ms / self._tick_ms + 3:  # the most ticks ms can hold
            plan = self._plan = np.empty((int(ms / self._tick_ms) + 3, 3))
        (tgt_l, tau_l), (tgt_r, tau_r) = left.lag(volts), right.lag(volts)
        if self.fast_path and self._solver is not None:
            out = self._out
            self._solver.drive(plan, out, self.time_ms, self.time_ms + ms, self._physics_ms,
                               tgt_l, tau_l, left.speed_dps, left.angle_deg, tgt_r, tau_r,
                               right.speed_dps, right.angle_deg, self.free_space, self._free)  # fmt: skip
            count, self.time_ms, self._physics_ms, sl, sr, ang_l, ang_r, free, last = out.tolist()
            self.motor_ticks += int(count)
            self.free_ticks += int(free)
            self._free = last > 0.0
        else:
            count, self.time_ms, self._physics_ms, sl, sr, ang_l, ang_r = motor_plan(
                self.time_ms, self.time_ms + ms, self._tick_ms, self._substep_ms, self._physics_ms,
                (float(tgt_l), float(tau_l), left.speed_dps, left.angle_deg),
                (float(tgt_r), float(tau_r), right.speed_dps, right.angle_deg), self._deg_to_cm,
                self._per_track, plan,
            )  # numba compiles one version for these types: floats, whatever the spec holds
            self._move(plan[:count])
        left.speed_dps, right.speed_dps = sl, sr
        left.angle_deg, right.angle_deg = ang_l, ang_r
        battery.drain(current, ms)

    def _move(self, plan: np.ndarray) -> None:
        """Move the chassis through motor ticks: row ``i`` of ``plan`` drives the drive body at a
        speed (cm/s) and spin (rad/s) for a number of substeps.

        Each tick lays the drive body on the chassis and steps Chipmunk from here
        (:meth:`_chipmunk_tick`): the reference of the fast path, which runs them all in one
        compiled loop (:class:`~.ticks.TickRunner`), the ticks in which no robot shape comes
        near a solid through the replica of Chipmunk's step (the same numbers to the bit), the
        others through Chipmunk.
        """
        sub_s = self._substep_s
        self.motor_ticks += len(plan)
        for v, omega, n in plan.tolist():
            self._chipmunk_tick(v, omega, int(n), sub_s)
        self._free = False

    def _chipmunk_tick(self, v: float, omega: float, n: int, sub_s: float) -> None:
        """Lay the drive body on the chassis with motion (``v`` cm/s, ``omega`` rad/s) and step
        Chipmunk ``n`` substeps."""
        if _cp is None:  # pragma: no cover - a pymunk without the cffi layout
            half = 0.5 * omega * self.spec.track_cm
            self._sync_drive(v - half, v + half)
            for _ in range(n):
                self.space.step(sub_s)
            return
        c_body, c_drive, c_space = self._c_body, self._c_drive, self._c_space
        pos = _cp.cpBodyGetPosition(c_body)
        angle = _cp.cpBodyGetAngle(c_body)
        _cp.cpBodySetPosition(c_drive, (pos.x, pos.y))
        _cp.cpBodySetAngle(c_drive, angle)
        _cp.cpBodySetVelocity(c_drive, (v * math.cos(angle), v * math.sin(angle)))
        _cp.cpBodySetAngularVelocity(c_drive, omega)
        step = _cp.cpSpaceStep
        for _ in repeat(None, n):
            step(c_space, sub_s)  # no post-step callbacks are ever registered here
