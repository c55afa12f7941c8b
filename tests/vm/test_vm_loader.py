"""The RXE loader: real nbc output loads; each kind of broken file gets one clear error."""

import shutil
import struct
import subprocess
from pathlib import Path

import pytest
from helpers import cli

from nxtsim.errors import ProgramError
from nxtsim.vm import load_rxe, parse_rxe
from nxtsim.vm.dataspace import Dataspace

NXC = Path(__file__).resolve().parents[1] / "nxc"
SOURCES = {p.stem: p for p in [*NXC.glob("*.nxc"), *NXC.glob("*.nbc")]}
PROGRAMS = sorted(SOURCES)
HEADER_WORDS = 11


def _header(data: bytes) -> tuple[int, ...]:
    return struct.unpack_from(f"<{HEADER_WORDS}H", data, 16)


def test_every_checked_in_program_loads():
    for name in PROGRAMS:
        prog = load_rxe(NXC / f"{name}.rxe")
        assert prog.version == 6  # nbc 1.2.1.r4 writes file format version 6
        assert prog.clumps and prog.code
        Dataspace(prog)


@pytest.mark.slow
@pytest.mark.skipif(shutil.which("nbc") is None, reason="nbc is not installed")
@pytest.mark.parametrize("name", PROGRAMS)
def test_checked_in_rxe_is_what_nbc_compiles(name, tmp_path):
    """The .rxe files in the repository are exactly what the real compiler makes of the .nxc."""
    out = tmp_path / f"{name}.rxe"
    flags = ["-EF"] if name == "enhanced" else []
    subprocess.run(["nbc", *flags, f"-O={out}", str(SOURCES[name])], check=True,
                   capture_output=True, timeout=120)  # fmt: skip
    assert out.read_bytes() == (NXC / f"{name}.rxe").read_bytes()


def test_strings_and_port_arrays_come_from_the_dope_vectors():
    ds = Dataspace(load_rxe(NXC / "devices.rxe"))
    strings = {bytes(v) for i, v in enumerate(ds.values) if i in ds.addressable and ds.is_string(i)}
    assert b"devices.txt\x00" in strings
    assert b"wait enter\x00" in strings
    assert b"\x01\x02" in strings  # OUT_BC as the port array NXC passes to SETOUT
    assert b"\x02\x42" in strings  # the ultrasonic sensor's read request


def test_truncated_file():
    data = (NXC / "arith.rxe").read_bytes()
    with pytest.raises(ProgramError, match="truncated file: 20 bytes"):
        parse_rxe(data[:20], "cut.rxe")
    with pytest.raises(ProgramError, match="truncated file"):
        parse_rxe(data[: len(data) - 40], "cut.rxe")


def test_wrong_magic():
    data = bytearray((NXC / "arith.rxe").read_bytes())
    data[0:4] = b"\x7fELF"
    with pytest.raises(ProgramError, match="wrong magic string"):
        parse_rxe(bytes(data), "elf.rxe")
    with pytest.raises(ProgramError, match="wrong magic"):
        parse_rxe((NXC / "arith.nxc").read_bytes(), "arith.nxc")


def test_bad_toc_type_code():
    data = bytearray((NXC / "arith.rxe").read_bytes())
    data[38] = 0x77  # the first TOC entry's type code (the TOC starts after the 38-byte header)
    with pytest.raises(ProgramError, match=r"bad TOC entry 0: type code 119"):
        parse_rxe(bytes(data), "toc.rxe")


def test_bad_toc_offset():
    data = bytearray((NXC / "arith.rxe").read_bytes())
    struct.pack_into("<H", data, 40, 0xFFF0)  # the first entry's dataspace offset
    with pytest.raises(ProgramError, match="outside the .*-byte dataspace"):
        parse_rxe(bytes(data), "toc.rxe")


def _first_jump(data: bytes) -> int:
    """Byte offset of the first JMP instruction's offset word in the code."""
    prog = parse_rxe(data)
    code_start = len(data) - 2 * len(prog.code)
    pc = 0
    while pc < len(prog.code):
        w = prog.code[pc]
        size = (w >> 12) & 0xF
        if w & 0x0800:
            pc += 2 if ((w >> 8) & 7) in (0, 3) else 1
            continue
        if size == 0xE:
            size = prog.code[pc + 1]
        if w & 0xFF == 0x25:
            return code_start + 2 * (pc + 1)
        pc += size // 2
    raise AssertionError("no jmp in the program")


def test_jump_out_of_range():
    data = bytearray((NXC / "loop.rxe").read_bytes())
    struct.pack_into("<h", data, _first_jump(bytes(data)), 3000)
    prog = parse_rxe(bytes(data), "jump.rxe")
    import nxtsim
    from nxtsim.vm import VM

    with pytest.raises(ProgramError, match="jump out of range: to word"):
        VM(prog, nxtsim.Simulation(arena="A", seed=0).brick)


def test_enhanced_firmware_opcode_is_named():
    import nxtsim
    from nxtsim.vm import VM

    with pytest.raises(ProgramError, match=r"0x65 \(waitv\) is an enhanced-firmware"):
        VM(load_rxe(NXC / "enhanced.rxe"), nxtsim.Simulation(arena="A", seed=0).brick)


def test_header_sizes_must_add_up():
    data = bytearray((NXC / "arith.rxe").read_bytes())
    words = list(_header(bytes(data)))
    words[10] += 1  # one more code word than the file holds
    struct.pack_into(f"<{HEADER_WORDS}H", data, 16, *words)
    with pytest.raises(ProgramError, match="truncated file"):
        parse_rxe(bytes(data), "size.rxe")


def test_command_line_reports_a_bad_file_without_traceback(tmp_path):
    bad = tmp_path / "bad.rxe"
    bad.write_bytes(b"MindstormsNXT\x00\x00\x06" + b"\x01\x00" * 3)
    r = cli("run", str(bad), "--out", str(tmp_path / "out"))
    assert r.returncode == 2
    assert "error: bad.rxe: truncated file: 22 bytes" in r.stderr
    assert "Traceback" not in r.stderr + r.stdout
