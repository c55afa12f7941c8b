"""Chipmunk's substep for a robot that touches nothing, compiled: the fast path's solver.

With no contact the chassis is one dynamic body held by three friction-limited pivot joints: one
at each wheel to the kinematic drive body, one at the caster to the static body
(:class:`nxtsim.sim.world.World`). :func:`run_free` computes what Chipmunk's ``cpSpaceStep``
computes for that system (Chipmunk 7, ``cpSpaceStep.c``, ``cpPivotJoint.c``, ``cpBody.c``), in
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

It works in place on Chipmunk's own structs (:mod:`nxtsim.sim.chipmunk_state`), the joints'
accumulated impulses included, so the hand-over either way is exact. After every substep it
checks the robot's outline (:func:`nxtsim.sim.freespace.outline_samples`) against the arena's
clearance grid: each sample must be clear of every solid by its ``keep`` plus the most any point
of the robot moved in the substep (``|v| dt + |w| dt`` times the farthest sample from the centre
of gravity) plus :data:`CONTACT_MARGIN_CM`. So no shape touched a solid at any substep (Chipmunk
finds contacts only at the substeps' poses), and no solid can have crossed a shape's edge in
between. The first tick that fails is undone and left to Chipmunk.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from nxtsim.sim.chipmunk_state import (
    B_A,
    B_COG,
    B_F,
    B_I_INV,
    B_M_INV,
    B_P,
    B_T,
    B_TRANSFORM,
    B_V,
    B_V_BIAS,
    B_W,
    B_W_BIAS,
    J_ACC,
    J_ANCHOR_A,
    J_ANCHOR_B,
    J_ERROR_BIAS,
    J_MAX_BIAS,
    J_MAX_FORCE,
    S_CURR_DT,
    S_DAMPING,
    S_GRAVITY,
    S_STAMP_U32,
    body_words,
    joint_words,
    space_stamps,
    space_words,
)

__all__ = ["FreeSolver", "run_free", "CONTACT_MARGIN_CM"]

CONTACT_MARGIN_CM = 0.05  # clearance kept beyond the outline's bound, cm (Chipmunk's slop)
_DBL_MIN = 2.2250738585072014e-308  # Chipmunk's CPFLOAT_MIN, added in cpvnormalize


@njit(cache=True, inline="always")
def _clamp(x, y, length):
    """``cpvclamp``: (x, y) cut to ``length`` (through ``cpvnormalize``)."""
    if x * x + y * y > length * length:
        inv = 1.0 / (math.sqrt(x * x + y * y) + _DBL_MIN)
        return x * inv * length, y * inv * length
    return x, y


@njit(cache=True, inline="always")
def _turn(t, x, y):
    """``cpTransformVect``: (x, y) turned by the transform ``t`` = (a, b, c, d)."""
    return t[0] * x + t[2] * y, t[1] * x + t[3] * y


@njit(cache=True, inline="always")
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


@njit(cache=True, inline="always")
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


@njit(cache=True, inline="always")
def _push(v, w, r, j, m):
    """``apply_impulses`` on the chassis: impulse ``j`` at ``r2`` (the other body has no mass)."""
    v = (v[0] + j[0] * m[0], v[1] + j[1] * m[0])
    return v, w + m[1] * (r[2] * j[1] - r[3] * j[0])


@njit(cache=True, inline="always")
def _transform(p, a, c):
    """``SetTransform`` (cpBody.c): (a, b, c, d) and (tx, ty) from the cog position and angle."""
    rx, ry = math.cos(a), math.sin(a)
    return (rx, ry, -ry, rx), (p[0] - (c[0] * rx - c[1] * ry), p[1] - (c[0] * ry + c[1] * rx))


@njit(cache=True)
def _clearance_at(grid, frame, x, y):
    """:meth:`nxtsim.sim.freespace.Clearance.at`, compiled."""
    x0, y0, spacing = frame[0], frame[1], frame[4]
    nx, ny = int(frame[2]), int(frame[3])
    i = int((x - x0) / spacing + 0.5)
    k = int((y - y0) / spacing + 0.5)
    if 0 <= i < nx and 0 <= k < ny and x >= x0 and y >= y0:
        return grid[i * ny + k]
    return 0.0


@njit(cache=True)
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


@njit(cache=True, inline="always")
def _read_body(b):
    """A body's (p, v, a, w, v_bias, w_bias, f, torque, transform, origin) from its words."""
    return (
        (b[B_P], b[B_P + 1]), (b[B_V], b[B_V + 1]), b[B_A], b[B_W],
        (b[B_V_BIAS], b[B_V_BIAS + 1]), b[B_W_BIAS], (b[B_F], b[B_F + 1]), b[B_T],
        (b[B_TRANSFORM], b[B_TRANSFORM + 1], b[B_TRANSFORM + 2], b[B_TRANSFORM + 3]),
        (b[B_TRANSFORM + 4], b[B_TRANSFORM + 5]),
    )  # fmt: skip


