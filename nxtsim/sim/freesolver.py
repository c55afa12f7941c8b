"""Chipmunk's substep for a robot that touches nothing, compiled: the fast path's solver.

With no contact the chassis is one dynamic body held by three friction-limited pivot joints: one
at each wheel to the kinematic drive body, one at the caster to the static body
(:class:`nxtsim.sim.world.World`). :func:`free_tick` computes what Chipmunk's ``cpSpaceStep``
computes for that system, substep by substep through a motor tick (Chipmunk 7, ``cpSpaceStep.c``, ``cpPivotJoint.c``, ``cpBody.c``), in
the same order and with the same operations, so that the numbers come out the same to the bit
(tests/test_fastpath.py compares whole runs):

1. positions integrated with the old velocities, the drive body's too (``cpBodyUpdatePosition``);
2. each joint's pre-step: its anchors turned into the world (``r1``, ``r2``), the inverse mass
   tensor ``k``, the bias (``max_bias = 0`` clamps it to a zero vector);
3. velocities integrated (gravity and damping as the space has them, no forces);
4. each joint's cached impulse (the warm start) applied, scaled by the substeps' ratio;
5. ``iterations`` passes over the joints in the space's order, each adding the impulse that
   cancels the relative velocity at the anchors, the accumulated impulse clamped to
   ``max_force * dt`` (a wheel slips when its joint saturates).

It starts from Chipmunk's own structs (:mod:`nxtsim.sim.chipmunk_state`: :func:`read_body`,
:func:`write_body`, the joints' accumulated impulses), so the hand-over either way is exact
(:mod:`nxtsim.sim.ticks` runs the ticks). After every substep it
checks the robot's outline (:func:`nxtsim.sim.freespace.outline_samples`) against the arena's
clearance grid: each sample must be clear of every solid by its ``keep`` plus the most any point
of the robot moved in the substep (``|v| dt + |w| dt`` times the farthest sample from the centre
of gravity) plus :data:`CONTACT_MARGIN_CM`. So no shape touched a solid at any substep (Chipmunk
finds contacts only at the substeps' poses), and no solid can have crossed a shape's edge in
between. A tick that fails is left to Chipmunk, from where it began.
"""

from __future__ import annotations

import math

from numba import njit

from nxtsim.sim.chipmunk_state import (
    B_A,
    B_F,
    B_P,
    B_T,
    B_TRANSFORM,
    B_V,
    B_V_BIAS,
    B_W,
    B_W_BIAS,
    J_ANCHOR_A,
    J_ANCHOR_B,
    J_ERROR_BIAS,
    J_MAX_BIAS,
    J_MAX_FORCE,
)

__all__ = [
    "free_tick",
    "lay_drive",
    "read_body",
    "write_body",
    "joint_constants",
    "CONTACT_MARGIN_CM",
]

CONTACT_MARGIN_CM = 0.05  # clearance kept beyond the outline's bound, cm (Chipmunk's slop)
_DBL_MIN = 2.2250738585072014e-308  # Chipmunk's CPFLOAT_MIN, added in cpvnormalize


@njit(cache=True, error_model="numpy", inline="always")
def _clamp(x, y, length):
    """``cpvclamp``: (x, y) cut to ``length`` (through ``cpvnormalize``)."""
    if x * x + y * y > length * length:
        inv = 1.0 / (math.sqrt(x * x + y * y) + _DBL_MIN)
        return x * inv * length, y * inv * length
    return x, y


@njit(cache=True, error_model="numpy", inline="always")
def _turn(t, x, y):
    """``cpTransformVect``: (x, y) turned by the transform ``t`` = (a, b, c, d)."""
    return t[0] * x + t[2] * y, t[1] * x + t[3] * y


