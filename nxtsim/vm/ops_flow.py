"""Control-flow and scheduling opcodes: jumps, branches, clumps, mutexes, subroutines, time.

The firmware's queue discipline (``c_cmd.c``): the running clump is the head of the run queue;
SUBCALL parks the caller and queues the callee, SUBRET queues the caller back; ACQUIRE of a held
mutex parks the clump on the mutex's queue, RELEASE hands the mutex to the first waiter; WAIT puts
the clump to rest until ``tick + ms`` (0 ms yields); FINCLUMP schedules a range of the clump's
dependents (Precedes), FINCLUMPIMMED one clump (ExitTo); STOP ends the program.

A closure returns the next pc, or :data:`EVENT` after setting ``vm.event`` and ``vm.resume_pc``.
Each opcode has a builder, found in the table ``_BUILDERS``, that returns its closure.
"""

from __future__ import annotations

from nxtsim.vm.dataspace import store, to_int
from nxtsim.vm.ops_math import COMPARATORS, M32
from nxtsim.vm.rxe import TC_FLOAT

__all__ = ["build_flow_op", "EVENT", "EV_SUSPEND", "EV_DONE", "EV_ROTATE", "EV_STOP"]

EVENT = -1
EV_SUSPEND, EV_DONE, EV_ROTATE, EV_STOP = 1, 2, 3, 4
NOT_A_DS_ID = 0xFFFF
OP_JMP, OP_BRCMP, OP_BRTST, OP_STOP = 0x25, 0x26, 0x27, 0x29
OP_FINCLUMP, OP_FINCLUMPIMMED, OP_ACQUIRE, OP_RELEASE = 0x2A, 0x2B, 0x2C, 0x2D
OP_SUBCALL, OP_SUBRET, OP_WAIT, OP_GETTICK = 0x2E, 0x2F, 0x34, 0x35


def _signed16(x: int) -> int:
    return x - 0x10000 if x & 0x8000 else x


def build_flow_op(vm, op: int, cc: int, args: list[int], pc: int, nxt: int):
    """The closure of one control-flow opcode at word ``pc``, or None if it is not one (see
    ``_BUILDERS``)."""
    build = _BUILDERS.get(op)
    return None if build is None else build(vm, cc, args, pc, nxt)


# Each builder takes the machine, the comparison code, the instruction's arguments, its word and
# the next pc, and returns the opcode's closure.


def _jmp(vm, cc: int, args: list[int], pc: int, nxt: int):
    target = pc + _signed16(args[0])

    def jmp():
        return target

    return jmp


def _brcmp(vm, cc: int, args: list[int], pc: int, nxt: int):
    """BRCMP cc, offset, a, b: aggregates compared element by element, floats as integers."""
    target, a, b = pc + _signed16(args[0]), args[1], args[2]
    ds = vm.ds
    V, kind = ds.values, ds.kind
    cmp = COMPARATORS[cc]
    ka, kb = kind[a], kind[b]
    if ka in (7, 8) or kb in (7, 8):
        from nxtsim.vm.ops_math import compare_values

        def brcmp_agg():
            return target if compare_values(ds, cc, a, ds.get(a), b, ds.get(b)) else nxt

        return brcmp_agg
    if ka == TC_FLOAT or kb == TC_FLOAT:
        unsigned = (ka & 1) or (kb & 1)

        def brcmp_float():
            x = to_int(V[a]) if ka == TC_FLOAT else V[a]
            y = to_int(V[b]) if kb == TC_FLOAT else V[b]
            if unsigned:
                x, y = x & M32, y & M32
            return target if cmp(x, y) else nxt

        return brcmp_float
    if (ka & 1) == (kb & 1):

        def brcmp():
            return target if cmp(V[a], V[b]) else nxt

        return brcmp

    def brcmp_mixed():
        return target if cmp(V[a] & M32, V[b] & M32) else nxt

    return brcmp_mixed


def _brtst(vm, cc: int, args: list[int], pc: int, nxt: int):
    """BRTST cc, offset, s: ``s`` against 0 (no operand: 0 against 0)."""
    target, s = pc + _signed16(args[0]), args[1]
    V, kind = vm.ds.values, vm.ds.kind
    cmp = COMPARATORS[cc]
    if s == NOT_A_DS_ID:  # no operand: 0 against 0, a jump for EQ, LTEQ and GTEQ
        taken = target if cmp(0, 0) else nxt

        def brtst_none():
            return taken

        return brtst_none
    ks = kind[s]
    if ks == 5:  # an ulong is read as a signed long

        def brtst_ulong():
            x = V[s]
            return target if cmp(x - 0x100000000 if x & 0x80000000 else x, 0) else nxt

        return brtst_ulong
    if ks == TC_FLOAT:

        def brtst_float():
            return target if cmp(to_int(V[s]), 0) else nxt

        return brtst_float

    def brtst():
        return target if cmp(V[s], 0) else nxt

    return brtst


