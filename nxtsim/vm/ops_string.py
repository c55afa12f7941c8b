"""String opcodes: concatenation, subsets, numbers and byte arrays to strings and back, values
flattened to strings and back (``c_cmd.c``: ``cCmdInterpOther``, ``cCmdInterpUnop2``).

A string is a ubyte array ending in its NUL, as on the brick. STRSUBSET clips to the string;
NUMTOSTRING writes as the firmware's ``sprintf`` does, STRINGTONUM reads as its ``sscanf`` ``%f``.
The builders take what :func:`~nxtsim.vm.ops_data.build_data_op`'s take.
"""

from __future__ import annotations

import re

from nxtsim.vm.dataspace import f32, flat_size, store
from nxtsim.vm.ops_data import NOT_A_DS_ID, index_value
from nxtsim.vm.rxe import TC_FLOAT

__all__ = ["build_string_op", "number_text"]

OP_FLATTEN, OP_UNFLATTEN, OP_NUMTOSTRING, OP_STRINGTONUM = 0x1D, 0x1E, 0x1F, 0x20
OP_STRCAT, OP_STRSUBSET, OP_STRTOBYTEARR, OP_BYTEARRTOSTR = 0x21, 0x22, 0x23, 0x24
_FLOAT_RE = re.compile(rb"\s*[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?")


def build_string_op(vm, op: int, args: list[int], nxt: int, where: str):
    """The closure of one string opcode, or None if ``op`` is not one of them (see ``_BUILDERS``)."""
    build = _BUILDERS.get(op)
    return None if build is None else build(vm.ds, args, nxt, where)


def number_text(value, tc: int) -> bytes:
    """What NUMTOSTRING writes for ``value`` of type ``tc`` (without the NUL)."""
    if tc != TC_FLOAT:
        return str(int(value)).encode()
    x = float(value)
    if x > 9999999999999.99 or x < -999999999999.99:
        return b"%.6g" % x
    text = b"%.2f" % x
    if text.endswith(b"00"):
        return b"%.0f" % x
    if text.endswith(b"0"):
        return b"%.1f" % x
    return text


def _string(v: list) -> bytes:
    """The bytes of a string value up to its NUL."""
    b = bytes(v)
    n = b.find(0)
    return b if n < 0 else b[:n]


def _strcat(ds, args: list[int], nxt: int, where: str):
    """STRCAT d, s...: each string up to its NUL, one NUL at the end."""
    d, srcs = args[0], args[1:]
    V = ds.values

    def strcat():
        out = []
        for s in srcs:
            v = V[s]
            try:
                out += v[: v.index(0)]
            except ValueError:
                out += v
        out.append(0)
        V[d] = out
        return nxt

    return strcat


def _numtostring(ds, args: list[int], nxt: int, where: str):
    d, s = args
    V = ds.values
    ks = ds.kind[s]

    def numtostring():
        V[d] = list(number_text(V[s], ks)) + [0]
        return nxt

    return numtostring


def _strsubset(ds, args: list[int], nxt: int, where: str):
    """STRSUBSET d, a, i, n: clipped to the string (n absent: to its end), NUL-terminated."""
    d, a, i, n = args
    V, kind = ds.values, ds.kind

    def strsubset():
        text = V[a][:-1] if V[a] else []
        k = index_value(V, kind, i)
        length = index_value(V, kind, n) if n != NOT_A_DS_ID else len(text) - k
        V[d] = (text[k : k + length] if k <= len(text) else []) + [0]
        return nxt

    return strsubset


def _strtobytearr(ds, args: list[int], nxt: int, where: str):
    d, s = args
    V = ds.values

    def strtobytearr():
        if V[s]:
            V[d] = ds.convert(d, V[s][:-1])
        return nxt

    return strtobytearr


def _bytearrtostr(ds, args: list[int], nxt: int, where: str):
    d, s = args
    V = ds.values

    def bytearrtostr():
        V[d] = [x & 0xFF for x in V[s]] + [0]
        return nxt

    return bytearrtostr


def _flatten(ds, args: list[int], nxt: int, where: str):
    d, s = args
    V = ds.values

    def flatten():
        V[d] = list(ds.flatten(s, ds.get(s))) + [0]
        return nxt

    return flatten


def _unflatten(ds, args: list[int], nxt: int, where: str):
    """UNFLATTEN d, err, s, shape: err 1 when the string's size is not the shape's."""
    d, err, s, shape = args
    V = ds.values

    def unflatten():
        ds.put(d, ds.get(shape))
        data = bytes(V[s][:-1])
        if len(data) == flat_size(ds, shape, ds.get(shape)):
            ds.put(d, ds.unflatten(d, ds.get(d), data)[0])
            V[err] = 0
        else:
            V[err] = 1
        return nxt

    return unflatten


def _stringtonum(ds, args: list[int], nxt: int, where: str):
    """STRINGTONUM dest, offsetpast, src, offset, default (sscanf ``%f`` semantics)."""
    V, kind = ds.values, ds.kind
    d, past, s, off, default = args

    def stringtonum():
        text = _string(V[s])
        k = index_value(V, kind, off)
        m = _FLOAT_RE.match(text, k)
        if m:
            value, end = float(m.group(0)), m.end(1)
        else:
            value = float(V[default]) if default != NOT_A_DS_ID else 0.0
            end = 0
        V[d] = store(kind[d], f32(value) if kind[d] == TC_FLOAT else value)
        if past != NOT_A_DS_ID:
            V[past] = store(kind[past], end)
        return nxt

    return stringtonum


_BUILDERS = {
    OP_STRCAT: _strcat,
    OP_NUMTOSTRING: _numtostring,
    OP_STRSUBSET: _strsubset,
    OP_STRTOBYTEARR: _strtobytearr,
    OP_BYTEARRTOSTR: _bytearrtostr,
    OP_FLATTEN: _flatten,
    OP_UNFLATTEN: _unflatten,
    OP_STRINGTONUM: _stringtonum,
}
