"""The RXE loader: read and validate an executable that ``nbc`` compiled for the NXT.

The layout follows the LEGO MINDSTORMS NXT Executable File Specification and LEGO's firmware
(``c_cmd.c``, ``cCmdReadFileHeader``/``cCmdActivateProgram``): a 16-byte format string
(``MindstormsNXT``, NUL, a version word), eleven u16 header fields, then the dataspace table of
contents (4 bytes an entry), the defaults, the clump records (4 bytes each, then their dependents)
and the code as u16 words, each section aligned to 2 bytes. Every inconsistency is one
:class:`~nxtsim.errors.ProgramError` naming the file, the section and what is allowed.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

from nxtsim.errors import ProgramError

__all__ = ["TocEntry", "Clump", "Program", "load_rxe", "parse_rxe"]

FORMAT_STRING = b"MindstormsNXT"
FORMAT_STRING_SIZE = 16  # bytes, including the version word
HEADER_SIZE = FORMAT_STRING_SIZE + 11 * 2  # bytes
OLDEST_VERSION = 0x0004  # c_cmd.iom VM_OLDEST_COMPATIBLE_VERSION
NEWEST_MAJOR = 0x01  # the firmware's own major version (1.29)
CLUMP_RECORD_SIZE = 4  # bytes: fire count, dependent count, code start (u16)
NOT_A_CLUMP = 0xFF
POOL_MAX_SIZE = 32768  # bytes of RAM for clumps and dataspace (c_cmd.iom)
DOPE_VECTOR_SIZE = 10  # bytes: offset, element size, count, back link, link (u16 each)

# type codes (c_cmd.h)
TC_VOID, TC_UBYTE, TC_SBYTE, TC_UWORD, TC_SWORD, TC_ULONG, TC_SLONG = range(7)
TC_ARRAY, TC_CLUSTER, TC_MUTEX, TC_FLOAT = 7, 8, 9, 10
SCALAR_SIZE = {TC_UBYTE: 1, TC_SBYTE: 1, TC_UWORD: 2, TC_SWORD: 2, TC_ULONG: 4, TC_SLONG: 4,
               TC_FLOAT: 4, TC_MUTEX: 4, TC_ARRAY: 2}  # fmt: skip
SCALAR_FORMAT = {TC_UBYTE: "<B", TC_SBYTE: "<b", TC_UWORD: "<H", TC_SWORD: "<h",
                 TC_ULONG: "<I", TC_SLONG: "<i", TC_FLOAT: "<f"}  # fmt: skip
DEFAULT_DEFAULT = 1  # TOC flag: no default in the file, fill with zero


@dataclass(frozen=True)
class TocEntry:
    """One dataspace table-of-contents record: type code, flags, offset (or member count)."""

    type_code: int
    flags: int
    desc: int


@dataclass
class Clump:
    """A clump record: how many clumps must finish before it runs, who it starts, where it is."""

    fire_count: int
    dependents: list[int]
    code_start: int
    code_end: int = 0  # last word index of the clump's code


@dataclass
class Program:
    """A validated RXE: the TOC, the dataspace image, the clumps and the code words."""

    name: str
    version: int
    toc: list[TocEntry]
    dataspace: bytearray
    static_size: int
    dope_vector_offset: int
    clumps: list[Clump]
    code: list[int]
    file_size: int = 0


def load_rxe(path: str | Path) -> Program:
    """Read and validate the RXE file at ``path``."""
    p = Path(path)
    try:
        data = p.read_bytes()
    except OSError as exc:
        raise ProgramError(f"cannot read the program {p}: {exc.strerror or exc}") from None
    return parse_rxe(data, p.name)


def _u16(data: bytes, off: int) -> int:
    return data[off] | (data[off + 1] << 8)


def _align(off: int) -> int:
    return off + (off & 1)


class _Header(NamedTuple):
    """The eleven u16 words after the format string, in the file's order."""

    toc_count: int
    ds_size: int  # bytes of dataspace
    static_size: int  # bytes of it that the TOC lays out
    defaults_size: int  # bytes of the defaults stream
    dyn_defaults_offset: int  # bytes into the defaults stream
    dyn_defaults_size: int  # bytes
    mem_mgr_head: int
    mem_mgr_tail: int
    dope_vector_offset: int  # bytes into the dataspace
    clump_count: int
    code_count: int  # u16 words


class _Sections(NamedTuple):
    """Where each section starts (bytes into the file), and each clump's dependent count."""

    toc: int
    defaults: int
    clumps: int
    dependents: int
    code: int
    dep_counts: list[int]


