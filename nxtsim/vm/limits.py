"""What bounds a brick program's run, and what names one: light constants, imported by the
command line (``nxtsim run --help`` must not load the VM) and by :mod:`nxtsim.runner.vm_run`."""

from __future__ import annotations

__all__ = [
    "PROGRAM_SUFFIXES",
    "DEFAULT_TIME_LIMIT_S",
    "MAX_TIME_LIMIT_S",
    "DEFAULT_WALL_LIMIT_S",
    "MAX_WALL_LIMIT_S",
    "MIN_INSTRUCTIONS_PER_S",
    "MAX_INSTRUCTIONS_PER_S",
    "MAX_INSTRUCTIONS",
    "is_program_path",
]

PROGRAM_SUFFIXES = (".rxe", ".nxc")
DEFAULT_TIME_LIMIT_S = 900.0  # s of brick time: 2000 steps of 250 ms and the program's own time
MAX_TIME_LIMIT_S = 86_400.0  # s of brick time: a day
#: wall seconds a program may run (the course's wander programs take well under a minute for
#: their 900 s of brick time; a program of many busy tasks could take hours)
DEFAULT_WALL_LIMIT_S = 600.0
MAX_WALL_LIMIT_S = 86_400.0
MIN_INSTRUCTIONS_PER_S = 1_000  # the CPU-time model's range (the real brick: 1.2 x 10^5)
MAX_INSTRUCTIONS_PER_S = 10_000_000
MAX_INSTRUCTIONS = 10**12  # --max-instructions at most


def is_program_path(arg: str | None) -> bool:
    """True if a ``nxtsim run`` argument names a brick program (.rxe or .nxc)."""
    return bool(arg) and str(arg).lower().endswith(PROGRAM_SUFFIXES)
