"""The motor ticks of a run in one compiled loop: no Python between the ticks.

:func:`run_ticks` takes a run's ticks (the drive body's speed, spin and substeps each, from the
motors' lag in :meth:`nxtsim.sim.world.World._run`) and, tick by tick, runs the ones in which the
robot touches nothing through the replica of Chipmunk's step (:func:`~.freesolver.free_tick`)
and steps Chipmunk itself through the others, calling ``cpSpaceStep`` from the compiled code
(:func:`_space_step`, through its address in pymunk's C library). The state moves between the
two in Chipmunk's own structs (:mod:`nxtsim.sim.chipmunk_state`): written back before Chipmunk
steps, read again after. Chipmunk's clock (its stamp, which ages the cached contacts) moves on by
the substeps the replica took, as if Chipmunk had taken them.
"""

from __future__ import annotations

import functools
import math

import numpy as np
from llvmlite import ir
from numba import njit, types
from numba.extending import intrinsic

try:  # pymunk's C layer (see nxtsim.sim.world)
    from pymunk._chipmunk import ffi as _ffi
    from pymunk._chipmunk import lib as _cp
except ImportError:  # pragma: no cover - a pymunk without the cffi module layout
    _ffi = _cp = None

from nxtsim.sim.chipmunk_state import (
    B_COG,
    B_I_INV,
    B_M_INV,
    B_P,
    B_TRANSFORM,
    B_V,
    B_W,
    J_ACC,
    S_CURR_DT,
    S_DAMPING,
    S_GRAVITY,
    S_STAMP_U32,
    body_words,
    joint_words,
    space_stamps,
    space_words,
)
from nxtsim.sim.freesolver import free_tick, joint_constants, lay_drive, read_body, write_body

__all__ = ["TickRunner", "compiled_entry", "motor_plan", "run_motors", "run_ticks"]


@intrinsic
def _space_step(typingctx, function, space, dt):
    """Call ``cpSpaceStep(space, dt)`` through its address ``function`` (both integers)."""

    def codegen(context, builder, signature, args):
        fn, sp, step = args
        byte_ptr = ir.IntType(8).as_pointer()
        fnty = ir.FunctionType(ir.VoidType(), [byte_ptr, ir.DoubleType()])
        builder.call(builder.inttoptr(fn, fnty.as_pointer()), [builder.inttoptr(sp, byte_ptr), step])
        return context.get_dummy_value()

    return types.void(types.intp, types.intp, types.float64), codegen


@njit(cache=True)
def motor_plan(t, end, tick_ms, sub_ms, physics_ms, left, right, cm_per_deg, per_track, plan):
    """The motor ticks from ``t`` to ``end`` ms with the settings fixed, into the rows of ``plan``
    (the drive body's speed cm/s, spin rad/s, substeps each).

    ``left``, ``right``: each wheel's (target speed deg/s, time constant ms, speed now deg/s,
    angle deg). Each tick (to the next multiple of ``tick_ms``, or to ``end``) runs the exact
    first-order lag of :class:`~nxtsim.sim.devices.Motor`: the speed's mean over the tick moves
    the wheel and the drive body; the substeps of ``sub_ms`` that end in the tick are its
    physics, counted from ``physics_ms``. The same operations in the same order as Python's
    floats (tests/test_fastpath.py checks the two bit for bit, ``exp`` included).

    Returns (ticks, t, physics_ms, left speed, right speed, left angle, right angle) after them.
    """
    tgt_l, tau_l, sl, ang_l = left
    tgt_r, tau_r, sr, ang_r = right
    k = 0
    while t < end - 1e-9:
        dt = min(tick_ms - t % tick_ms, end - t)
        dl, dr = math.exp(-dt / tau_l), math.exp(-dt / tau_r)
        mean_l = tgt_l + (sl - tgt_l) * tau_l / dt * (1.0 - dl)
        mean_r = tgt_r + (sr - tgt_r) * tau_r / dt * (1.0 - dr)
        sl = tgt_l + (sl - tgt_l) * dl
        sr = tgt_r + (sr - tgt_r) * dr
        ang_l += mean_l * dt * 0.001
        ang_r += mean_r * dt * 0.001
        plan[k, 0] = 0.5 * (mean_l + mean_r) * cm_per_deg
        plan[k, 1] = (mean_r - mean_l) * cm_per_deg * per_track
        t += dt
        n = int((t - physics_ms) / sub_ms + 1e-9)  # the substeps this tick covers
        physics_ms += n * sub_ms
        plan[k, 2] = n
        k += 1
    return k, t, physics_ms, sl, sr, ang_l, ang_r


