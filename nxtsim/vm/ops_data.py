"""Data opcodes: moves and arrays (``c_cmd.c``: ``cCmdMove``, ``cCmdInterpOther``); the string
opcodes are in :mod:`nxtsim.vm.ops_string`.

INDEX past the end stops the program with the firmware's ERR_ARG; REPLACE past the end does
nothing; ARRSUBSET clips; ARRINIT larger than the brick's memory pool stops the program with
ERR_MEM. Each opcode has a builder, found in the table ``_BUILDERS``, that returns its closure.
"""

from __future__ import annotations

from nxtsim.errors import ProgramError
from nxtsim.vm.dataspace import WRAP, flat_size, store, to_int
from nxtsim.vm.rxe import POOL_MAX_SIZE, TC_ARRAY, TC_CLUSTER, TC_FLOAT

__all__ = ["build_data_op", "index_value", "NOT_A_DS_ID"]

NOT_A_DS_ID = 0xFFFF
OP_INDEX, OP_REPLACE, OP_ARRSIZE, OP_ARRBUILD, OP_ARRSUBSET = 0x15, 0x16, 0x17, 0x18, 0x19
OP_ARRINIT, OP_MOV, OP_SET = 0x1A, 0x1B, 0x1C


def index_value(V, kind, i: int) -> int:
    """An index or count argument as the firmware reads it: u32 (a float rounded), 0 if left out."""
    if i == NOT_A_DS_ID:
        return 0
    v = V[i]
    return to_int(v) & 0xFFFFFFFF if kind[i] == TC_FLOAT else v & 0xFFFFFFFF


def build_data_op(vm, op: int, args: list[int], nxt: int, where: str):
    """The closure of one data opcode, or None if ``op`` is not one of them (see ``_BUILDERS``)."""
    build = _BUILDERS.get(op)
    return None if build is None else build(vm.ds, args, nxt, where)


# Each builder takes the dataspace, the instruction's arguments, the next pc and where the
# instruction is (for messages), and returns the opcode's closure, which returns the next pc.


def _mov(ds, args: list[int], nxt: int, where: str):
    """MOV d, s: same-type scalars and arrays of scalars fast, everything else converted."""
    d, s = args
    V, kind = ds.values, ds.kind
    kd, ks = kind[d], kind[s]
    if kd == ks and 0 < kd <= 6 or kd == ks == TC_FLOAT:

        def mov():
            V[d] = V[s]
            return nxt

        return mov
    if 0 < kd <= 6 and 0 < ks <= 6:
        bias, mask = WRAP[kd]

        def mov_int():
            V[d] = ((V[s] + bias) & mask) - bias
            return nxt

        return mov_int
    if kd == ks == TC_ARRAY and kind[d + 1] == kind[s + 1] and 0 < kind[d + 1] <= 6:

        def mov_array():
            V[d] = V[s][:]
            return nxt

        return mov_array
    if kd not in (TC_ARRAY, TC_CLUSTER) and ks not in (TC_ARRAY, TC_CLUSTER):

        def mov_conv():
            V[d] = store(kd, V[s])
            return nxt

        return mov_conv

    def mov_poly():
        ds.put(d, ds.get(s))
        return nxt

    return mov_poly


def _set(ds, args: list[int], nxt: int, where: str):
    """SET d, imm: the immediate word, zero-extended (``cCmdSetScalarValFromDataArg``)."""
    d, imm = args
    V = ds.values
    value = store(ds.kind[d], imm)

    def set_():
        V[d] = value
        return nxt

    return set_


def _index(ds, args: list[int], nxt: int, where: str):
    """INDEX d, a, i: past the end stops the program (ERR_ARG)."""
    d, a, i = args
    V, kind = ds.values, ds.kind
    mov = ds.put if kind[d] == TC_CLUSTER else None

    def index():
        arr = V[a]
        k = index_value(V, kind, i)
        if k >= len(arr):
            raise ProgramError(
                f"{where}: index {k} out of range for an array of {len(arr)} elements; the "
                "firmware stops the program here (ERR_ARG, -1)"
            )
        if mov is not None:
            mov(d, arr[k])
        else:
            V[d] = ds.convert(d, arr[k]) if kind[d] == TC_ARRAY else store(kind[d], arr[k])
        return nxt

    return index