@njit(cache=True, inline="always")
def _write_body(b, state):
    p, v, a, w, vb, wb, f, torque, t, o = state
    b[B_P], b[B_P + 1], b[B_V], b[B_V + 1], b[B_A], b[B_W] = p[0], p[1], v[0], v[1], a, w
    b[B_V_BIAS], b[B_V_BIAS + 1], b[B_W_BIAS] = vb[0], vb[1], wb
    b[B_F], b[B_F + 1], b[B_T] = f[0], f[1], torque
    b[B_TRANSFORM], b[B_TRANSFORM + 1], b[B_TRANSFORM + 2], b[B_TRANSFORM + 3] = t
    b[B_TRANSFORM + 4], b[B_TRANSFORM + 5] = o


@njit(cache=True, inline="always")
def _joint(j, dt):
    """A joint's (anchors, ``-bias_coef / dt``, the impulse limit ``max_force * dt``, max_bias)."""
    anchors = (j[J_ANCHOR_A], j[J_ANCHOR_A + 1], j[J_ANCHOR_B], j[J_ANCHOR_B + 1])
    return anchors, -(1.0 - j[J_ERROR_BIAS] ** dt) / dt, j[J_MAX_FORCE] * dt, j[J_MAX_BIAS]


@njit(cache=True)
def run_free(body, drive, static, left, right, caster, space, iterations, dt, plan, first,
             outline, edges, reach, grid, frame, out):  # fmt: skip
    """Run motor ticks ``first``, ``first + 1``, ... of ``plan`` while the robot touches nothing.

    ``body``, ``drive``, ``static``: the chassis', drive body's and static body's ``cpBody``
    words; ``left``, ``right`` (the wheels) and ``caster``: the joints' words; ``space``: the
    ``cpSpace`` head (:mod:`nxtsim.sim.chipmunk_state`), Chipmunk running ``iterations`` solver
    passes. ``plan[:, k]``: tick ``k``'s drive speed (cm/s), spin (rad/s) and number of substeps
    of ``dt`` s; each tick first lays the drive body on the chassis with that motion, as
    :meth:`nxtsim.sim.world.World._move` does before Chipmunk's substeps. ``outline``, ``edges``:
    the robot's :func:`~.freespace.outline_samples`; ``reach``: the farthest sample (with its
    keep) from the centre of gravity; ``grid``, ``frame``: the clearance grid
    (:class:`nxtsim.sim.freespace.Clearance`).

    Works on the state in local variables and writes it back at the end (the joints' ``r1``,
    ``r2``, ``k`` and bias, which each pre-step recomputes before use, are not written; nor the
    zero impulses that the massless drive and static bodies take). Returns the ticks run;
    ``out[0]`` the substeps they took, ``out[1]`` the failed tick's shortfall (cm), ``out[2]``
    the chassis' fastest point speed then (cm/s).
    """
    c, m = (body[B_COG], body[B_COG + 1]), (body[B_M_INV], body[B_I_INV])
    dc, dm = (drive[B_COG], drive[B_COG + 1]), (drive[B_M_INV], drive[B_I_INV])
    st = (static[B_TRANSFORM], static[B_TRANSFORM + 1], static[B_TRANSFORM + 2],
          static[B_TRANSFORM + 3])  # fmt: skip
    sp, sc = (static[B_P], static[B_P + 1]), (static[B_COG], static[B_COG + 1])
    sm, su, suw = (static[B_M_INV], static[B_I_INV]), (static[B_V], static[B_V + 1]), static[B_W]
    anchors0, scale0, limit0, max_bias0 = _joint(left, dt)
    anchors1, scale1, limit1, max_bias1 = _joint(right, dt)
    anchors2, scale2, limit2, max_bias2 = _joint(caster, dt)
    damping, gravity = space[S_DAMPING] ** dt, (space[S_GRAVITY], space[S_GRAVITY + 1])
    chassis, laid = _read_body(body), _read_body(drive)
    acc0, acc1 = (left[J_ACC], left[J_ACC + 1]), (right[J_ACC], right[J_ACC + 1])
    acc2 = (caster[J_ACC], caster[J_ACC + 1])
    prev_dt = space[S_CURR_DT]
    done = substeps = 0
    short = 0.0
    for k in range(first, plan.shape[1]):
        saved = (chassis, laid, acc0, acc1, acc2, prev_dt)
        speed, spin, n = plan[0, k], plan[1, k], int(plan[2, k])
        p, v, a, w, vb, wb, f, torque, t, o = chassis
        dp, dv, da, dw, dvb, dwb, df, dtorque, dt_, do_ = laid
        pos = ((t[0] * 0.0 + t[2] * 0.0) + o[0], (t[1] * 0.0 + t[3] * 0.0) + o[1])
        dp = ((dt_[0] * dc[0] + dt_[2] * dc[1]) + pos[0], (dt_[1] * dc[0] + dt_[3] * dc[1]) + pos[1])
        da = a  # cpBodySetPosition, cpBodySetAngle, the velocities
        dv, dw = (speed * math.cos(a), speed * math.sin(a)), spin
        dt_, do_ = _transform(dp, da, dc)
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
            short = _shortfall(t, o, p, outline, edges, reach, grid, frame,
                               move + CONTACT_MARGIN_CM)  # fmt: skip
            if short > 0.0:
                break
            r0, k0, b0 = _pre_step(dt_, dp, dc, dm, t, p, c, m, anchors0, scale0, max_bias0)
            r1, k1, b1 = _pre_step(dt_, dp, dc, dm, t, p, c, m, anchors1, scale1, max_bias1)
            r2, k2, b2 = _pre_step(st, sp, sc, sm, t, p, c, m, anchors2, scale2, max_bias2)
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
        if short > 0.0:  # undo the tick: Chipmunk runs it
            chassis, laid, acc0, acc1, acc2, prev_dt = saved
            break
        chassis = (p, v, a, w, vb, wb, f, torque, t, o)
        laid = (dp, dv, da, dw, dvb, dwb, df, dtorque, dt_, do_)
        done += 1
        substeps += n
    if done:
        _write_body(body, chassis)
        _write_body(drive, laid)
        left[J_ACC], left[J_ACC + 1] = acc0
        right[J_ACC], right[J_ACC + 1] = acc1
        caster[J_ACC], caster[J_ACC + 1] = acc2
        space[S_CURR_DT] = prev_dt
    v, w = chassis[1], chassis[3]
    out[0], out[1] = substeps, max(short, 0.0)
    out[2] = math.hypot(v[0], v[1]) + abs(w) * reach
    return done