@njit(cache=True, error_model="numpy")
def _read_joints(left, right, caster):
    return (left[J_ACC], left[J_ACC + 1]), (right[J_ACC], right[J_ACC + 1]), (
        caster[J_ACC], caster[J_ACC + 1])  # fmt: skip


@njit(cache=True, error_model="numpy")
def _write_back(body, drive, left, right, caster, space, chassis, laid, accs, prev_dt):
    write_body(body, chassis)
    write_body(drive, laid)
    left[J_ACC], left[J_ACC + 1] = accs[0]
    right[J_ACC], right[J_ACC + 1] = accs[1]
    caster[J_ACC], caster[J_ACC + 1] = accs[2]
    space[S_CURR_DT] = prev_dt


@njit(cache=True, error_model="numpy")
def run_ticks(words, stamps, step, space_ptr, iterations, dt, plan, geometry, try_free, was_free,
              out):  # fmt: skip
    """Run every tick of ``plan`` (rows: speed cm/s, spin rad/s, substeps of ``dt`` s; from
    :func:`motor_plan`).

    ``words``: the ``cpBody`` words of the chassis, drive and static bodies, the ``cpPivotJoint``
    words of the left wheel, right wheel and caster, the ``cpSpace`` head; ``stamps``: the space
    head as uint32; ``step``, ``space_ptr``: the addresses of ``cpSpaceStep`` and the space;
    ``iterations``: the space's; ``geometry``: (outline, edges, reach, grid, frame) of
    :func:`~.freesolver.free_tick`; ``try_free``: False steps Chipmunk through every tick;
    ``was_free``: whether the last substep before ran free. ``out`` gets (ticks run free, 1 if
    the last substep ran free: nothing touches now). A tick shorter than a substep moves nothing
    and leaves that as it was.
    """
    body, drive, static, left, right, caster, space = words
    bodies = (
        (body[B_COG], body[B_COG + 1]), (body[B_M_INV], body[B_I_INV]),
        (drive[B_COG], drive[B_COG + 1]), (drive[B_M_INV], drive[B_I_INV]),
        ((static[B_TRANSFORM], static[B_TRANSFORM + 1], static[B_TRANSFORM + 2],
          static[B_TRANSFORM + 3]), (static[B_P], static[B_P + 1]),
         (static[B_COG], static[B_COG + 1]), (static[B_M_INV], static[B_I_INV]),
         (static[B_V], static[B_V + 1]), static[B_W]),
    )  # fmt: skip
    joints = (joint_constants(left, dt), joint_constants(right, dt), joint_constants(caster, dt))
    constants = (space[S_DAMPING] ** dt, (space[S_GRAVITY], space[S_GRAVITY + 1]), dt, iterations)
    chassis, laid = read_body(body), read_body(drive)
    accs, prev_dt = _read_joints(left, right, caster), space[S_CURR_DT]
    pending = free = 0  # substeps run free and not yet counted in Chipmunk's stamp; ticks run free
    last_free = was_free
    for k in range(plan.shape[0]):
        speed, spin, n = plan[k, 0], plan[k, 1], int(plan[k, 2])
        if try_free:
            short, chassis, laid, accs, prev_dt = free_tick(
                chassis, laid, accs, prev_dt, speed, spin, n, bodies, joints, constants, geometry
            )
            if short <= 0.0:
                pending += n
                free += 1
                last_free = last_free or n > 0
                continue
        if pending:
            _write_back(body, drive, left, right, caster, space, chassis, laid, accs, prev_dt)
            stamps[S_STAMP_U32] += pending
            pending = 0
        write_body(drive, lay_drive(chassis, laid, bodies[2], speed, spin))
        for _ in range(n):
            _space_step(step, space_ptr, dt)
        chassis, laid = read_body(body), read_body(drive)
        accs, prev_dt = _read_joints(left, right, caster), space[S_CURR_DT]
        last_free = last_free and n == 0
    if pending:
        _write_back(body, drive, left, right, caster, space, chassis, laid, accs, prev_dt)
        stamps[S_STAMP_U32] += pending
    out[0], out[1] = free, 1.0 if last_free else 0.0