def parse_rxe(data: bytes, name: str = "program.rxe") -> Program:
    """Validate the bytes of an RXE file and return its :class:`Program`.

    The file's sections in their order, each with its own check and message: the format string
    and version, the header, where the sections lie, the TOC, the clumps, the defaults.
    """
    where = f"{name}:"
    version = _check_format(data, where)
    head = _read_header(data, where)
    at = _find_sections(data, head, where)
    toc = [TocEntry(data[at.toc + 4 * i], data[at.toc + 4 * i + 1],
                    _u16(data, at.toc + 4 * i + 2)) for i in range(head.toc_count)]  # fmt: skip
    _check_toc(toc, head.ds_size, where)
    if head.ds_size + head.clump_count * 16 > POOL_MAX_SIZE:
        raise ProgramError(
            f"{where} dataspace of {head.ds_size} bytes does not fit the brick's "
            f"{POOL_MAX_SIZE}-byte memory pool"
        )
    code = list(struct.unpack_from(f"<{head.code_count}H", data, at.code))
    clumps = _read_clumps(data, at.clumps, at.dependents, at.dep_counts, head.code_count, where)
    dataspace = _initial_dataspace(toc, data, head, at.defaults, where)
    return Program(name, version, toc, dataspace, head.static_size, head.dope_vector_offset,
                   clumps, code, len(data))  # fmt: skip


def _check_format(data: bytes, where: str) -> int:
    """The header's length, the format string and a version firmware 1.29 runs; the version."""
    if len(data) < HEADER_SIZE:
        raise ProgramError(
            f"{where} truncated file: {len(data)} bytes, shorter than the {HEADER_SIZE}-byte "
            "RXE header (format string and 11 header words)"
        )
    if data[:13] != FORMAT_STRING or data[13] != 0:
        raise ProgramError(
            f"{where} wrong magic string {data[:14]!r}: an RXE file starts with "
            "b'MindstormsNXT\\x00' (is this an NXC source or another file type?)"
        )
    major, minor = data[14], data[15]
    if major > NEWEST_MAJOR or minor < (OLDEST_VERSION & 0xFF) and major == 0:
        raise ProgramError(
            f"{where} file format version {major}.{minor} is not one firmware 1.29 runs "
            f"(0.{OLDEST_VERSION & 0xFF} to {NEWEST_MAJOR}.x)"
        )
    return (major << 8) | minor


def _read_header(data: bytes, where: str) -> _Header:
    head = _Header._make(struct.unpack_from("<11H", data, FORMAT_STRING_SIZE))
    if head.clump_count == 0 or head.clump_count >= NOT_A_CLUMP:
        raise ProgramError(f"{where} bad clump count {head.clump_count}: allowed 1..254")
    if head.code_count == 0:
        raise ProgramError(f"{where} no code (code word count 0)")
    return head


def _find_sections(data: bytes, head: _Header, where: str) -> _Sections:
    """The sections' offsets, each aligned to 2 bytes; the file must end where the code ends."""
    toc_off = _align(HEADER_SIZE)
    defaults_off = _align(toc_off + 4 * head.toc_count)
    clumps_off = _align(defaults_off + head.defaults_size)
    deps_off = clumps_off + CLUMP_RECORD_SIZE * head.clump_count
    if deps_off > len(data):
        raise ProgramError(
            f"{where} truncated file: {len(data)} bytes, but the header declares "
            f"{head.toc_count} TOC entries, {head.defaults_size} bytes of defaults and "
            f"{head.clump_count} clumps, which end at byte {deps_off}"
        )
    dep_counts = [data[clumps_off + 4 * i + 1] for i in range(head.clump_count)]
    code_off = _align(deps_off + sum(dep_counts))
    expected = code_off + 2 * head.code_count
    if len(data) < expected:
        raise ProgramError(
            f"{where} truncated file: {len(data)} bytes, the header's sections and "
            f"{head.code_count} code words need {expected}"
        )
    if len(data) != expected:
        raise ProgramError(
            f"{where} file size {len(data)} does not match its header (sections end at byte "
            f"{expected}): not a valid RXE"
        )
    return _Sections(toc_off, defaults_off, clumps_off, deps_off, code_off, dep_counts)


def _initial_dataspace(toc, data: bytes, head: _Header, defaults_off: int, where: str) -> bytearray:
    """The dataspace image: the static defaults inflated, then the dynamic ones copied after."""
    dataspace = bytearray(max(head.ds_size, head.static_size + head.dyn_defaults_size))
    end = _inflate_defaults(toc, data, defaults_off, dataspace, where)
    dyn_off, dyn_size = head.dyn_defaults_offset, head.dyn_defaults_size
    if end != dyn_off or dyn_off + dyn_size != head.defaults_size:
        raise ProgramError(
            f"{where} bad defaults: static defaults end at byte {end}, the header puts dynamic "
            f"defaults at {dyn_off} (+{dyn_size} of {head.defaults_size})"
        )
    dyn = data[defaults_off + dyn_off : defaults_off + dyn_off + dyn_size]
    dataspace[head.static_size : head.static_size + dyn_size] = dyn
    return dataspace


