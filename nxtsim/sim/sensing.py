"""What the world's sensors read from pymunk: the bumper bar on its two buttons, the bar's
contacts, the sonar's rays (a mixin of :class:`nxtsim.sim.world.World`, whose state it reads).

Everything here runs once per reading, never in the substep loop, and through Chipmunk's own C
calls where pymunk's Python wrappers would build objects per contact or per ray.
"""

from __future__ import annotations

import math
import platform

import numpy as np
import pymunk
from llvmlite import ir
from numba import njit, types
from numba.extending import intrinsic

try:  # pymunk's C layer (see nxtsim.sim.world)
    from pymunk._chipmunk import ffi as _ffi
    from pymunk._chipmunk import lib as _cp
except ImportError:  # pragma: no cover - a pymunk without the cffi module layout
    _ffi = _cp = None

from nxtsim.sim.chipmunk_state import (
    ARB_BODY_A,
    ARB_BODY_B,
    ARB_CACHED,
    ARB_CONTACTS,
    ARB_COUNT,
    ARB_NEXT_A,
    ARB_NEXT_B,
    ARB_NORMAL,
    ARB_SHAPE_A,
    ARB_SHAPE_B,
    ARB_STATE,
    B_A,
    B_ARBITERS,
    B_P,
    B_TRANSFORM,
    C_JN,
    C_JT,
    C_R1,
    C_R2,
    CONTACT_BYTES,
    load_f64,
    load_i32,
    load_i64,
)

__all__ = ["WorldSensing", "bar_pushes", "ray_fan"]

#: ``cpSegmentQueryInfo``'s words (float64): shape pointer, point x, y, normal x, y, alpha
_INFO_NORMAL, _INFO_ALPHA = 3, 5
#: :func:`ray_fan` passes Chipmunk's structs by value as the x86-64 System V ABI does
FAN_ABI_OK = platform.machine() in ("x86_64", "AMD64") and platform.system() != "Windows"


@intrinsic
def _segment_query_first(typingctx, function, space, start, end, group, masks, info):
    """``cpSpaceSegmentQueryFirst(space, start, end, 0.0, filter, info)`` through its address
    ``function``; ``start``, ``end``: (x, y) float tuples; the filter as its two words (the
    group, then categories and mask as one int64); ``info`` the address of the result. Returns
    the shape met (0 for none)."""

    def codegen(context, builder, signature, args):
        fn, sp, a, b, grp, msk, out = args
        byte_ptr, f64, i64 = ir.IntType(8).as_pointer(), ir.DoubleType(), ir.IntType(64)
        # struct {double, double} goes in two SSE registers, struct {i64, i32, i32} in two
        # integer registers: the lowering a C compiler gives the call on x86-64 System V
        fnty = ir.FunctionType(byte_ptr, [byte_ptr, f64, f64, f64, f64, f64, i64, i64, byte_ptr])
        call = builder.call(builder.inttoptr(fn, fnty.as_pointer()), [
            builder.inttoptr(sp, byte_ptr),
            builder.extract_value(a, 0), builder.extract_value(a, 1),
            builder.extract_value(b, 0), builder.extract_value(b, 1), ir.Constant(f64, 0.0),
            grp, msk, builder.inttoptr(out, byte_ptr),
        ])  # fmt: skip
        return builder.ptrtoint(call, i64)

    sig = types.intp(types.intp, types.intp, start, end, types.int64, types.int64, types.intp)
    return sig, codegen


