"""nxtsim: Q-learning on LEGO Mindstorms NXT robots, in simulation and on the real brick.

The scripting API (see docs/design.md)::

    import nxtsim
    sim = nxtsim.Simulation(arena="A", seed=0)
    sim.place_robot(x=35.0, y=35.0, heading=90.0)
    b = sim.brick
    b.on_fwd(nxtsim.OUT_BC, 80); b.wait(250)
    b.motor_rotation_count(nxtsim.OUT_B)

Heavy parts (pymunk, numpy) are imported on first use of the names that need them.
"""

from __future__ import annotations

import os
from importlib import import_module
from pathlib import Path
from typing import TYPE_CHECKING

from nxtsim.robot.ports import OUT_A, OUT_AB, OUT_ABC, OUT_AC, OUT_B, OUT_BC, OUT_C, S1, S2, S3, S4

__version__ = "0.1.0"


def _numba_cache_dir() -> str:
    """Where numba keeps nxtsim's compiled kernels: the user's cache folder, never the installed
    package (a cache written into ``site-packages/nxtsim`` outlives ``pip uninstall`` and turns
    the folder into a namespace package that hides an editable install)."""
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return str(Path(base) / "nxtsim" / "numba")


os.environ.setdefault("NUMBA_CACHE_DIR", _numba_cache_dir())  # read when numba is imported

__all__ = [
    "Simulation",
    "Arena",
    "SimBrick",
    "Brick",
    "RobotSpec",
    "QLearningController",
    "Controller",
    "OUT_A",
    "OUT_B",
    "OUT_C",
    "OUT_AB",
    "OUT_AC",
    "OUT_BC",
    "OUT_ABC",
    "S1",
    "S2",
    "S3",
    "S4",
    "__version__",
]

_LAZY = {
    "Simulation": "nxtsim.sim.simulation",
    "SimBrick": "nxtsim.sim.simulation",
    "Arena": "nxtsim.arena.model",
    "Brick": "nxtsim.robot.brick",
    "RobotSpec": "nxtsim.robot.spec",
    "QLearningController": "nxtsim.controller.template",
    "Controller": "nxtsim.controller.template",
}

if TYPE_CHECKING:  # pragma: no cover
    from nxtsim.arena.model import Arena
    from nxtsim.controller.template import Controller, QLearningController
    from nxtsim.robot.brick import Brick
    from nxtsim.robot.spec import RobotSpec
    from nxtsim.sim.simulation import SimBrick, Simulation


def __getattr__(name: str):
    try:
        module = _LAZY[name]
    except KeyError:
        raise AttributeError(f"module 'nxtsim' has no attribute {name!r}") from None
    return getattr(import_module(module), name)
