"""Chipmunk's own state of a body, a pivot joint and the space, as numpy arrays on its memory.

pymunk's C layer declares these structs opaque: a pivot joint's accumulated impulse (``jAcc``, the
solver's warm start) and a body's centre-of-gravity position have no getter. The free-space
solver (:mod:`nxtsim.sim.freesolver`) reads and writes them in place, so that a tick it computes
leaves Chipmunk exactly as Chipmunk's own step would. The field offsets below are those of the
Chipmunk 7 structs (``cpBody``, ``cpConstraint`` + ``cpPivotJoint``, ``cpSpace``, 64-bit
doubles and pointers); :func:`layout_ok` checks them once per process against the getters on
throwaway objects, and the world runs the fast path only if they hold.
"""

from __future__ import annotations

import math

import numpy as np
from numba import types
from numba.extending import intrinsic

try:  # pymunk's C layer (see nxtsim.sim.world)
    from pymunk._chipmunk import ffi as _ffi
    from pymunk._chipmunk import lib as _cp
except ImportError:  # pragma: no cover - a pymunk without the cffi module layout
    _ffi = _cp = None

__all__ = [
    "BODY_WORDS",
    "JOINT_WORDS",
    "SPACE_WORDS",
    "B_M_INV",
    "B_I_INV",
    "B_COG",
    "B_P",
    "B_V",
    "B_F",
    "B_A",
    "B_W",
    "B_T",
    "B_TRANSFORM",
    "B_V_BIAS",
    "B_W_BIAS",
    "J_MAX_FORCE",
    "J_ERROR_BIAS",
    "J_MAX_BIAS",
    "J_ANCHOR_A",
    "J_ANCHOR_B",
    "J_R1",
    "J_R2",
    "J_K",
    "J_ACC",
    "J_BIAS",
    "S_GRAVITY",
    "S_DAMPING",
    "S_CURR_DT",
    "S_STAMP_U32",
    "B_ARBITERS",
    "ARB_SHAPE_A",
    "ARB_SHAPE_B",
    "ARB_BODY_A",
    "ARB_BODY_B",
    "ARB_NEXT_A",
    "ARB_NEXT_B",
    "ARB_COUNT",
    "ARB_CONTACTS",
    "ARB_NORMAL",
    "ARB_STATE",
    "ARB_CACHED",
    "CONTACT_BYTES",
    "C_R1",
    "C_R2",
    "C_JN",
    "C_JT",
    "address",
    "load_f64",
    "load_i64",
    "load_i32",
    "body_words",
    "joint_words",
    "space_words",
    "space_stamps",
    "layout_ok",
]

# cpBody, in doubles: velocity_func, position_func, m, m_inv, i, i_inv, cog, p, v, f, a, w, t,
# transform (a, b, c, d, tx, ty), userData, v_bias, w_bias
B_M_INV, B_I_INV, B_COG, B_P, B_V, B_F = 3, 5, 6, 8, 10, 12
B_A, B_W, B_T, B_TRANSFORM, B_V_BIAS, B_W_BIAS = 14, 15, 16, 17, 24, 26
BODY_WORDS = 27
# cpConstraint (klass, space, a, b, next_a, next_b, maxForce, errorBias, maxBias, collideBodies,
# preSolve, postSolve, userData), then cpPivotJoint's anchorA, anchorB, r1, r2, k, jAcc, bias
J_MAX_FORCE, J_ERROR_BIAS, J_MAX_BIAS = 6, 7, 8
J_ANCHOR_A, J_ANCHOR_B, J_R1, J_R2, J_K, J_ACC, J_BIAS = 13, 15, 17, 19, 21, 25, 27
JOINT_WORDS = 29
# cpSpace: iterations (int), gravity, damping, idle speed, sleep time, slop, bias, persistence
# (unsigned), userData, stamp (unsigned), curr_dt
S_GRAVITY, S_DAMPING, S_SLOP, S_CURR_DT = 1, 3, 6, 11
S_ITERATIONS_U32, S_PERSISTENCE_U32, S_STAMP_U32 = 0, 16, 20
SPACE_WORDS = 12
B_ARBITERS = 29 * 8  # byte offset of the body's list of arbiters (after space and shapeList)
# cpArbiter, in bytes: e, u, surface_vr, data, a, b, body_a, body_b, thread_a (next, prev),
# thread_b, count (int), contacts, n, four handlers, swapped, stamp, state (int)
ARB_SHAPE_A, ARB_SHAPE_B, ARB_BODY_A, ARB_BODY_B = 40, 48, 56, 64
ARB_NEXT_A, ARB_NEXT_B, ARB_COUNT, ARB_CONTACTS, ARB_NORMAL, ARB_STATE = 72, 88, 104, 112, 120, 176
ARB_CACHED = 3  # CP_ARBITER_STATE_CACHED: from here on an arbiter reports no contact
# cpContact, in bytes: r1, r2, nMass, tMass, bounce, jnAcc, jtAcc, jBias, bias, hash
CONTACT_BYTES, C_R1, C_R2, C_JN, C_JT = 96, 0, 16, 56, 64

