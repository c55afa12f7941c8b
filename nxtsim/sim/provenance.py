"""What made a simulated run: the physics path and the versions of the libraries behind it.

Written to ``run.json`` and ``summary.json`` (docs/design.md, "Rules": a run records what made
it), and compared on ``--resume`` so that a run that replays differently names the change.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pymunk

from nxtsim.sim.stepper import physics_path

__all__ = ["physics_record", "physics_changes"]


def _installed(package: str) -> str | None:
    """The installed version of ``package``, without importing it: the name of its
    ``NAME-VERSION.dist-info`` folder (the wheel layout; importlib.metadata would cost a run
    ~20 ms of imports), else importlib.metadata's answer; None where it is not installed."""
    spec = importlib.util.find_spec(package)
    if spec is None or not spec.origin:
        return None
    for info in Path(spec.origin).parent.parent.glob(f"{package}-*.dist-info"):
        return info.name[len(package) + 1 : -len(".dist-info")]
    from importlib import metadata

    try:
        return metadata.version(package)
    except metadata.PackageNotFoundError:
        return None


def physics_record() -> dict[str, str | None]:
    """The physics path (:func:`~nxtsim.sim.stepper.physics_path`) and the versions of pymunk,
    its Chipmunk (Munk2D), numpy and numba (read from the install, not imported: a run does not
    use numba)."""
    return {
        "path": physics_path(),
        "pymunk": pymunk.version,
        "chipmunk": pymunk.chipmunk_version,
        "numpy": np.__version__,
        "numba": _installed("numba"),
    }


def physics_changes(recorded: object) -> list[str]:
    """What differs between a run's recorded :func:`physics_record` and this process's, as
    ``"pymunk 7.3.0 -> 7.4.0"`` lines; ``["no record"]`` for a run that recorded none."""
    if not isinstance(recorded, dict):
        return ["the run recorded no physics path or versions (an older nxtsim)"]
    now = physics_record()
    return [
        f"{key} {recorded.get(key)} -> {value}"
        for key, value in now.items()
        if recorded.get(key) != value
    ]