@njit(cache=True, error_model="numpy", inline="always")
def _pre_step(ta, pa, ca, ma, tb, pb, cb, mb, anchors, scale, max_bias):
    """The pivot joint's ``preStep`` between bodies a and b (transform ``t``, cog position ``p``,
    cog in the body ``c``, inverse mass and moment ``m``): r1, r2, the tensor ``k`` (``k_tensor``)
    and the bias. ``scale`` is ``-bias_coef(errorBias, dt) / dt``."""
    r1x, r1y = _turn(ta, anchors[0] - ca[0], anchors[1] - ca[1])
    r2x, r2y = _turn(tb, anchors[2] - cb[0], anchors[3] - cb[1])
    m_sum = ma[0] + mb[0]
    k11, k12, k21, k22 = m_sum, 0.0, 0.0, m_sum
    ai, bi = ma[1], mb[1]
    r1xsq, r1ysq, r1nxy = r1x * r1x * ai, r1y * r1y * ai, -r1x * r1y * ai
    k11 += r1ysq
    k12 += r1nxy
    k21 += r1nxy
    k22 += r1xsq
    r2xsq, r2ysq, r2nxy = r2x * r2x * bi, r2y * r2y * bi, -r2x * r2y * bi
    k11 += r2ysq
    k12 += r2nxy
    k21 += r2nxy
    k22 += r2xsq
    det_inv = 1.0 / (k11 * k22 - k12 * k21)
    k = (k22 * det_inv, -k12 * det_inv, -k21 * det_inv, k11 * det_inv)
    dx = (pb[0] + r2x) - (pa[0] + r1x)
    dy = (pb[1] + r2y) - (pa[1] + r1y)
    bias = _clamp(dx * scale, dy * scale, max_bias)
    return (r1x, r1y, r2x, r2y), k, bias


@njit(cache=True, error_model="numpy", inline="always")
def _solve(v, w, u, uw, r, k, bias, acc, limit, m):
    """One ``applyImpulse`` pass of a pivot joint from a body moving at (``u``, ``uw``) that no
    impulse moves (the drive or static body) to the chassis (velocity ``v``, ``w``; inverse mass
    and moment ``m``): the chassis' new velocities and the joint's accumulated impulse."""
    r1x, r1y, r2x, r2y = r
    vrx = (v[0] + -r2y * w) - (u[0] + -r1y * uw)
    vry = (v[1] + r2x * w) - (u[1] + r1x * uw)
    dvx, dvy = bias[0] - vrx, bias[1] - vry
    jx = dvx * k[0] + dvy * k[1]
    jy = dvx * k[2] + dvy * k[3]
    ax, ay = _clamp(acc[0] + jx, acc[1] + jy, limit)
    jx, jy = ax - acc[0], ay - acc[1]
    v = (v[0] + jx * m[0], v[1] + jy * m[0])
    return v, w + m[1] * (r2x * jy - r2y * jx), (ax, ay)


@njit(cache=True, error_model="numpy", inline="always")
def _push(v, w, r, j, m):
    """``apply_impulses`` on the chassis: impulse ``j`` at ``r2`` (the other body has no mass)."""
    v = (v[0] + j[0] * m[0], v[1] + j[1] * m[0])
    return v, w + m[1] * (r[2] * j[1] - r[3] * j[0])


@njit(cache=True, error_model="numpy", inline="always")
def _transform(p, a, c):
    """``SetTransform`` (cpBody.c): (a, b, c, d) and (tx, ty) from the cog position and angle."""
    rx, ry = math.cos(a), math.sin(a)
    return (rx, ry, -ry, rx), (p[0] - (c[0] * rx - c[1] * ry), p[1] - (c[0] * ry + c[1] * rx))


@njit(cache=True, error_model="numpy")
def _clearance_at(grid, frame, x, y):
    """:meth:`nxtsim.sim.freespace.Clearance.at`, compiled."""
    x0, y0, spacing = frame[0], frame[1], frame[4]
    nx, ny = int(frame[2]), int(frame[3])
    i = int((x - x0) / spacing + 0.5)
    k = int((y - y0) / spacing + 0.5)
    if 0 <= i < nx and 0 <= k < ny and x >= x0 and y >= y0:
        return grid[i * ny + k]
    return 0.0


