"""What the robot's sensors read from pymunk: the bumper bar on its two buttons, the bar's
contacts, the sonar's rays.

:class:`Sensing` is owned by :class:`nxtsim.sim.world.World` and reads the space, the chassis and
the bar's shapes through pymunk's public API only (``Body.each_arbiter``, ``Arbiter``'s contact
points and impulse, ``Space.segment_query_first``), so that it cannot depend on Chipmunk's memory
layout. Everything here runs once per reading, never in the substep loop.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import pymunk

from nxtsim.robot.spec import RobotSpec

__all__ = ["Sensing", "CffiSensing", "make_sensing", "ROBOT_GROUP"]

ROBOT_GROUP = 1  # shape-filter group of the robot's own shapes (the sonar ignores them)


class Sensing:
    """The readings of one robot in one space.

    ``bar_shapes`` are the bumper bar's shapes on ``body``; ``touch_impulse`` is a button's click
    force as the impulse of one physics substep (kg cm/s). The world calls :meth:`moved` whenever
    time passes or the robot is placed, which ends the touch reading's cache.
    """

    def __init__(
        self,
        space: pymunk.Space,
        body: pymunk.Body,
        bar_shapes: Sequence[pymunk.Shape],
        spec: RobotSpec,
        touch_impulse: float,
    ):
        self.space, self.body, self.spec = space, body, spec
        self.bar_shapes = frozenset(bar_shapes)
        self.touch_impulse = touch_impulse
        self.button_half_spacing_cm = float(spec.bumper_overlap_cm)
        self._sonar_filter = pymunk.ShapeFilter(group=ROBOT_GROUP)
        self._touch: tuple[int, int] | None = None  # cached until the robot moves

    def moved(self) -> None:
        """Forget the cached touch reading: the robot moved or time passed."""
        self._touch = None

    def bumpers(self) -> tuple[int, int]:
        """(left, right) touch sensors: 1 where that button carries more than ``touch_force_n``.

        The bar is one rigid piece across the front, wider than the wheels, with angled ends,
        mounted on the buttons of two touch sensors at ``y = +-bumper_overlap_cm``. A button is a
        spring-loaded plunger: it moves only along the robot's axis and reads 1 once the force
        along that axis compresses it past its click point. The bar is a lever on the two
        buttons: a push ``F`` at ``y`` loads the left button with ``F (d + y) / 2d`` and the right
        one with ``F (d - y) / 2d`` (``d`` the half-spacing). So a push between the buttons shares
        the force and needs twice the click force to press both, and a push near one end presses
        that end's button with the force multiplied by the lever (2.5 at the beam's end) while
        the far button is pulled against its stop and reads 0. The buttons' few millimetres of
        travel are small against a step's motion: the bar is rigid here, the buttons quasi-static
        (docs/physics.md).
        """
        if self._touch is None:
            left, right = self.button_pushes()
            limit = self.touch_impulse
            self._touch = (int(left > limit), int(right > limit))
        return self._touch

    def button_pushes(self) -> tuple[float, float]:
        """The push (impulse of the last substep, kg cm/s) along the robot's axis on the left and
        right buttons; negative: the button is pulled against its stop (the lever of
        :meth:`bumpers`)."""
        body = self.body
        origin, angle = body.position, body.angle
        frame = (origin.x, origin.y, math.cos(angle), math.sin(angle))
        push = [0.0, 0.0]
        body.each_arbiter(self._add_push, frame, push)
        return push[0], push[1]

    def _add_push(self, arbiter: pymunk.Arbiter, frame: tuple, push: list[float]) -> None:
        """Add one arbiter's push on the bar to the two buttons."""
        shape_a, shape_b = arbiter.shapes
        if shape_a in self.bar_shapes:
            mine_is_a = True
        elif shape_b in self.bar_shapes:
            mine_is_a = False
        else:
            return
        points = arbiter.contact_point_set.points
        if not points:
            return
        impulse = arbiter.total_impulse
        along_axis = abs(impulse.x * frame[2] + impulse.y * frame[3]) / len(points)
        mine = [p.point_a if mine_is_a else p.point_b for p in points]
        self._lever(along_axis, frame, [(q.x, q.y) for q in mine], push)

    def _lever(self, along_axis: float, frame: tuple, points, push: list[float]) -> None:
        """Share ``along_axis`` (the push per contact point) between the two buttons by where
        each point (world x, y) is across the robot (the lever of :meth:`bumpers`)."""
        ox, oy, cos_a, sin_a = frame
        d = self.button_half_spacing_cm
        for px, py in points:
            y = (py - oy) * cos_a - (px - ox) * sin_a  # across the robot, body frame
            push[0] += along_axis * (d + y) / (2 * d)
            push[1] += along_axis * (d - y) / (2 * d)

    def bumper_contacts(self) -> list[tuple[float, float, float, float, float]]:
        """The bar's contacts now: (y on the bar cm, wall normal x, y, contact x, y), world frame.

        ``y`` is across the robot (left positive, body frame); the normal points from the wall
        into the robot. For the contact study (:mod:`nxtsim.analysis.contacts`).
        """
        found: list[tuple[float, float, float, float, float]] = []
        body = self.body

        def visit(arbiter: pymunk.Arbiter) -> None:
            shape_a, shape_b = arbiter.shapes
            mine = shape_a if shape_a.body is body else shape_b
            if mine not in self.bar_shapes:
                return
            n = arbiter.normal if mine is shape_b else -arbiter.normal
            for p in arbiter.contact_point_set.points:
                point = p.point_a if mine is shape_a else p.point_b
                found.append((body.world_to_local(point).y, n.x, n.y, point.x, point.y))

        body.each_arbiter(visit)
        return found

    def cast_rays(
        self, origin: tuple[float, float], angles: Sequence[float], reach_cm: float
    ) -> list[tuple[float, float]]:
        """The first solid each ray from ``origin`` (body frame, cm), ``angles`` (rad) off the
        robot's heading, meets within ``reach_cm``: (distance cm, cos of the incidence) for each
        ray that meets one, in the order of ``angles``. The robot's own shapes are transparent."""
        body, query, ray_filter = self.body, self.space.segment_query_first, self._sonar_filter
        start = body.local_to_world(origin)
        sx, sy = start.x, start.y
        heading = body.angle
        hits: list[tuple[float, float]] = []
        for angle in angles:
            ang = heading + angle
            dx, dy = math.cos(ang), math.sin(ang)
            hit = query(start, (sx + dx * reach_cm, sy + dy * reach_cm), 0.0, ray_filter)
            if hit is not None:
                hits.append((hit.alpha * reach_cm, -(hit.normal.x * dx + hit.normal.y * dy)))
        return hits

    def to_world(self, p: tuple[float, float]) -> tuple[float, float]:
        """A body-frame point (cm) in arena coordinates now."""
        q = self.body.local_to_world(p)
        return (q.x, q.y)

    def penetration_cm(self, robot_shapes: Sequence[pymunk.Shape]) -> float:
        """How deep (cm) ``robot_shapes`` sink into any wall or obstacle now (0 if none)."""
        deepest = 0.0
        for shape in robot_shapes:
            for hit in self.space.shape_query(shape):
                if hit.shape is None or hit.shape.body is self.body:
                    continue
                for p in hit.contact_point_set.points:
                    deepest = max(deepest, -p.distance)
        return deepest