@njit(cache=True)
def ray_fan(query, space, words, origin, angles, reach, ray_filter, info, out):
    """The sonar's fan (:meth:`WorldSensing.cast_rays`) in one compiled loop: ``query`` and
    ``space`` the addresses of ``cpSpaceSegmentQueryFirst`` and the space, ``words`` the
    chassis' ``cpBody`` words, ``ray_filter`` the filter's two words, ``info`` a buffer of one
    ``cpSegmentQueryInfo``. Row ``k`` of ``out`` gets the ``k``-th hit's (distance cm, cos of
    the incidence); returns the number of hits. The operations of ``cpBodyLocalToWorld`` and
    of the Python loop, in their order."""
    t = words[B_TRANSFORM:]
    x, y = origin[0], origin[1]
    sx, sy = (t[0] * x + t[2] * y) + t[4], (t[1] * x + t[3] * y) + t[5]
    heading = words[B_A]
    info_at = info.ctypes.data
    count = 0
    for angle in angles:
        ang = heading + angle
        dx, dy = math.cos(ang), math.sin(ang)
        end = (sx + dx * reach, sy + dy * reach)
        if _segment_query_first(query, space, (sx, sy), end, ray_filter[0], ray_filter[1],
                                info_at) != 0:  # fmt: skip
            out[count, 0] = info[_INFO_ALPHA] * reach
            out[count, 1] = -(info[_INFO_NORMAL] * dx + info[_INFO_NORMAL + 1] * dy)
            count += 1
    return count


@njit(cache=True)
def bar_pushes(body, words, bumpers, half_spacing, out):
    """The push on the two buttons (:meth:`WorldSensing.bumpers`) from Chipmunk's arbiters.

    ``body``: the chassis' ``cpBody`` address and ``words`` its words; ``bumpers``: the bar's
    ``cpShape`` addresses. Walks the body's arbiter list as ``cpBodyEachArbiter`` does (each seen
    from the chassis' side), with each arbiter's contact count, total impulse and contact points
    as ``cpArbiterGetCount``, ``cpArbiterTotalImpulse`` and ``cpArbiterGetContactPointSet``
    compute them, and the lever in the operations of :meth:`WorldSensing._visit_arbiter`.
    """
    t = words[B_TRANSFORM:]
    ox, oy = (t[0] * 0.0 + t[2] * 0.0) + t[4], (t[1] * 0.0 + t[3] * 0.0) + t[5]
    cos_a, sin_a = math.cos(words[B_A]), math.sin(words[B_A])
    d = half_spacing
    left = right = 0.0
    arb = load_i64(body + B_ARBITERS)
    while arb != 0:
        body_a, body_b = load_i64(arb + ARB_BODY_A), load_i64(arb + ARB_BODY_B)
        following = load_i64(arb + (ARB_NEXT_A if body_a == body else ARB_NEXT_B))
        swapped = body == body_b
        mine = load_i64(arb + (ARB_SHAPE_B if swapped else ARB_SHAPE_A))
        count = load_i32(arb + ARB_COUNT) if load_i32(arb + ARB_STATE) < ARB_CACHED else 0
        if count and (bumpers == mine).any():
            contacts = load_i64(arb + ARB_CONTACTS)
            nx, ny = load_f64(arb + ARB_NORMAL), load_f64(arb + ARB_NORMAL + 8)
            sx = sy = 0.0
            for i in range(count):
                c = contacts + i * CONTACT_BYTES
                jn, jt = load_f64(c + C_JN), load_f64(c + C_JT)
                sx, sy = sx + (nx * jn - ny * jt), sy + (nx * jt + ny * jn)
            ix, iy = (sx, sy) if swapped else (-sx, -sy)
            along_axis = abs(ix * cos_a + iy * sin_a) / count
            for i in range(count):
                c = contacts + i * CONTACT_BYTES
                if swapped:  # point A is body b's
                    px = load_f64(body_b + B_P * 8) + load_f64(c + C_R2)
                    py = load_f64(body_b + B_P * 8 + 8) + load_f64(c + C_R2 + 8)
                else:
                    px = load_f64(body_a + B_P * 8) + load_f64(c + C_R1)
                    py = load_f64(body_a + B_P * 8 + 8) + load_f64(c + C_R1 + 8)
                y = (py - oy) * cos_a - (px - ox) * sin_a
                left += along_axis * (d + y) / (2 * d)
                right += along_axis * (d - y) / (2 * d)
        arb = following
    out[0], out[1] = left, right