@njit(cache=True, error_model="numpy")
def _shortfall(t, origin, cog, outline, edges, reach, grid, frame, move):
    """How much (cm) the outline's worst sample lacks of its clearance now; <= 0 if all clear.

    The centre of gravity clear by ``reach + move`` clears every sample; an edge's midpoint clear
    by its radius + ``move`` clears that edge's samples (:func:`~.freespace.outline_samples`)."""
    if _clearance_at(grid, frame, cog[0], cog[1]) - reach > move:
        return 0.0
    ox, oy = origin
    worst = -math.inf
    for e in range(edges.shape[0]):
        x, y = edges[e, 0], edges[e, 1]
        room = _clearance_at(grid, frame, t[0] * x + t[2] * y + ox, t[1] * x + t[3] * y + oy)
        if room - edges[e, 2] > move:
            continue
        for s in range(int(edges[e, 3]), int(edges[e, 4])):
            x, y = outline[s, 0], outline[s, 1]
            wx = t[0] * x + t[2] * y + ox
            wy = t[1] * x + t[3] * y + oy
            worst = max(worst, outline[s, 2] + move - _clearance_at(grid, frame, wx, wy))
    return worst


@njit(cache=True, error_model="numpy")
def read_body(b):
    """A body's (p, v, a, w, v_bias, w_bias, f, torque, transform, origin) from its words."""
    return (
        (b[B_P], b[B_P + 1]), (b[B_V], b[B_V + 1]), b[B_A], b[B_W],
        (b[B_V_BIAS], b[B_V_BIAS + 1]), b[B_W_BIAS], (b[B_F], b[B_F + 1]), b[B_T],
        (b[B_TRANSFORM], b[B_TRANSFORM + 1], b[B_TRANSFORM + 2], b[B_TRANSFORM + 3]),
        (b[B_TRANSFORM + 4], b[B_TRANSFORM + 5]),
    )  # fmt: skip


@njit(cache=True, error_model="numpy")
def write_body(b, state):
    """Write back what :func:`read_body` read."""
    p, v, a, w, vb, wb, f, torque, t, o = state
    b[B_P], b[B_P + 1], b[B_V], b[B_V + 1], b[B_A], b[B_W] = p[0], p[1], v[0], v[1], a, w
    b[B_V_BIAS], b[B_V_BIAS + 1], b[B_W_BIAS] = vb[0], vb[1], wb
    b[B_F], b[B_F + 1], b[B_T] = f[0], f[1], torque
    b[B_TRANSFORM], b[B_TRANSFORM + 1], b[B_TRANSFORM + 2], b[B_TRANSFORM + 3] = t
    b[B_TRANSFORM + 4], b[B_TRANSFORM + 5] = o


@njit(cache=True, error_model="numpy")
def joint_constants(j, dt):
    """A joint's (anchors, ``-bias_coef(errorBias, dt) / dt``, ``max_force * dt``, max_bias)."""
    anchors = (j[J_ANCHOR_A], j[J_ANCHOR_A + 1], j[J_ANCHOR_B], j[J_ANCHOR_B + 1])
    return anchors, -(1.0 - j[J_ERROR_BIAS] ** dt) / dt, j[J_MAX_FORCE] * dt, j[J_MAX_BIAS]


@njit(cache=True, error_model="numpy")
def lay_drive(chassis, laid, drive_cog, speed, spin):
    """The drive body laid on the chassis with a tick's motion: what ``cpBodyGetPosition`` /
    ``cpBodyGetAngle`` of the chassis, then ``cpBodySetPosition``, ``cpBodySetAngle``,
    ``cpBodySetVelocity`` and ``cpBodySetAngularVelocity`` of the drive body compute
    (:meth:`nxtsim.sim.world.World._chipmunk_tick`)."""
    t, o, a = chassis[8], chassis[9], chassis[2]
    dt_, dc = laid[8], drive_cog
    pos = ((t[0] * 0.0 + t[2] * 0.0) + o[0], (t[1] * 0.0 + t[3] * 0.0) + o[1])
    dp = ((dt_[0] * dc[0] + dt_[2] * dc[1]) + pos[0], (dt_[1] * dc[0] + dt_[3] * dc[1]) + pos[1])
    dt_, do_ = _transform(dp, a, dc)
    dv = (speed * math.cos(a), speed * math.sin(a))
    return (dp, dv, a, spin, laid[4], laid[5], laid[6], laid[7], dt_, do_)