def _replace(ds, args: list[int], nxt: int, where: str):
    """REPLACE d, a, i, v: past the end does nothing."""
    d, a, i, v = args
    V, kind = ds.values, ds.kind
    e = d + 1
    # one element when the value has the element's type, else the elements of an array value;
    # LEGO 1.29 tests only "is the value an array", which for an array of arrays writes nothing
    many = kind[v] == TC_ARRAY and not _same_type(ds, e, v)

    def replace():
        arr = ds.convert(d, V[a]) if d != a else V[d]
        k = index_value(V, kind, i)
        if k < len(arr):
            if many:
                src = V[v]
                for j in range(min(len(arr) - k, len(src))):
                    arr[k + j] = (
                        ds.convert(e, src[j])
                        if kind[e] in (TC_ARRAY, TC_CLUSTER)
                        else store(kind[e], src[j])
                    )
            else:
                arr[k] = (
                    ds.convert(e, ds.get(v))
                    if kind[e] in (TC_ARRAY, TC_CLUSTER)
                    else store(kind[e], V[v])
                )
        V[d] = arr
        return nxt

    return replace


def _arrsize(ds, args: list[int], nxt: int, where: str):
    d, a = args
    V, kind = ds.values, ds.kind

    def arrsize():
        V[d] = store(kind[d], len(V[a]))
        return nxt

    return arrsize


def _arrinit(ds, args: list[int], nxt: int, where: str):
    """ARRINIT d, elem, n: larger than the brick's memory pool stops the program (ERR_MEM)."""
    d, elem, n = args
    V, kind = ds.values, ds.kind
    size = max(1, flat_size(ds, d + 1, None))

    def arrinit():
        count = index_value(V, kind, n) & 0xFFFF
        if count * size > POOL_MAX_SIZE:
            raise ProgramError(
                f"{where}: ARRINIT of {count} elements ({count * size} bytes) does not fit the "
                f"brick's {POOL_MAX_SIZE}-byte memory pool (ERR_MEM)"
            )
        one = ds.convert(d + 1, ds.get(elem))
        if isinstance(one, list):
            V[d] = [ds.convert(d + 1, one) for _ in range(count)]
        else:
            V[d] = [one] * count
        return nxt

    return arrinit


def _arrbuild(ds, args: list[int], nxt: int, where: str):
    """ARRBUILD d, s...: arrays of the result's type are spliced in, anything else appended."""
    d, srcs = args[0], args[1:]
    V, kind = ds.values, ds.kind

    def arrbuild():
        out = []
        for s in srcs:
            if kind[s] == TC_ARRAY and _same_type(ds, d, s):
                out.extend(ds.convert(d, V[s]))
            else:
                out.append(ds.convert(d + 1, ds.get(s)))
        V[d] = out
        return nxt

    return arrbuild


def _arrsubset(ds, args: list[int], nxt: int, where: str):
    """ARRSUBSET d, a, i, n: clipped to the array (n absent: to its end)."""
    d, a, i, n = args
    V, kind = ds.values, ds.kind

    def arrsubset():
        arr = V[a]
        k = index_value(V, kind, i)
        length = index_value(V, kind, n) if n != NOT_A_DS_ID else len(arr) - k
        V[d] = ds.convert(d, arr[k : k + length]) if k <= len(arr) else []
        return nxt

    return arrsubset


def _same_type(ds, a: int, b: int) -> bool:
    """Entries ``a`` and ``b`` have the same type tree (``cCmdCompareDSType``)."""
    ka, kb = ds.kind[a], ds.kind[b]
    if ka != kb:
        return False
    if ka == TC_ARRAY:
        return _same_type(ds, a + 1, b + 1)
    if ka == TC_CLUSTER:
        ma, mb = ds.members[a], ds.members[b]
        return len(ma) == len(mb) and all(_same_type(ds, x, y) for x, y in zip(ma, mb, strict=True))
    return True


_BUILDERS = {
    OP_MOV: _mov,
    OP_SET: _set,
    OP_INDEX: _index,
    OP_REPLACE: _replace,
    OP_ARRSIZE: _arrsize,
    OP_ARRINIT: _arrinit,
    OP_ARRBUILD: _arrbuild,
    OP_ARRSUBSET: _arrsubset,
}
