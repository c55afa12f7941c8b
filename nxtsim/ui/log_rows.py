"""The rows of a run folder's ``steps.csv`` as the replay reads them, each checked.

A run folder may come from anyone, and may be damaged (a disk that filled up, an edit by hand). A
row the replay cannot show as the run made it is refused with one line naming the file, the line,
the column and what is allowed, rather than replayed silently or ended in a traceback: steps must
be 1, 2, 3... in order, every row has the header's columns, numbers are finite, labels are
``s<k>``/``a<k>`` inside the controller's sizes and the policy names one action per state.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from nxtsim.errors import RunError
from nxtsim.files import short_path
from nxtsim.runner.steps_csv import read_steps

__all__ = ["LogSizes", "read_log_rows"]

POSE_COLUMNS = ("x_cm", "y_cm", "heading_deg")
_SHOWN_CELL = 30  # characters of a bad cell shown in a message


@dataclass(frozen=True)
class LogSizes:
    """The controller's numbers of states and actions (0: not known, any k >= 1 is accepted)."""

    n_states: int = 0
    n_actions: int = 0


class _BadCell(ValueError):
    """A cell that is not what its column holds (the message says what is allowed)."""


def _shown(text: str) -> str:
    return repr(text if len(text) <= _SHOWN_CELL else text[:_SHOWN_CELL] + "...")


def _number(text: str, column: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise _BadCell(f"column {column} is {_shown(text)}, not a number") from None
    if not math.isfinite(value):
        raise _BadCell(f"column {column} is {_shown(text)}: it must be a finite number")
    return value


def _label(text: str, column: str, prefix: str, n: int) -> int:
    """``s3`` -> 3, checked against 1..n (n 0: any k >= 1)."""
    body = text[1:] if text.startswith(prefix) else ""
    if not body.isdigit() or len(body) > 9 or int(body) < 1 or (n and int(body) > n):
        allowed = f"{prefix}1..{prefix}{n}" if n else f"{prefix}1, {prefix}2..."
        raise _BadCell(f"column {column} is {_shown(text)}, expected one of {allowed}")
    return int(body)


def _policy(text: str, sizes: LogSizes) -> list[int]:
    actions = [_label(t, "policy", "a", sizes.n_actions) for t in text.split()]
    if not actions or (sizes.n_states and len(actions) != sizes.n_states):
        want = f"{sizes.n_states} actions" if sizes.n_states else "one action per state"
        raise _BadCell(f"column policy is {_shown(text)}, expected {want} (a1 a4 ...)")
    return actions


def _pose(raw: dict[str, str]) -> tuple[float | None, float | None, float | None]:
    cells = [raw.get(c) or "" for c in POSE_COLUMNS]
    if not any(cells):
        return None, None, None  # a real brick's log: no poses at all
    x, y, h = (_number(v, c) for v, c in zip(cells, POSE_COLUMNS, strict=True))
    return x, y, h


def _learning_fields(raw: dict[str, str], sizes: LogSizes) -> dict[str, Any]:
    """The Fig. 1 columns of a learning run's row (None for a reflex run's row)."""
    out: dict[str, Any] = {"s_i": None, "a_i": None, "sp_i": None, "r": None}
    if "s" in raw:
        out["s_i"] = _label(raw["s"], "s", "s", sizes.n_states)
        out["a_i"] = _label(raw["a"] if "a" in raw else "", "a", "a", sizes.n_actions)
        out["sp_i"] = _label(raw["sp"] if "sp" in raw else "", "sp", "s", sizes.n_states)
        out["r"] = _number(raw.get("reward") or "", "reward")
    alpha = raw.get("alpha")
    out["alpha_v"] = _number(alpha, "alpha") if alpha else None
    policy = raw.get("policy")
    out["policy_i"] = _policy(policy, sizes) if "policy" in raw else None
    if policy == "":
        raise _BadCell("column policy is empty, expected one action per state (a1 a4 ...)")
    return out


def _row(raw: dict[str, Any], step: int, n_columns: int, sizes: LogSizes) -> dict[str, Any]:
    """One row parsed; _BadCell says what is wrong with it."""
    if None in raw or any(v is None for v in raw.values()):
        found = sum(v is not None for k, v in raw.items() if k is not None)
        found += len(raw.get(None) or [])
        raise _BadCell(f"{found} columns, the header has {n_columns}")
    if raw["step"] != str(step):
        raise _BadCell(
            f"column step is {_shown(raw['step'])}, expected {step}: the steps of a log are "
            "1, 2, 3... in order"
        )
    row: dict[str, Any] = dict(raw)
    row["step"] = step
    row["time_ms"] = _number(raw["time_ms"], "time_ms") if raw.get("time_ms") else 0.0
    row["x"], row["y"], row["h"] = _pose(raw)
    row.update(_learning_fields(raw, sizes))
    return row


def read_log_rows(path: Path, sizes: LogSizes) -> list[dict[str, Any]]:
    """Every row of the run folder's log ``path``, checked (see the module docstring); a RunError
    names the file, the line and what is wrong. A symbolic link is refused, never followed."""
    rows: list[dict[str, Any]] = []
    n_columns = 0
    for line, raw in read_steps(path, ("step",), purpose="a replay", follow_links=False):
        n_columns = n_columns or len([k for k in raw if k is not None])
        try:
            row = _row(raw, len(rows) + 1, n_columns, sizes)
            if rows and (row["x"] is None) != (rows[0]["x"] is None):
                raise _BadCell("the pose (x_cm, y_cm, heading_deg) is empty in some rows only")
            if rows and row["policy_i"] and len(row["policy_i"]) != len(rows[0]["policy_i"]):
                raise _BadCell("column policy names another number of states than line 2")
        except _BadCell as exc:
            raise RunError(f"{short_path(path)}: line {line}: {exc}: the log is damaged") from None
        rows.append(row)
    return rows
