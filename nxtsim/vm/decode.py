"""Decode the code words once at load time into one Python closure per instruction.

The instruction word (``c_cmd.h``): bits 15-12 the size in bytes (0xE: the size is in the next
word), bit 11 the short form, bits 10-8 the comparison code (or the short opcode), bits 7-0 the
opcode. Short forms (``c_cmd_bytecodes.h``): MOV, ACQUIRE, RELEASE, SUBCALL with a signed byte
argument. Every argument and every jump is checked here, so the dispatch loop
(:mod:`nxtsim.vm.machine`) does no checking: each closure returns the next pc.
"""

from __future__ import annotations

from nxtsim.errors import ProgramError
from nxtsim.vm.ops_data import build_data_op
from nxtsim.vm.ops_flow import build_flow_op
from nxtsim.vm.ops_io import build_io_op
from nxtsim.vm.ops_math import BINOPS, build_binop, build_cmp, build_tst, build_unop
from nxtsim.vm.ops_string import build_string_op
from nxtsim.vm.rxe import TC_ARRAY, TC_MUTEX

__all__ = ["decode_program", "OPCODE_NAMES"]

NOT_A_DS_ID = 0xFFFF
VAR_SIZE = 0xE

#: standard opcodes 0x00-0x37 (names as NBC spells them); None: not implemented by firmware 1.29
OPCODE_NAMES = {
    0x00: "add", 0x01: "sub", 0x02: "neg", 0x03: "mul", 0x04: "div", 0x05: "mod", 0x06: "and",
    0x07: "or", 0x08: "xor", 0x09: "not", 0x0A: "cmnt", 0x0B: "lsl", 0x0C: "lsr", 0x0D: "asl",
    0x0E: "asr", 0x0F: "rotl", 0x10: "rotr", 0x11: "cmp", 0x12: "tst", 0x13: "cmpset",
    0x14: "tstset", 0x15: "index", 0x16: "replace", 0x17: "arrsize", 0x18: "arrbuild",
    0x19: "arrsubset", 0x1A: "arrinit", 0x1B: "mov", 0x1C: "set", 0x1D: "flatten",
    0x1E: "unflatten", 0x1F: "numtostr", 0x20: "strtonum", 0x21: "strcat", 0x22: "strsubset",
    0x23: "strtoarr", 0x24: "arrtostr", 0x25: "jmp", 0x26: "brcmp", 0x27: "brtst",
    0x28: "syscall", 0x29: "stop", 0x2A: "exit", 0x2B: "exitto", 0x2C: "acquire",
    0x2D: "release", 0x2E: "subcall", 0x2F: "subret", 0x30: "setin", 0x31: "setout",
    0x32: "getin", 0x33: "getout", 0x34: "wait", 0x35: "gettick", 0x36: "sqrt", 0x37: "abs",
}  # fmt: skip
UNIMPLEMENTED = {0x0A, 0x0B, 0x0C, 0x0D, 0x0E, 0x0F, 0x10, 0x13, 0x14}
#: NBC's enhanced-firmware opcodes (-EF builds), named for the error message
ENHANCED_NAMES = {
    0x64: "waiti", 0x65: "waitv", 0x66: "sign", 0x67: "stopthread", 0x68: "start",
    0x69: "priority", 0x6A: "fmtnum", 0x6B: "arrop", 0x6C: "acos", 0x6D: "asin", 0x6E: "atan",
    0x6F: "ceil", 0x70: "exp", 0x71: "floor", 0x72: "tan", 0x73: "tanh", 0x74: "cos",
    0x75: "cosh", 0x76: "log", 0x77: "log10", 0x78: "sin", 0x79: "sinh", 0x7A: "trunc",
    0x7B: "frac", 0x7C: "atan2", 0x7D: "pow", 0x7E: "muldiv",
}  # fmt: skip
#: argument kinds per opcode: d dataspace id, n id or NOT_A_DS_ID, i immediate, o jump offset,
#: c clump id, m mutex id, * any number of ids (variable-size instructions)
ARG_KINDS = {
    0x00: "ddd", 0x01: "ddd", 0x02: "dd", 0x03: "ddd", 0x04: "ddd", 0x05: "ddd", 0x06: "ddd",
    0x07: "ddd", 0x08: "ddd", 0x09: "dd", 0x11: "ddd", 0x12: "dd", 0x15: "ddn", 0x16: "ddnd",
    0x17: "dd", 0x18: "*", 0x19: "ddnn", 0x1A: "ddn", 0x1B: "dd", 0x1C: "di", 0x1D: "dd",
    0x1E: "dddd", 0x1F: "dd", 0x20: "dndnn", 0x21: "*", 0x22: "ddnn", 0x23: "dd", 0x24: "dd",
    0x25: "o", 0x26: "odd", 0x27: "on", 0x28: "id", 0x29: "n", 0x2A: "ii", 0x2B: "c",
    0x2C: "m", 0x2D: "m", 0x2E: "cd", 0x2F: "d", 0x30: "ddi", 0x31: "*", 0x32: "ddi",
    0x33: "ddi", 0x34: "nn", 0x35: "d", 0x36: "dd", 0x37: "dd",
}  # fmt: skip
SHORT_OPS = {0: 0x1B, 1: 0x2C, 2: 0x2D, 3: 0x2E}  # short form -> MOV, ACQUIRE, RELEASE, SUBCALL