@njit(cache=True, error_model="numpy")
def run_motors(fixed, addresses, words, stamps, geometry, plan, out, t, end, physics_ms, tgt_l,
               tau_l, sl, ang_l, tgt_r, tau_r, sr, ang_r, try_free, was_free):  # fmt: skip
    """:func:`motor_plan` from ``t`` to ``end`` ms, then :func:`run_ticks` through its ticks, in
    one compiled call: a run's fixed cost is one call, with its arguments unboxed once.

    ``fixed``: (tick ms, substep ms, cm per wheel degree, 1 / track cm, substep s);
    ``addresses``: (``cpSpaceStep``, the space, its iterations); the lags as in
    :func:`motor_plan` (each wheel's target deg/s, time constant ms, speed deg/s, angle deg);
    the rest as in :func:`run_ticks`. ``out`` gets (ticks, t, physics_ms, left speed, right
    speed, left angle, right angle, ticks run free, 1 if the last substep ran free).
    """
    count, t, physics_ms, sl, sr, ang_l, ang_r = motor_plan(
        t, end, fixed[0], fixed[1], physics_ms, (tgt_l, tau_l, sl, ang_l), (tgt_r, tau_r, sr, ang_r),
        fixed[2], fixed[3], plan,
    )  # fmt: skip
    run_ticks(words, stamps, addresses[0], addresses[1], addresses[2], fixed[4], plan[:count],
              geometry, try_free, was_free, out[7:])  # fmt: skip
    out[0], out[1], out[2], out[3], out[4], out[5], out[6] = count, t, physics_ms, sl, sr, ang_l, ang_r


def compiled_entry(function, *args):
    """The compiled version of the numba ``function`` for ``args`` (compiled or loaded now):
    called directly, it skips the dispatcher's typing of each argument (~0.5 us a call with
    tuples among them). Later calls must pass arguments of the same types."""
    function(*args)
    signature = tuple(function.typeof_pyval(a) for a in args)
    compiled = function.overloads.get(signature)
    return function if compiled is None else compiled.entry_point


class TickRunner:
    """:func:`run_ticks` bound to one world's Chipmunk structs, outline and clearance grid."""

    def __init__(self, space, body, drive, outline: tuple[np.ndarray, np.ndarray], cog, clearance):
        samples, edges = outline
        #: the farthest any outline sample (with its keep) is from the centre of gravity, cm
        self.reach_cm = float(np.max(np.hypot(samples[:, 0] - cog[0], samples[:, 1] - cog[1])
                                     + samples[:, 2]))  # fmt: skip
        self._geometry = (samples, edges, self.reach_cm, clearance.grid, clearance.frame)
        c_space = space._space
        self._bodies = (
            body_words(body._body), body_words(drive._body), body_words(space.static_body._body)
        )
        self._space, self._stamps = space_words(c_space), space_stamps(c_space)
        self._step = int(_ffi.cast("uintptr_t", _ffi.addressof(_cp, "cpSpaceStep")))
        self._space_ptr = int(_ffi.cast("uintptr_t", c_space))
        self._iterations = space.iterations
        self._words = None
        self._addresses = np.array([self._step, self._space_ptr, self._iterations], dtype=np.int64)
        self._entry = None  # run_motors' compiled entry (bind_motors)
        self._fixed = np.zeros(5)
        #: ``drive(plan, out, t, end, physics_ms, *left, *right, try_free, was_free)``:
        #: :func:`run_motors` bound to this world's constants, from :meth:`bind_motors` on
        self.drive: functools.partial | None = None

    def bind_joints(self, wheels, caster) -> None:
        """Use these joints (the world recreates them when the robot is placed)."""
        joints = tuple(joint_words(j._constraint) for j in (*wheels, caster))
        self._words = (*self._bodies, *joints, self._space)
        self._bind_drive()

    def bind_motors(self, fixed: np.ndarray, plan: np.ndarray, out: np.ndarray) -> None:
        """Compile (or load) :func:`run_motors` for :attr:`drive` with ``fixed`` (its first
        argument), running it on an empty run into ``plan`` and ``out``."""
        self._fixed = fixed
        self._entry = compiled_entry(
            run_motors, fixed, self._addresses, self._words, self._stamps, self._geometry, plan,
            out, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, True, False,
        )  # fmt: skip
        self._bind_drive()

    def _bind_drive(self) -> None:
        """:attr:`drive`: a partial (no Python frame of its own per call) of the compiled entry."""
        if self._entry is not None:
            self.drive = functools.partial(self._entry, self._fixed, self._addresses,
                                           self._words, self._stamps, self._geometry)  # fmt: skip
