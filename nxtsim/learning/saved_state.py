"""Checking a learner's saved state (``checkpoint.json``'s ``learner``) field by field.

A checkpoint may be damaged or edited by hand: a field that is missing, of the wrong kind, a
number too large for its table (``10**400``) or sizes that do not match the saved tables must
give one RunError naming the field, never a TypeError, an OverflowError or a table of a billion
states being made. :meth:`nxtsim.learning.qlearning.Learner.from_state_dict` reads every field
through :func:`restored`.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, TypeVar

import numpy as np

from nxtsim.errors import RunError

__all__ = ["restored", "checked_sizes", "checked_stream", "checked_step", "saved_table"]

T = TypeVar("T")
_BAD = (KeyError, TypeError, ValueError, AttributeError, OverflowError, IndexError)


def restored(field: str, make: Callable[[], T]) -> T:
    """``make()``, whose failure is a RunError naming the state dict's ``field``."""
    try:
        return make()
    except RunError as exc:
        raise RunError(f"field {field!r}: {exc}") from None
    except _BAD as exc:
        raise RunError(
            f"learner checkpoint is incomplete or invalid: field {field!r}: {exc}"
        ) from None


def checked_sizes(cfg: dict, state: dict) -> tuple[int, int]:
    """``n_states``, ``n_actions`` popped from the config ``cfg``: whole numbers >= 1, and the
    number of rows of the saved ``q`` (checked before a table of that size is made)."""
    n_states, n_actions = cfg.pop("n_states"), cfg.pop("n_actions")
    for name, n in (("n_states", n_states), ("n_actions", n_actions)):
        if isinstance(n, bool) or not isinstance(n, int) or n < 1:
            raise RunError(f"{name} must be a whole number >= 1, got {str(n)[:20]}")
    q = state.get("q")
    if not isinstance(q, list) or len(q) != n_states:
        raise RunError(f"the saved q does not have n_states = {str(n_states)[:20]} rows")
    return n_states, n_actions


def saved_table(state: dict, field: str, dtype: Any, shape: tuple[int, ...]) -> list:
    """The table ``state[field]`` as nested lists of ``dtype`` and ``shape`` (a RunError names
    the field when it is missing, of another shape or holds numbers too large for ``dtype``)."""
    return restored(field, lambda: np.array(state[field], dtype=dtype).reshape(shape).tolist())


def checked_stream(state: dict) -> dict:
    """The random stream's saved ``key`` and ``position``: whole numbers, the position inside the
    stream's 64-bit counter (the key is taken modulo 2**64, as the stream does)."""
    for name in ("key", "position"):
        value = state[name]
        if isinstance(value, bool) or not isinstance(value, int) or value < 0:
            raise RunError(f"{name} must be a whole number >= 0, got {str(value)[:20]}")
    if state["position"] >= 2**64:
        raise RunError(f"position must be below 2**64, got {str(state['position'])[:20]}...")
    return state


def checked_step(value: object) -> int:
    """The learner's saved step count: a whole number in 0..2**63 - 1 (a 64-bit counter)."""
    if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value < 2**63:
        raise RunError(f"must be a whole number in 0..2**63 - 1, got {str(value)[:20]}")
    return value
