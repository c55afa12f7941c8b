"""Compile NXC with the real NBC compiler (``nbc``), with clear messages when it is missing or the
program does not compile."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

from nxtsim.errors import ProgramError

__all__ = ["compile_nxc", "nbc_path", "NBC_INSTALL_HINT"]

NBC_INSTALL_HINT = (
    "install NBC/NXC 1.2.1 (Debian/Ubuntu: sudo apt-get install nbc), or compile the program "
    "yourself (nbc -O=PROG.rxe PROG.nxc) and run the .rxe"
)
COMPILE_TIMEOUT_S = 120  # nbc compiles a course program in about a second


def nbc_path() -> str | None:
    """The ``nbc`` executable on PATH, or None."""
    return shutil.which("nbc")


def compile_nxc(
    source: str | Path, out: str | Path | None = None, extra: list[str] | None = None
) -> Path:
    """Compile ``source`` (.nxc) to ``out`` (.rxe, default: next to the source) and return it.

    Both paths are made absolute first: nbc runs in the source's folder (so that the program's
    own ``#include`` files are found), wherever the caller's working folder is."""
    src = Path(source).absolute()
    if not src.is_file():
        raise ProgramError(f"NXC source {src} does not exist")
    exe = nbc_path()
    if exe is None:
        raise ProgramError(
            f"cannot compile {src.name}: the NXC compiler nbc is not installed; " + NBC_INSTALL_HINT
        )
    dest = (Path(out) if out is not None else src.with_suffix(".rxe")).absolute()
    dest.parent.mkdir(parents=True, exist_ok=True)
    cmd = [exe, "-q", f"-O={dest}", *(extra or []), str(src)]
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=COMPILE_TIMEOUT_S,
                              cwd=str(src.parent))  # fmt: skip
    except subprocess.TimeoutExpired:
        raise ProgramError(f"nbc did not finish compiling {src} in {COMPILE_TIMEOUT_S} s") from None
    output = "\n".join(
        line for line in (proc.stdout + proc.stderr).splitlines()
        if line.strip() and not line.startswith("# Status")
    )  # fmt: skip
    if proc.returncode != 0 or not dest.is_file() or "Error" in output:
        raise ProgramError(f"nbc could not compile {src}:\n{output or 'no message'}")
    return dest