class WorldSensing:
    """The readings of :class:`~nxtsim.sim.world.World` (its ``body``, ``space``, ``spec``,
    shapes and clock)."""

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
        if self._touch_cache_ms == self.time_ms:
            return self._touch
        if self._free:  # the last tick ran where nothing can touch
            self._touch = (0, 0)
            self._touch_cache_ms = self.time_ms
            return self._touch
        push = self._push
        if self._c_bar is not None:  # the arbiters walked in compiled code
            bar_pushes(*self._c_bar, float(self.spec.bumper_overlap_cm), push)
        else:  # pragma: no cover - a pymunk whose structs the fast path cannot read
            push[0] = push[1] = 0.0
            body = self.body
            origin, angle = body.position, body.angle
            self._frame = (origin.x, origin.y, math.cos(angle), math.sin(angle))
            body.each_arbiter(self._visit_arbiter)
        limit = self._touch_impulse
        self._touch = (int(push[0] > limit), int(push[1] > limit))
        self._touch_cache_ms = self.time_ms
        return self._touch

    def _visit_arbiter(self, arbiter: pymunk.Arbiter) -> None:
        """Add one arbiter's push on the bar to the two buttons (the lever of :meth:`bumpers`)."""
        if _cp is None:  # pragma: no cover - a pymunk without the cffi layout
            self._visit_arbiter_slowly(arbiter)
            return
        arb = arbiter._arbiter
        first, second = self._c_pair
        _cp.cpArbiterGetShapes(arb, first, second)
        if first[0] in self._c_bumpers:
            side_a = True
        elif second[0] in self._c_bumpers:
            side_a = False
        else:
            return
        points = _cp.cpArbiterGetContactPointSet(arb)
        count = points.count
        if not count:
            return
        imp = _cp.cpArbiterTotalImpulse(arb)
        ox, oy, cos_a, sin_a = self._frame
        along_axis = abs(imp.x * cos_a + imp.y * sin_a) / count
        d = self.spec.bumper_overlap_cm
        push = self._push
        for i in range(count):
            p = points.points[i].pointA if side_a else points.points[i].pointB
            y = (p.y - oy) * cos_a - (p.x - ox) * sin_a  # across the robot, body frame
            push[0] += along_axis * (d + y) / (2 * d)  # the lever; negative: pulled
            push[1] += along_axis * (d - y) / (2 * d)

    def _visit_arbiter_slowly(self, arbiter: pymunk.Arbiter) -> None:  # pragma: no cover
        sa, sb = arbiter.shapes
        mine = sa if sa.body is self.body else sb
        if mine not in self._bumper_set:
            return
        points = arbiter.contact_point_set.points
        if not points:
            return
        imp = arbiter.total_impulse
        ox, oy, cos_a, sin_a = self._frame
        along_axis = abs(imp.x * cos_a + imp.y * sin_a) / len(points)
        d = self.spec.bumper_overlap_cm
        for p in points:
            q = p.point_a if mine is sa else p.point_b
            y = (q.y - oy) * cos_a - (q.x - ox) * sin_a
            self._push[0] += along_axis * (d + y) / (2 * d)
            self._push[1] += along_axis * (d - y) / (2 * d)

    def bumper_contacts(self) -> list[tuple[float, float, float, float, float]]:
        """The bar's contacts now: (y on the bar cm, wall normal x, y, contact x, y), world frame.

        ``y`` is across the robot (left positive, body frame); the normal points from the wall
        into the robot. For the contact study (:mod:`nxtsim.analysis.contacts`).
        """
        found: list[tuple[float, float, float, float, float]] = []
        body = self.body
        if self._free:
            return found

        def visit(arbiter: pymunk.Arbiter) -> None:
            sa, sb = arbiter.shapes
            mine = sa if sa.body is body else sb
            if mine not in self._bumper_set:
                return
            n = arbiter.normal if mine is sb else -arbiter.normal
            for p in arbiter.contact_point_set.points:
                point = p.point_a if mine is sa else p.point_b
                found.append((body.world_to_local(point).y, n.x, n.y, point.x, point.y))

        body.each_arbiter(visit)
        return found

    def bind_ray_fan(self, words: np.ndarray) -> None:
        """Let :meth:`cast_rays` cast its fans in compiled code (:func:`ray_fan`), the chassis'
        ``cpBody`` words ``words`` and the world's space and sonar filter bound once."""
        from nxtsim.sim.ticks import compiled_entry

        query = int(_ffi.cast("uintptr_t", _ffi.addressof(_cp, "cpSpaceSegmentQueryFirst")))
        space = int(_ffi.cast("uintptr_t", self._c_space))
        f = self._c_sonar_filter
        masks = int(np.array([f.categories, f.mask], dtype=np.uint32).view(np.int64)[0])
        ray_filter = np.array([f.group, masks], dtype=np.int64)
        info, out = np.zeros(6), np.zeros((16, 2))
        run = compiled_entry(ray_fan, query, space, words, (0.0, 0.0), np.zeros(0), 1.0,
                             ray_filter, info, out)  # fmt: skip
        self._fan = (run, query, space, words, ray_filter, info, out)

    def cast_rays(
        self, origin: tuple[float, float], angles: np.ndarray, reach: float
    ) -> list[tuple[float, float]]:
        """The first solid each ray from ``origin`` (body frame, cm; floats), ``angles`` (rad,
        float64) off the robot's heading, meets within ``reach`` cm: (distance cm, cos of the
        incidence) for each ray that meets one, in the order of ``angles``. The robot's own
        shapes are transparent."""
        fan = self._fan
        if fan is not None:
            run, query, space, words, ray_filter, info, out = fan
            if len(out) < len(angles):
                out = np.zeros((len(angles), 2))
                self._fan = (*fan[:-1], out)
            count = run(query, space, words, origin, angles, reach, ray_filter, info, out)
            return list(map(tuple, out[:count].tolist()))
        hits: list[tuple[float, float]] = []
        if _cp is None:  # pragma: no cover - a pymunk without the cffi layout
            body = self.body
            start = body.local_to_world(origin)
            for angle in angles:
                ang = body.angle + angle
                dx, dy = math.cos(ang), math.sin(ang)
                end = (start.x + dx * reach, start.y + dy * reach)
                hit = self.space.segment_query_first(start, end, 0.0, self._sonar_filter)
                if hit is not None:
                    hits.append((hit.alpha * reach, -(hit.normal.x * dx + hit.normal.y * dy)))
            return hits
        # the same queries through Chipmunk's C calls (pymunk's wrapper builds objects per ray),
        # the body's transform and angle read once for the fan
        cb, space, query = self._c_body, self._c_space, _cp.cpSpaceSegmentQueryFirst
        start = _cp.cpBodyLocalToWorld(cb, origin)
        sx, sy = start.x, start.y
        heading = _cp.cpBodyGetAngle(cb)
        info, ray_filter, null = self._c_ray_info, self._c_sonar_filter, _ffi.NULL
        normal, cos, sin = info.normal, math.cos, math.sin  # normal: a view into info
        for angle in angles:
            ang = heading + angle
            dx, dy = cos(ang), sin(ang)
            if query(space, start, (sx + dx * reach, sy + dy * reach), 0.0, ray_filter, info) != null:
                hits.append((info.alpha * reach, -(normal.x * dx + normal.y * dy)))
        return hits

    def to_world(self, p: tuple[float, float]) -> tuple[float, float]:
        """A body-frame point (cm) in arena coordinates now."""
        q = self.body.local_to_world(p)
        return (q.x, q.y)

    def penetration_cm(self) -> float:
        """How deep (cm) the robot's shapes sink into any wall or obstacle now (0 if none)."""
        deepest = 0.0
        for shape in self.robot_shapes:
            for hit in self.space.shape_query(shape):
                if hit.shape is None or hit.shape.body is self.body:
                    continue
                for p in hit.contact_point_set.points:
                    deepest = max(deepest, -p.distance)
        return deepest