class CffiSensing(Sensing):
    """:class:`Sensing` whose arbiters are read through Chipmunk's functions as pymunk's cffi
    module declares them (``cpArbiterGetShapes``, ``cpArbiterGetContactPointSet``,
    ``cpArbiterTotalImpulse``): the same numbers without building pymunk's Python objects per
    contact, about half the time of a reading in contact (:mod:`nxtsim.sim.stepper`'s self-test
    compares the two)."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        from pymunk._chipmunk import ffi, lib

        self._lib = lib
        self._bar_handles = {shape._shape for shape in self.bar_shapes}
        self._pair = (ffi.new("cpShape *[1]"), ffi.new("cpShape *[1]"))

    def _add_push(self, arbiter: pymunk.Arbiter, frame: tuple, push: list[float]) -> None:
        lib, (first, second) = self._lib, self._pair
        handle = arbiter._arbiter
        lib.cpArbiterGetShapes(handle, first, second)
        if first[0] in self._bar_handles:
            mine_is_a = True
        elif second[0] in self._bar_handles:
            mine_is_a = False
        else:
            return
        contacts = lib.cpArbiterGetContactPointSet(handle)
        count = contacts.count
        if not count:
            return
        impulse = lib.cpArbiterTotalImpulse(handle)
        along_axis = abs(impulse.x * frame[2] + impulse.y * frame[3]) / count
        points = contacts.points
        mine = [points[i].pointA if mine_is_a else points[i].pointB for i in range(count)]
        self._lever(along_axis, frame, [(q.x, q.y) for q in mine], push)


def make_sensing(path: str, *args) -> Sensing:
    """The sensing of a world on the physics ``path`` (:func:`~.stepper.physics_path`)."""
    return (CffiSensing if path == "cffi" else Sensing)(*args)