_checked: list[bool] = []  # the result of layout_ok, once per process


def _loader(kind):
    """An intrinsic that loads one ``kind`` (numba type) from an address (an integer)."""

    @intrinsic
    def load(typingctx, addr):
        def codegen(context, builder, signature, args):
            value_type = context.get_value_type(kind)
            return builder.load(builder.inttoptr(args[0], value_type.as_pointer()))

        return kind(types.intp), codegen

    return load


#: compiled loads from Chipmunk's memory: a double, a pointer (as an integer), an int
load_f64, load_i64, load_i32 = _loader(types.float64), _loader(types.int64), _loader(types.int32)


def address(pointer) -> int:
    """The address of a cffi pointer, as an integer (for the compiled loads)."""
    return int(_ffi.cast("uintptr_t", pointer))


def _view(pointer, words: int, dtype=np.float64) -> np.ndarray:
    return np.frombuffer(_ffi.buffer(_ffi.cast("char *", pointer), words * 8), dtype=dtype)


def body_words(c_body) -> np.ndarray:
    """The ``cpBody`` struct of ``c_body`` as float64 words (read and written in place)."""
    return _view(c_body, BODY_WORDS)


def joint_words(c_constraint) -> np.ndarray:
    """The ``cpPivotJoint`` struct of ``c_constraint`` as float64 words."""
    return _view(c_constraint, JOINT_WORDS)


def space_words(c_space) -> np.ndarray:
    """The head of the ``cpSpace`` struct as float64 words (gravity, damping, ``curr_dt``)."""
    return _view(c_space, SPACE_WORDS)


def space_stamps(c_space) -> np.ndarray:
    """The head of the ``cpSpace`` struct as uint32 words (``stamp`` at :data:`S_STAMP_U32`)."""
    return _view(c_space, SPACE_WORDS, np.uint32)


def _check() -> bool:
    """Every offset used, against Chipmunk's getters on a throwaway space, bodies and joint."""
    cp = _cp
    space = cp.cpSpaceNew()
    body = cp.cpBodyNew(1.25, 3.5)
    other = cp.cpBodyNew(0.75, 2.5)
    joint = cp.cpPivotJointNew2(body, other, (0.125, 0.25), (0.5, -0.75))
    try:
        cp.cpSpaceSetIterations(space, 7)
        cp.cpSpaceSetCollisionSlop(space, 0.0625)
        cp.cpSpaceSetGravity(space, (0.5, -1.5))
        cp.cpSpaceSetDamping(space, 0.875)
        cp.cpSpaceAddBody(space, body)
        cp.cpSpaceAddBody(space, other)
        cp.cpSpaceAddConstraint(space, joint)
        cp.cpBodySetCenterOfGravity(body, (0.3, -0.7))
        cp.cpBodySetAngle(body, 0.375)
        cp.cpBodySetPosition(body, (4.0, 5.0))
        cp.cpBodySetVelocity(body, (1.5, -2.25))
        cp.cpBodySetAngularVelocity(body, -1.125)
        cp.cpConstraintSetMaxForce(joint, 7.5)
        cp.cpConstraintSetMaxBias(joint, 0.0)
        b, j = body_words(body), joint_words(joint)
        s, stamps = space_words(space), space_stamps(space)
        stamp = int(stamps[S_STAMP_U32])
        cp.cpSpaceStep(space, 0.02)
        pos = cp.cpBodyGetPosition(body)
        vel, cog = cp.cpBodyGetVelocity(body), cp.cpBodyGetCenterOfGravity(body)
        angle = cp.cpBodyGetAngle(body)
        rot = (math.cos(angle), math.sin(angle))
        checks = [
            b[B_M_INV] == 1.0 / 1.25 and b[B_I_INV] == 1.0 / 3.5,
            (b[B_COG], b[B_COG + 1]) == (cog.x, cog.y),
            (b[B_V], b[B_V + 1]) == (vel.x, vel.y),
            b[B_A] == angle and b[B_W] == cp.cpBodyGetAngularVelocity(body),
            (b[B_TRANSFORM + 4], b[B_TRANSFORM + 5]) == (pos.x, pos.y),
            (b[B_TRANSFORM], b[B_TRANSFORM + 1]) == rot,
            math.isclose(b[B_P] - pos.x, rot[0] * cog.x - rot[1] * cog.y, abs_tol=1e-12),
            j[J_MAX_FORCE] == 7.5 and j[J_MAX_BIAS] == 0.0,
            j[J_ERROR_BIAS] == cp.cpConstraintGetErrorBias(joint),
            tuple(j[J_ANCHOR_A : J_ANCHOR_A + 4]) == (0.125, 0.25, 0.5, -0.75),
            math.hypot(j[J_ACC], j[J_ACC + 1]) == cp.cpConstraintGetImpulse(joint),
            cp.cpConstraintGetImpulse(joint) > 0.0,
            (s[S_GRAVITY], s[S_GRAVITY + 1], s[S_DAMPING]) == (0.5, -1.5, 0.875),
            s[S_SLOP] == 0.0625 and s[S_CURR_DT] == 0.02,
            int(stamps[S_ITERATIONS_U32]) == 7 and int(stamps[S_PERSISTENCE_U32]) == 3,
            int(stamps[S_STAMP_U32]) == stamp + 1,
        ]
        return all(checks)
    finally:
        cp.cpSpaceRemoveConstraint(space, joint)
        cp.cpSpaceRemoveBody(space, other)
        cp.cpSpaceRemoveBody(space, body)
        cp.cpConstraintFree(joint)
        cp.cpBodyFree(other)
        cp.cpBodyFree(body)
        cp.cpSpaceFree(space)


