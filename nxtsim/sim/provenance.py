"""What made a simulated run: the physics path and the versions of the libraries behind it.

Written to ``run.json`` and ``summary.json`` (docs/design.md, "Rules": a run records what made
it), and compared on ``--resume`` so that a run that replays differently names the change.
"""

from __future__ import annotations

import importlib.metadata

import numpy as np
import pymunk

from nxtsim.sim.stepper import physics_path

__all__ = ["physics_record", "physics_changes"]


def _installed(package: str) -> str | None:
    try:
        return importlib.metadata.version(package)
    except importlib.metadata.PackageNotFoundError:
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
