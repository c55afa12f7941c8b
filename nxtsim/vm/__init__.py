"""The virtual NXT: LEGO firmware 1.29's bytecode VM, running ``nbc``-compiled ``.rxe`` files on
the Brick API (issue 11).

A program runs on a Simulation's brick, in brick time (here nxtsim bench's counting loop, which
ends by printing its total on the LCD)::

    >>> import nxtsim
    >>> from importlib.resources import files
    >>> from nxtsim.vm import VM, load_rxe
    >>> sim = nxtsim.Simulation(arena="A", seed=0)
    >>> vm = VM(load_rxe(files("nxtsim.benchmarks") / "vm_loop.rxe"), sim.brick, seed=0)
    >>> vm.run(until_ms=60_000)
    'finished'
    >>> sim.brick.current_tick() < 60_000
    True
"""

from __future__ import annotations

from importlib import import_module
from typing import TYPE_CHECKING

__all__ = ["VM", "Program", "load_rxe", "parse_rxe", "INSTRUCTIONS_PER_S"]

#: loaded on first use: ``nxtsim run`` and its ``--help`` import the light parts of this
#: package (limits, cli) without the machine
_LAZY = {"VM": "nxtsim.vm.machine", "INSTRUCTIONS_PER_S": "nxtsim.vm.machine",
         "Program": "nxtsim.vm.rxe", "load_rxe": "nxtsim.vm.rxe", "parse_rxe": "nxtsim.vm.rxe"}  # fmt: skip

if TYPE_CHECKING:  # pragma: no cover
    from nxtsim.vm.machine import INSTRUCTIONS_PER_S, VM
    from nxtsim.vm.rxe import Program, load_rxe, parse_rxe


def __getattr__(name: str):
    if name in _LAZY:
        return getattr(import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'nxtsim.vm' has no attribute {name!r}")