@njit(cache=True, error_model="numpy")
def free_tick(chassis, laid, accs, prev_dt, speed, spin, n, bodies, joints, space, geometry):
    """One motor tick of ``n`` substeps in free space, or its shortfall.

    ``chassis``, ``laid``: the chassis' and drive body's :func:`read_body` state; ``accs``: the
    three joints' accumulated impulses (left wheel, right wheel, caster); ``prev_dt``: Chipmunk's
    last substep (s); ``speed``, ``spin``: the drive body's motion for the tick (cm/s, rad/s).
    Constants: ``bodies`` = (chassis cog, (m_inv, i_inv), drive cog, its (m_inv, i_inv), the
    static body's (transform, p, cog, (m_inv, i_inv), v, w)); ``joints``: each joint's
    :func:`joint_constants`; ``space`` = (damping^dt, gravity, dt, iterations); ``geometry`` =
    (outline, edges, reach, grid, frame) of :func:`_shortfall`.

    Returns (shortfall cm, chassis, laid, accs, prev_dt): the state after the tick if the
    shortfall is <= 0, else the state it was given (the tick is left to Chipmunk).
    """
    c, m, dc, dm, (st, sp, sc, sm, su, suw) = bodies
    (anchors0, scale0, limit0, bias0), (anchors1, scale1, limit1, bias1), joint2 = joints
    anchors2, scale2, limit2, bias2 = joint2
    damping, gravity, dt, iterations = space
    outline, edges, reach, grid, frame = geometry
    acc0, acc1, acc2 = accs
    dp, dv, da, dw, dvb, dwb, df, dtorque, dt_, do_ = lay_drive(chassis, laid, dc, speed, spin)
    p, v, a, w, vb, wb, f, torque, t, o = chassis
    before = prev_dt
    for _ in range(n):
        move = (math.hypot(v[0] + vb[0], v[1] + vb[1]) + abs(w + wb) * reach) * dt
        p = (p[0] + (v[0] + vb[0]) * dt, p[1] + (v[1] + vb[1]) * dt)
        a = a + (w + wb) * dt
        t, o = _transform(p, a, c)
        vb, wb = (0.0, 0.0), 0.0
        dp = (dp[0] + (dv[0] + dvb[0]) * dt, dp[1] + (dv[1] + dvb[1]) * dt)
        da = da + (dw + dwb) * dt
        dt_, do_ = _transform(dp, da, dc)
        dvb, dwb = (0.0, 0.0), 0.0
        short = _shortfall(t, o, p, outline, edges, reach, grid, frame, move + CONTACT_MARGIN_CM)
        if short > 0.0:
            return short, chassis, laid, accs, before
        r0, k0, b0 = _pre_step(dt_, dp, dc, dm, t, p, c, m, anchors0, scale0, bias0)
        r1, k1, b1 = _pre_step(dt_, dp, dc, dm, t, p, c, m, anchors1, scale1, bias1)
        r2, k2, b2 = _pre_step(st, sp, sc, sm, t, p, c, m, anchors2, scale2, bias2)
        v = (v[0] * damping + (gravity[0] + f[0] * m[0]) * dt,
             v[1] * damping + (gravity[1] + f[1] * m[0]) * dt)  # fmt: skip
        w = w * damping + torque * m[1] * dt
        f, torque = (0.0, 0.0), 0.0
        coef = 0.0 if prev_dt == 0.0 else dt / prev_dt
        prev_dt = dt
        v, w = _push(v, w, r0, (acc0[0] * coef, acc0[1] * coef), m)
        v, w = _push(v, w, r1, (acc1[0] * coef, acc1[1] * coef), m)
        v, w = _push(v, w, r2, (acc2[0] * coef, acc2[1] * coef), m)
        for _ in range(iterations):
            v, w, acc0 = _solve(v, w, dv, dw, r0, k0, b0, acc0, limit0, m)
            v, w, acc1 = _solve(v, w, dv, dw, r1, k1, b1, acc1, limit1, m)
            v, w, acc2 = _solve(v, w, su, suw, r2, k2, b2, acc2, limit2, m)
    chassis = (p, v, a, w, vb, wb, f, torque, t, o)
    laid = (dp, dv, da, dw, dvb, dwb, df, dtorque, dt_, do_)
    return 0.0, chassis, laid, (acc0, acc1, acc2), prev_dt