def _gettick(vm, cc: int, args: list[int], pc: int, nxt: int):
    d = args[0]
    V = vm.ds.values
    kd = vm.ds.kind[d]

    def gettick():
        V[d] = store(kd, vm.tick_now())
        return nxt

    return gettick


def _wait(vm, cc: int, args: list[int], pc: int, nxt: int):
    """WAIT d, s: rest ``s`` ms (0 or absent: yield); ``d`` gets the tick count."""
    d, s = args[0], args[1]
    V, kind = vm.ds.values, vm.ds.kind

    def wait():
        ms = 0 if s == NOT_A_DS_ID else V[s]
        if kind[s if s != NOT_A_DS_ID else 0] == TC_FLOAT and s != NOT_A_DS_ID:
            ms = to_int(ms)
        ms &= M32
        if d != NOT_A_DS_ID:
            V[d] = store(kind[d], vm.tick_now())
        vm.resume_pc = nxt
        if ms == 0:
            vm.event = EV_ROTATE
        else:
            vm.sleep_head(ms)
            vm.event = EV_SUSPEND
        return EVENT

    return wait


def _stop(vm, cc: int, args: list[int], pc: int, nxt: int):
    """STOP s: ends the program when ``s`` is absent or positive."""
    s = args[0]
    V = vm.ds.values

    def stop():
        if s == NOT_A_DS_ID or V[s] > 0:
            vm.event = EV_STOP
            vm.resume_pc = nxt
            return EVENT
        return nxt

    return stop


def _acquire(vm, cc: int, args: list[int], pc: int, nxt: int):
    mutex = vm.ds.values[args[0]]
    runq = vm.runq

    def acquire():
        if mutex.owner is None:
            mutex.owner = runq[0]
            return nxt
        mutex.waiting.append(runq.pop(0))
        vm.event, vm.resume_pc = EV_SUSPEND, nxt
        return EVENT

    return acquire


def _release(vm, cc: int, args: list[int], pc: int, nxt: int):
    mutex = vm.ds.values[args[0]]
    runq = vm.runq

    def release():
        if mutex.waiting:
            mutex.owner = mutex.waiting.pop(0)
            runq.append(mutex.owner)
        else:
            mutex.owner = None
        return nxt

    return release


def _subcall(vm, cc: int, args: list[int], pc: int, nxt: int):
    callee, caller_var = args
    V = vm.ds.values
    kd = vm.ds.kind[caller_var]
    runq = vm.runq

    def subcall():
        V[caller_var] = store(kd, runq.pop(0))
        runq.append(callee)
        vm.event, vm.resume_pc = EV_SUSPEND, nxt
        return EVENT

    return subcall


def _subret(vm, cc: int, args: list[int], pc: int, nxt: int):
    caller_var = args[0]
    V = vm.ds.values
    runq = vm.runq

    def subret():
        runq.pop(0)
        runq.append(V[caller_var])
        vm.event, vm.resume_pc = EV_DONE, nxt
        return EVENT

    return subret


def _finclump(vm, cc: int, args: list[int], pc: int, nxt: int):
    """FINCLUMP first, last: schedules dependents first..last (-1, -1: none)."""
    first, last = _signed16(args[0]), _signed16(args[1])
    runq = vm.runq

    def finclump():
        me = runq.pop(0)
        if first != -1 or last != -1:
            deps = vm.clumps[me].dependents
            for k in range(first, last + 1):
                vm.schedule(deps[k])
        vm.event, vm.resume_pc = EV_DONE, nxt
        return EVENT

    return finclump


def _finclumpimmed(vm, cc: int, args: list[int], pc: int, nxt: int):
    target = args[0]
    runq = vm.runq

    def finclumpimmed():
        runq.pop(0)
        vm.schedule(target)
        vm.event, vm.resume_pc = EV_DONE, nxt
        return EVENT

    return finclumpimmed


_BUILDERS = {
    OP_JMP: _jmp,
    OP_BRCMP: _brcmp,
    OP_BRTST: _brtst,
    OP_GETTICK: _gettick,
    OP_WAIT: _wait,
    OP_STOP: _stop,
    OP_ACQUIRE: _acquire,
    OP_RELEASE: _release,
    OP_SUBCALL: _subcall,
    OP_SUBRET: _subret,
    OP_FINCLUMP: _finclump,
    OP_FINCLUMPIMMED: _finclumpimmed,
}
