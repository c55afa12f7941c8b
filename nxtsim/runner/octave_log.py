"""The NXT program's data file: Octave assignments of the parameters, Policy, V, Q, counts.

The paper's NXC program saved, per run, a file that Octave can ``source`` (paper 4.3.2, 5.1):
parameters, ``Policy``, ``V``, ``Q``, the exploration count matrix and the frequentist counts
``frequentist_data(s, a, sp)``. nxtsim writes the same assignments, 1-based as Octave indexes, so a
course's existing Octave scripts read a simulated run like a real one; :func:`read_octave_log`
parses it back.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import numpy as np

from nxtsim.errors import RunError
from nxtsim.runner.outfiles import write_atomic

__all__ = ["write_octave_log", "write_run_log", "read_octave_log"]


def _matrix(m: np.ndarray, fmt: str) -> str:
    m = np.atleast_2d(m)
    return "[" + "; ".join(" ".join(fmt.format(x) for x in row) for row in m) + "]"


def write_octave_log(
    path: str | Path,
    *,
    name: str,
    params: dict[str, Any],
    policy,
    v,
    q,
    exploration,
    frequentist,
    q_fp=None,
    v_fp=None,
) -> Path:
    """Write the run's data file; ``frequentist`` is S x A x S' counts."""
    path = Path(path)
    lines = [f"% nxtsim run data of task {name}: Octave assignments (source this file)"]
    for key, value in params.items():
        if isinstance(value, str):
            lines.append(f"{key} = '{value}';")
        elif isinstance(value, bool):
            lines.append(f"{key} = {int(value)};")
        elif value is None:
            lines.append(f"{key} = [];")
        else:
            lines.append(f"{key} = {value!r};")
    lines.append(f"Policy = {_matrix(np.asarray(policy)[None, :], '{:d}')};")
    lines.append(f"V = {_matrix(np.asarray(v, dtype=float)[None, :], '{:.10g}')};")
    lines.append(f"Q = {_matrix(np.asarray(q, dtype=float), '{:.10g}')};")
    if q_fp is not None:
        lines.append(f"Q_FP = {_matrix(np.asarray(q_fp), '{:d}')};")
    if v_fp is not None:
        lines.append(f"V_FP = {_matrix(np.asarray(v_fp)[None, :], '{:d}')};")
    lines.append(f"exploration = {_matrix(np.asarray(exploration), '{:d}')};")
    f = np.asarray(frequentist)
    n_s, n_a, _ = f.shape
    lines.append(f"frequentist_data = zeros({n_s}, {n_a}, {n_s});")
    for a in range(n_a):
        lines.append(
            f"frequentist_data(:,{a + 1},:) = reshape({_matrix(f[:, a, :], '{:d}')}, "
            f"{n_s}, 1, {n_s});"
        )
    write_atomic(path, "\n".join(lines) + "\n")
    return path


def write_run_log(out: Path, controller_cls, learner, opts, n_steps: int) -> Path:
    """The run's ``<task>.log`` in ``out``, named and filled as the NXT program's own data file."""
    name = (controller_cls.NAME or "run").replace("-", "")
    params = {
        "N_STATES": controller_cls.N_STATES,
        "N_ACTIONS": controller_cls.N_ACTIONS,
        "N_STEPS": n_steps,
        "STEP_TIME": controller_cls.STEP_TIME,
        "ALPHA": learner.alpha_schedule.to_dict().get("value", opts.alpha or controller_cls.ALPHA),
        "GAMMA": learner.gamma,
        "EPSILON": learner.exploration.epsilon,
        "FP": learner.fp,
        "ARITHMETIC": learner.arithmetic,
        "SEED": opts.seed,
        "STEPS_DONE": learner.step,
    }
    return write_octave_log(
        out / f"{name}.log",
        name=controller_cls.NAME,
        params=params,
        policy=learner.policy,
        v=learner.v,
        q=learner.q,
        exploration=learner.exploration_counts,
        frequentist=learner.frequentist_counts,
        q_fp=learner.q_raw if learner.fixed else None,
        v_fp=learner.v_raw if learner.fixed else None,
    )


_ASSIGN = re.compile(r"^\s*([A-Za-z_]\w*)\s*(\(([^)]*)\))?\s*=\s*(.*?);\s*$")


def _parse_matrix(text: str) -> np.ndarray:
    text = text.strip()
    if not (text.startswith("[") and text.endswith("]")):
        raise ValueError(f"not a matrix: {text[:40]!r}")
    rows = [r.split() for r in text[1:-1].split(";")]
    return np.array([[float(x) for x in r] for r in rows if r])


def read_octave_log(path: str | Path) -> dict[str, Any]:
    """Parse a data file written by :func:`write_octave_log`: scalars, strings and the matrices."""
    path = Path(path)
    out: dict[str, Any] = {}
    try:
        lines = path.read_text(encoding="utf-8").splitlines()
    except OSError as exc:
        raise RunError(f"{path}: cannot read the data file: {exc}") from None
    for n, line in enumerate(lines, 1):
        if not line.strip() or line.lstrip().startswith("%"):
            continue
        m = _ASSIGN.match(line)
        if not m:
            raise RunError(f"{path}, line {n}: not an assignment nxtsim understands: {line[:60]!r}")
        name, _, index, value = m.groups()
        try:
            if name == "frequentist_data" and index:
                a = int(index.split(",")[1]) - 1
                inner = re.match(r"reshape\((\[.*\]),", value).group(1)
                out["frequentist_data"][:, a, :] = _parse_matrix(inner)
            elif value.startswith("zeros("):
                dims = [int(x) for x in value[6:-1].split(",")]
                out[name] = np.zeros(dims, dtype=np.int64)
            elif value.startswith("["):
                out[name] = _parse_matrix(value) if value != "[]" else None
            elif value.startswith("'"):
                out[name] = value.strip("'")
            else:
                out[name] = float(value) if any(c in value for c in ".eE") else int(value)
        except (ValueError, AttributeError, IndexError, KeyError) as exc:
            raise RunError(f"{path}, line {n}: cannot parse {name}: {exc}") from None
    for key in ("Policy", "V"):
        if key in out and out[key] is not None:
            out[key] = out[key].ravel()
    if "Policy" in out:
        out["Policy"] = out["Policy"].astype(np.int64)
    for key in ("Q_FP", "V_FP", "exploration"):
        if key in out and out[key] is not None:
            out[key] = out[key].astype(np.int64)
    if "V_FP" in out:
        out["V_FP"] = out["V_FP"].ravel()
    return out