def _at(pointer, offset: int, ctype: str):
    return _ffi.cast(ctype + " *", _ffi.cast("char *", pointer) + offset)[0]


def _check_arbiters() -> bool:
    """The arbiter and contact offsets against the getters, on a box pressed into a wall."""
    import pymunk

    space = pymunk.Space()
    wall = pymunk.Segment(space.static_body, (-10, 0), (10, 0), 0.5)
    body = pymunk.Body(1.0, 2.0)
    body.position = (0.3, 0.9)
    box = pymunk.Poly.create_box(body, (2.0, 1.0))
    space.add(wall, body, box)
    space.gravity = (0.0, -50.0)
    for _ in range(3):
        space.step(0.01)
    found = []
    body.each_arbiter(lambda arbiter: found.append(arbiter._arbiter))
    if len(found) != 1:
        return False
    arb, cp, c_body = found[0], _cp, body._body
    first, second = _ffi.new("cpShape *[1]"), _ffi.new("cpShape *[1]")
    cp.cpArbiterGetShapes(arb, first, second)
    count = cp.cpArbiterGetCount(arb)
    contacts = _at(arb, ARB_CONTACTS, "char *")
    normal = cp.cpArbiterGetNormal(arb)
    swapped = _at(arb, 168, "unsigned char")  # as cpBodyEachArbiter left it
    sign = 1.0 if swapped else -1.0
    sum_x = sum_y = 0.0
    n = (_at(arb, ARB_NORMAL, "double"), _at(arb, ARB_NORMAL + 8, "double"))
    points = cp.cpArbiterGetContactPointSet(arb)
    checks = [count > 0, _at(c_body, B_ARBITERS, "void *") == arb,
              _at(arb, ARB_COUNT, "int") == count, _at(arb, ARB_STATE, "int") < ARB_CACHED,
              {_at(arb, ARB_SHAPE_A, "void *"), _at(arb, ARB_SHAPE_B, "void *")}
              == {first[0], second[0]},
              {_at(arb, ARB_BODY_A, "void *"), _at(arb, ARB_BODY_B, "void *")}
              == {c_body, space.static_body._body},
              n == (normal.x, normal.y) or n == (-normal.x, -normal.y)]  # fmt: skip
    body_a = _at(arb, ARB_BODY_A, "double *")
    for i in range(count):
        c = contacts + i * CONTACT_BYTES
        jn, jt = _ffi.cast("double *", c + C_JN)[0], _ffi.cast("double *", c + C_JT)[0]
        sum_x, sum_y = sum_x + (n[0] * jn - n[1] * jt), sum_y + (n[0] * jt + n[1] * jn)
        r1 = _ffi.cast("double *", c + C_R1)
        point = (body_a[B_P] + r1[0], body_a[B_P + 1] + r1[1])
        mine = points.points[i].pointA if not swapped else points.points[i].pointB
        checks.append(point == (mine.x, mine.y) or swapped)
    imp = cp.cpArbiterTotalImpulse(arb)
    checks.append((sign * sum_x, sign * sum_y) == (imp.x, imp.y) and imp.y != 0.0)
    return all(checks)


def layout_ok() -> bool:
    """True if the offsets above are those of the Chipmunk this process runs (checked once)."""
    if not _checked:
        _checked.append(_cp is not None and _check() and _check_arbiters())
    return _checked[0]
