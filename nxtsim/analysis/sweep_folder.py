"""What a sweep folder holds results of: ``sweep.json``, checked before a sweep reuses the folder.

A sweep folder keeps the finished units (``units.jsonl``) so that an interrupted sweep resumes.
Reusing them is only right for the same sweep: the same model file (by content, not by name), the
same controller and arena (by content) for physics sweeps, the same parameters apart from the grid
(alpha, gamma and epsilon values may be added), and the same code. ``sweep.json`` records these;
a folder whose record differs, or that has results but no record, is refused with the differences
named, unless the caller asks to recompute (``--force``), which discards the old results.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import nxtsim
from nxtsim.atomic import write_atomic
from nxtsim.errors import RunError

__all__ = ["SWEEP_FILE", "sweep_identity", "claim_sweep_folder", "code_version"]

SWEEP_FILE = "sweep.json"
RESULT_FILES = ("units.jsonl", "results.csv", "curves.jsonl")
#: unit fields that may differ between the units of one sweep (the grid and the learner index)
_PER_UNIT = ("alpha", "gamma", "epsilon", "seed_index")


def _sha256_file(path: str | Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def code_version() -> str:
    """``nxtsim VERSION`` and a digest of the package's Python source (any change shows)."""
    root = Path(nxtsim.__file__).parent
    h = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        h.update(path.relative_to(root).as_posix().encode())
        h.update(path.read_bytes())
    return f"nxtsim {nxtsim.__version__} source {h.hexdigest()[:16]}"


def sweep_identity(units: Sequence[dict]) -> dict[str, Any]:
    """The record of what the results of ``units`` depend on (written to ``sweep.json``)."""
    if not units:
        return {}
    first = units[0]
    ident: dict[str, Any] = {k: v for k, v in sorted(first.items()) if k not in _PER_UNIT}
    if first.get("model"):
        del ident["model"]  # by content: the same file under another name is the same model
        ident["model_sha256"] = _sha256_file(first["model"])
    if first.get("controller"):
        from nxtsim.controller.registry import load_controller

        ident["controller_sha256"] = _sha256_file(load_controller(first["controller"]).SOURCE)
    if first["kind"] == "physics":
        from nxtsim.arena.model import Arena

        arena = json.dumps(Arena.load(first["arena"]).to_dict(), sort_keys=True, default=str)
        ident["arena_sha256"] = hashlib.sha256(arena.encode()).hexdigest()
    ident["code"] = code_version()
    return ident


def claim_sweep_folder(outdir: Path, identity: dict[str, Any], force: bool = False) -> None:
    """Make ``outdir`` hold results of the sweep ``identity`` describes, or refuse.

    Raises RunError if the folder holds results of another sweep (or of an unknown one) and
    ``force`` is false; with ``force`` the old results are removed.
    """
    record_path = outdir / SWEEP_FILE
    has_results = any((outdir / name).exists() for name in RESULT_FILES)
    old = None
    if record_path.exists():
        try:
            old = json.loads(record_path.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            old = "unreadable"
    if has_results and old != identity and not force:
        raise RunError(_refusal(outdir, old, identity))
    if has_results and old != identity:
        for name in RESULT_FILES:
            (outdir / name).unlink(missing_ok=True)
    write_atomic(record_path, json.dumps(identity, indent=2, sort_keys=True) + "\n")


def _refusal(outdir: Path, old: Any, new: dict[str, Any]) -> str:
    if not isinstance(old, dict):
        why = f"it has results but {'an unreadable' if old else 'no'} {SWEEP_FILE} saying of what"
    else:
        diffs = [
            f"{k}: {old.get(k)!r} there, {new.get(k)!r} now"
            for k in sorted(set(old) | set(new))
            if old.get(k) != new.get(k)
        ]
        why = "it holds another sweep's results (" + "; ".join(diffs) + ")"
    return (
        f"cannot reuse {outdir}: {why}. Give another --out, or --force to discard those results "
        "and recompute"
    )
