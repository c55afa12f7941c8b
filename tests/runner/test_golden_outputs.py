"""Speed work changes no output: runs of fixed seeds hash to the digests recorded before it.

``golden_outputs.json`` holds the SHA-256 of every deterministic file of a few runs (``steps.csv``,
``summary.json``, ``checkpoint.json``, the Octave ``<task>.log``), of the rows and summaries of a
batch, and of a small ``nxtsim reproduce`` report, one set for each pymunk release of the range pyproject accepts (Chipmunk's floating point
differs between them in the last bits, and a chaotic trajectory makes that a different run).
A change meant to alter the outputs (a new physics default, say) says so in its commit message
and records new digests, once with each end of the range installed:
``NXTSIM_UPDATE_GOLDEN=1 python -m pytest tests/runner/test_golden_outputs.py``.
A pymunk with no recorded digests fails: the range in pyproject must hold only tested releases.
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path

import numpy as np
import pymunk
import pytest

from nxtsim.analysis.reproduce import format_report, reproduce
from nxtsim.runner.batch import run_batch
from nxtsim.runner.run import RunOptions, run_controller

GOLDEN = Path(__file__).resolve().parents[1] / "golden_outputs.json"
UPDATE = os.environ.get("NXTSIM_UPDATE_GOLDEN") == "1"
STEPS = 3000  # learning steps of each single run

#: name -> the options of a single run (all three tasks, both arithmetics, SARSA, other arenas)
RUNS = {
    "wander-1 seed 0": {"controller": "wander-1", "seed": 0},
    "wander-1 seed 7 float": {"controller": "wander-1", "seed": 7, "arithmetic": "float"},
    "wander-2 seed 1": {"controller": "wander-2", "seed": 1},
    "wander-2 seed 5 sarsa B": {
        "controller": "wander-2",
        "seed": 5,
        "algorithm": "sarsa",
        "arena": "B",
    },  # fmt: skip
    "wander-3 seed 0": {"controller": "wander-3", "seed": 0},
    "wander-3 seed 9 C inverse-visits": {
        "controller": "wander-3",
        "seed": 9,
        "arena": "C",
        "alpha_schedule": "inverse-visits",
    },  # fmt: skip
}


def _sha(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def _versions() -> dict[str, str]:
    return {"pymunk": pymunk.version, "chipmunk": pymunk.chipmunk_version,
            "numpy": np.__version__}  # fmt: skip


def _key() -> str:
    return f"pymunk {pymunk.version}"


@pytest.fixture(scope="module")
def golden() -> dict:
    if UPDATE:
        return {"versions": _versions(), "digests": {}}
    recorded = json.loads(GOLDEN.read_text(encoding="utf-8"))
    assert _key() in recorded, (
        f"no digests for {_key()} (recorded: {sorted(recorded)}): pyproject's pymunk range must "
        "hold only releases the suite has digests for"
    )
    return recorded[_key()]


@pytest.fixture(scope="module", autouse=True)
def _save(golden):
    yield
    if UPDATE:
        recorded = json.loads(GOLDEN.read_text(encoding="utf-8")) if GOLDEN.exists() else {}
        recorded = {k: v for k, v in recorded.items() if k.startswith("pymunk ")}
        recorded[_key()] = golden
        GOLDEN.write_text(json.dumps(recorded, indent=1, sort_keys=True) + "\n", encoding="utf-8")


def _check(golden: dict, name: str, digests: dict[str, str]) -> None:
    if UPDATE:
        golden["digests"][name] = digests
        return
    expected = golden["digests"][name]
    changed = sorted(k for k in expected.keys() | digests.keys()
                     if expected.get(k) != digests.get(k))  # fmt: skip
    assert not changed, (
        f"{name}: {', '.join(changed)} differ from the digests recorded with "
        f"{golden['versions']} (running {_versions()})"
    )


@pytest.mark.slow
@pytest.mark.parametrize("name", list(RUNS))
def test_a_run_writes_the_recorded_files(name, golden, tmp_path):
    out = tmp_path / "run"
    run_controller(RunOptions(steps=STEPS, out=str(out), **RUNS[name]), plots=False)
    files = [
        "steps.csv",
        "summary.json",
        "checkpoint.json",
        *sorted(p.name for p in out.glob("*.log")),
    ]
    assert len(files) == 4, files
    _check(golden, name, {f: _sha((out / f).read_bytes()) for f in files})


@pytest.mark.slow
def test_a_batch_gives_the_recorded_rows_and_summaries(golden):
    options = [RunOptions(controller="wander-3", arena="A", steps=600, seed=k) for k in (2, 3, 4)]
    rows: list[str] = []
    runs = run_batch(options, on_step=lambda st: rows.append(st.row()))
    summaries = json.dumps([run.summary for run in runs], sort_keys=True)
    _check(golden, "batch wander-3", {"rows": _sha("\n".join(rows).encode()),
                                      "summaries": _sha(summaries.encode())})  # fmt: skip


@pytest.mark.slow
def test_reproduce_prints_the_recorded_report(golden):
    report = format_report(reproduce(seeds=2, workers=1, first_seed=3), 2, 3)
    _check(golden, "reproduce 2 seeds", {"report": _sha(report.encode())})