def decode_program(vm) -> list:
    """One closure per instruction start (None elsewhere), plus one fall-off guard per clump."""
    prog = vm.prog
    code = prog.code
    ops: list = [None] * (len(code) + len(prog.clumps))
    for ci, clump in enumerate(prog.clumps):
        starts = _instruction_starts(prog, ci, clump)
        guard = len(code) + ci
        ops[guard] = _fall_off(prog.name, ci)
        for pc, (op, cc, args, size) in starts.items():
            nxt = pc + size
            if nxt > clump.code_end:
                nxt = guard
            where = f"{prog.name}: clump {ci}, word {pc} ({OPCODE_NAMES.get(op, hex(op))})"
            _check_args(vm, op, args, pc, starts, where)
            ops[pc] = _build(vm, op, cc, args, pc, nxt, where)
    return ops


def _instruction_starts(prog, ci, clump) -> dict[int, tuple[int, int, list[int], int]]:
    """pc -> (opcode, comparison code, argument words, size in words) for one clump."""
    code = prog.code
    out = {}
    pc = clump.code_start
    while pc <= clump.code_end:
        w = code[pc]
        size_bytes = (w >> 12) & 0xF
        where = f"{prog.name}: clump {ci}, word {pc}"
        if w & 0x0800:
            short = (w >> 8) & 0x7
            if short not in SHORT_OPS:
                raise ProgramError(f"{where}: unknown short opcode {short} (allowed 0-3)")
            op = SHORT_OPS[short]
            arg = (w & 0xFF) - 0x100 if w & 0x80 else w & 0xFF
            if op in (0x1B, 0x2E):  # MOV/SUBCALL: second word is the source, byte the offset
                if pc + 1 > clump.code_end:
                    raise ProgramError(f"{where}: short instruction runs past the clump's code")
                src = code[pc + 1]
                args = [(src + arg) & 0xFFFF, src]
                out[pc] = (op, 0, args, 2)
                pc += 2
            else:
                out[pc] = (op, 0, [arg & 0xFFFF], 1)
                pc += 1
            continue
        op, cc = w & 0xFF, (w >> 8) & 0x7
        first = pc + 1
        if size_bytes == VAR_SIZE:
            if pc + 1 > clump.code_end:
                raise ProgramError(f"{where}: instruction runs past the clump's code")
            size_bytes = code[pc + 1]
            first = pc + 2
        words = size_bytes // 2
        if size_bytes < 2 or size_bytes & 1 or pc + words - 1 > clump.code_end:
            raise ProgramError(
                f"{where}: bad instruction size {size_bytes} bytes (opcode 0x{op:02X}); the "
                f"clump's code ends at word {clump.code_end}"
            )
        out[pc] = (op, cc, list(code[first : pc + words]), words)
        pc += words
    return out


def _check_args(vm, op, args, pc, starts, where) -> None:
    if op in ENHANCED_NAMES or op > 0x37:
        name = ENHANCED_NAMES.get(op, "unknown")
        raise ProgramError(
            f"{where}: opcode 0x{op:02X} ({name}) is an enhanced-firmware (NBC -EF) opcode; the "
            "virtual NXT runs the standard firmware 1.29 only: compile without -EF"
        )
    if op in UNIMPLEMENTED:
        raise ProgramError(
            f"{where}: opcode 0x{op:02X} ({OPCODE_NAMES[op]}) is not implemented by the standard "
            "firmware 1.29 (the brick would stop the program with ERR_INSTR)"
        )
    kinds = ARG_KINDS[op]
    if kinds != "*" and len(args) != len(kinds):
        raise ProgramError(f"{where}: {len(args)} arguments, the opcode takes {len(kinds)}")
    ds = vm.ds
    n_clumps = len(vm.prog.clumps)
    checked = args[:1] if op == 0x31 else args  # SETOUT's (field, value) pairs: see ops_io
    for k, a in zip(kinds if kinds != "*" else "d" * len(checked), checked, strict=True):
        if k in "dnm" and not (k == "n" and a == NOT_A_DS_ID):
            if a not in ds.addressable:
                raise ProgramError(
                    f"{where}: argument {a} is not a dataspace entry (the TOC has "
                    f"{len(ds.kind)} entries)"
                )
            if k == "m" and ds.kind[a] != TC_MUTEX:
                raise ProgramError(f"{where}: argument {a} is not a mutex")
        elif k == "o":
            target = pc + (a - 0x10000 if a & 0x8000 else a)
            if target not in starts:
                raise ProgramError(
                    f"{where}: jump out of range: to word {target}, which is not an instruction "
                    "of this clump"
                )
        elif k == "c" and a >= n_clumps:
            raise ProgramError(f"{where}: clump {a} does not exist ({n_clumps} clumps)")
    if (
        op in (0x15, 0x16, 0x17, 0x19, 0x1A, 0x22, 0x23, 0x24)
        and ds.kind[args[1 if op != 0x1A else 0]] != TC_ARRAY
    ):
        raise ProgramError(f"{where}: the array argument is not an array")


def _build(vm, op, cc, args, pc, nxt, where):
    if op in BINOPS:
        return build_binop(vm, op, cc, args[0], args[1], args[2], nxt)
    if op == 0x11:
        return build_cmp(vm, cc, args[0], args[1], args[2], nxt)
    if op == 0x12:
        return build_tst(vm, cc, args[0], args[1], nxt)
    if op in (0x02, 0x09, 0x36, 0x37):
        return build_unop(vm, op, cc, args[0], args[1], nxt)
    f = build_flow_op(vm, op, cc, args, pc, nxt)
    if f is None:
        f = build_io_op(vm, op, args, nxt, where)
    if f is not None:
        return f
    f = build_data_op(vm, op, args, nxt, where) or build_string_op(vm, op, args, nxt, where)
    if f is None:
        raise ProgramError(f"{where}: opcode 0x{op:02X} is not supported")
    return f


def _fall_off(name: str, ci: int):
    def fell_off():
        raise ProgramError(f"{name}: clump {ci} ran past the end of its code (ERR_INSTR)")

    return fell_off