class FreeSolver:
    """:func:`run_free` bound to one world's Chipmunk structs, outline and clearance grid."""

    def __init__(self, space, body, drive, outline: tuple[np.ndarray, np.ndarray], cog, clearance):
        self._space, self._stamps = space_words(space._space), space_stamps(space._space)
        self._iterations = space.iterations
        self._bodies = (
            body_words(body._body), body_words(drive._body), body_words(space.static_body._body)
        )
        self._outline, self._edges = outline
        outline = self._outline
        #: the farthest any outline sample (with its keep) is from the centre of gravity, cm
        self.reach_cm = float(np.max(np.hypot(outline[:, 0] - cog[0], outline[:, 1] - cog[1])
                                     + outline[:, 2]))  # fmt: skip
        self._grid, self._frame = clearance.grid, clearance.frame
        self._joints = None
        #: after a failed :meth:`run`: (shortfall cm, the chassis' fastest point speed cm/s)
        self.out = np.zeros(3)

    def bind_joints(self, wheels, caster) -> None:
        """Use these joints (the world recreates them when the robot is placed)."""
        self._joints = (
            joint_words(wheels[0]._constraint),
            joint_words(wheels[1]._constraint),
            joint_words(caster._constraint),
        )

    def run(self, plan: np.ndarray, first: int, dt: float) -> int:
        """Ticks ``first``... of ``plan`` in closed form while nothing is touched (:func:`run_free`);
        the number run. Chipmunk's clock (its stamp) moves on by the substeps they took."""
        body, drive, static = self._bodies
        left, right, caster = self._joints
        out = self.out
        done = run_free(body, drive, static, left, right, caster, self._space, self._iterations, dt,
                        plan, first, self._outline, self._edges, self.reach_cm, self._grid, self._frame,
                        out)  # fmt: skip
        if out[0]:
            self._stamps[S_STAMP_U32] += np.uint32(out[0])
        return done