def _check_toc(toc: list[TocEntry], ds_size: int, where: str) -> None:
    """Every type code valid, every scalar inside the dataspace, arrays and clusters complete."""
    n = len(toc)
    for i, e in enumerate(toc):
        if e.type_code == TC_VOID or e.type_code > TC_FLOAT:
            raise ProgramError(
                f"{where} bad TOC entry {i}: type code {e.type_code} (allowed 1..10: "
                "ubyte, sbyte, uword, sword, ulong, slong, array, cluster, mutex, float)"
            )
        if e.type_code == TC_ARRAY and i + 1 >= n:
            raise ProgramError(f"{where} bad TOC entry {i}: an array with no element type after it")
        if e.type_code == TC_CLUSTER and i + e.desc >= n:
            raise ProgramError(
                f"{where} bad TOC entry {i}: a cluster of {e.desc} members runs past the "
                f"{n} entries"
            )
    for i in top_level_ids(toc):
        e = toc[i]
        if e.type_code != TC_CLUSTER and e.desc + SCALAR_SIZE[e.type_code] > ds_size:
            raise ProgramError(
                f"{where} bad TOC entry {i}: offset {e.desc} lies outside the "
                f"{ds_size}-byte dataspace"
            )


def next_id(toc: list[TocEntry], i: int) -> int:
    """The id after entry ``i`` and its sub-entries (firmware ``cCmdNextDSElement``)."""
    tc = toc[i].type_code
    j = i + 1
    if tc == TC_ARRAY:
        return next_id(toc, j) if j < len(toc) else j
    if tc == TC_CLUSTER:
        for _ in range(toc[i].desc):
            if j >= len(toc):
                return j
            j = next_id(toc, j)
    return j


def top_level_ids(toc: list[TocEntry]) -> list[int]:
    """Ids of entries that instructions can address: top-level and (nested) cluster members."""
    out: list[int] = []

    def walk(i: int) -> int:
        out.append(i)
        if toc[i].type_code == TC_CLUSTER:
            j = i + 1
            for _ in range(toc[i].desc):
                j = walk(j)
            return j
        return next_id(toc, i)

    i = 0
    while i < len(toc):
        i = walk(i)
    return out


def _read_clumps(data, clumps_off, deps_off, dep_counts, code_count, where) -> list[Clump]:
    clumps = []
    cursor = deps_off
    count = len(dep_counts)
    for i in range(count):
        rec = clumps_off + 4 * i
        deps = list(data[cursor : cursor + dep_counts[i]])
        cursor += dep_counts[i]
        bad = [d for d in deps if d >= count]
        if bad:
            raise ProgramError(
                f"{where} clump {i} starts clump {bad[0]}, but there are only {count} clumps"
            )
        start = _u16(data, rec + 2)
        if start >= code_count:
            raise ProgramError(
                f"{where} clump {i} starts at code word {start}, past the {code_count} words"
            )
        clumps.append(Clump(data[rec], deps, start))
    for i, c in enumerate(clumps):
        c.code_end = (clumps[i + 1].code_start if i + 1 < count else code_count) - 1
        if c.code_end < c.code_start:
            raise ProgramError(f"{where} clump {i} has no code (starts at word {c.code_start})")
    if all(c.fire_count for c in clumps):
        raise ProgramError(f"{where} no clump can start: every clump waits for another")
    return clumps


def _inflate_defaults(toc, data, defaults_off, dataspace, where) -> int:
    """Fill the static dataspace from the defaults stream; returns the bytes consumed."""
    pos = 0

    def inflate(i: int) -> None:
        nonlocal pos
        e = toc[i]
        if e.type_code == TC_CLUSTER:
            j = i + 1
            for _ in range(e.desc):
                inflate(j)
                j = next_id(toc, j)
            return
        size = SCALAR_SIZE[e.type_code]
        if e.flags & DEFAULT_DEFAULT:
            dataspace[e.desc : e.desc + size] = bytes(size)
            return
        start = defaults_off + pos
        if start + size > len(data):
            raise ProgramError(f"{where} truncated defaults for TOC entry {i}")
        dataspace[e.desc : e.desc + size] = data[start : start + size]
        pos += size

    i = 0
    while i < len(toc):
        inflate(i)
        i = next_id(toc, i)
    return pos
