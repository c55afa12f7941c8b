"""The frequentist model of the robot (paper 4.3.2); value iteration on it (paper 3.1) re-exported.

**Model.** From a log of steps (s, a, s', R), ideally with actions drawn uniformly at random as the
paper's data-collection program did, the counts N(s, a, s') give the transition function
``T(s, a, s') = N(s, a, s') / sum_s' N(s, a, s')`` and the rewards give, per (s, a, s'), the mean
R(s, a, s') and its spread (the sample standard deviation, 0 for a single sample).

*Pairs (s, a) never seen* carry no information. They are modelled as a **self-loop with reward 0**
(T(s, a, s) = 1, R = 0) and flagged in :attr:`FrequentistModel.unseen`; ``nxtsim model`` and
``nxtsim solve`` list them, so a user knows which rows of Q* are an artefact. A never-seen s' of a
seen (s, a) simply has T = 0 (its reward entry is 0 and unused).

**Value iteration** (paper 3.1) is in :mod:`nxtsim.analysis.planning`, re-exported here.
"""

from __future__ import annotations

import io
import json
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from nxtsim.atomic import check_output_file, write_atomic
from nxtsim.errors import ModelError
from nxtsim.files import read_text_file, short_path
from nxtsim.learning.policy import parse_label
from nxtsim.runner.steps_csv import read_steps

#: the largest tables a model holds: T, R and R^2 are S x A x S arrays of float64 (256 states,
#: 64 actions: 100 MB); the paper's tasks have 4 to 16 states and 4 actions
MAX_STATES = 256
MAX_ACTIONS = 64

__all__ = [
    "MAX_STATES",
    "MAX_ACTIONS",
    "check_model_sizes",
    "FrequentistModel",
    "Solution",
    "value_iteration",
    "policy_values",
    "regret",
    "default_tie_tol",
    "MODEL_FORMAT_VERSION",
]

MODEL_FORMAT_VERSION = 1
_REQUIRED_COLUMNS = ("s", "a", "sp", "reward")


def check_model_sizes(n_states: int | None, n_actions: int | None) -> None:
    """Raise OptionError (naming ``n_states`` or ``n_actions``) for a size that is no count from
    1 to MAX_STATES or MAX_ACTIONS (None: not given, not checked)."""
    from nxtsim.errors import OptionError

    for name, n, most in (
        ("n_states", n_states, MAX_STATES),
        ("n_actions", n_actions, MAX_ACTIONS),
    ):
        if n is not None and not (
            isinstance(n, int) and not isinstance(n, bool) and 1 <= n <= most
        ):
            raise OptionError(name, f"must be a count from 1 to {most}", n)


@dataclass
class FrequentistModel:
    """Counts and reward statistics of (s, a, s'); everything else is derived from them.

    Arrays are 0-based: ``counts[s-1, a-1, sp-1]`` counts the 1-based transition (s, a, s').
    """

    counts: np.ndarray  # (S, A, S') int64
    reward_sum: np.ndarray  # (S, A, S') float64: sum of R over the samples
    reward_sq_sum: np.ndarray  # (S, A, S') float64: sum of R**2
    provenance: dict = field(default_factory=dict)

    def __post_init__(self):
        self.counts = np.asarray(self.counts, dtype=np.int64)
        self.reward_sum = np.asarray(self.reward_sum, dtype=np.float64)
        self.reward_sq_sum = np.asarray(self.reward_sq_sum, dtype=np.float64)
        if self.counts.ndim != 3 or self.counts.shape[0] != self.counts.shape[2]:
            raise ModelError(f"counts must have shape (S, A, S), got {self.counts.shape}")
        for name in ("reward_sum", "reward_sq_sum"):
            if getattr(self, name).shape != self.counts.shape:
                raise ModelError(
                    f"{name} must have the shape of counts {self.counts.shape}, "
                    f"got {getattr(self, name).shape}"
                )
        if (self.counts < 0).any():
            raise ModelError("counts must be >= 0")
        self.provenance = dict(self.provenance)

    # ------------------------------------------------------------------ derived
    @property
    def n_states(self) -> int:
        return int(self.counts.shape[0])

    @property
    def n_actions(self) -> int:
        return int(self.counts.shape[1])

    @property
    def n_samples(self) -> int:
        return int(self.counts.sum())

    @property
    def unseen(self) -> np.ndarray:
        """(S, A) bool: pairs never observed (modelled as a self-loop with reward 0)."""
        return self.counts.sum(axis=2) == 0

    @property
    def T(self) -> np.ndarray:  # noqa: N802 - the paper's name
        """Transition function T(s, a, s') (S, A, S'), rows summing to 1."""
        n = self.counts.sum(axis=2, keepdims=True)
        t = np.divide(self.counts, n, out=np.zeros(self.counts.shape), where=n > 0)
        s_idx, a_idx = np.nonzero(self.unseen)
        t[s_idx, a_idx, s_idx] = 1.0
        return t

    @property
    def reward_mean(self) -> np.ndarray:
        """R(s, a, s') (S, A, S'): the mean reward of the samples, 0 where there are none."""
        return np.divide(
            self.reward_sum, self.counts, out=np.zeros(self.counts.shape), where=self.counts > 0
        )

    @property
    def reward_std(self) -> np.ndarray:
        """Sample standard deviation of R(s, a, s') (0 with fewer than two samples)."""
        n = self.counts
        mean = self.reward_mean
        var = np.divide(self.reward_sq_sum - n * mean**2, n - 1, out=np.zeros(n.shape), where=n > 1)
        return np.sqrt(np.maximum(var, 0.0))

    @property
    def expected_reward(self) -> np.ndarray:
        """R(s, a) = sum_s' T(s,a,s') R(s,a,s') (eq. 5), shape (S, A)."""
        return (self.T * self.reward_mean).sum(axis=2)

    @property
    def state_distribution(self) -> np.ndarray:
        """How often each state was the current state in the data (S,), summing to 1 (uniform if
        there are no data): the start distribution of simulated runs and the regret's weights."""
        n = self.counts.sum(axis=(1, 2)).astype(np.float64)
        return n / n.sum() if n.sum() > 0 else np.full(self.n_states, 1.0 / self.n_states)

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_counts(
        cls,
        counts,
        reward_sum=None,
        reward_sq_sum=None,
        *,
        reward_mean=None,
        provenance: dict | None = None,
    ) -> FrequentistModel:
        """A model from counts and either reward sums or a per-(s,a,s') mean reward (spread 0)."""
        counts = np.asarray(counts, dtype=np.int64)
        if reward_sum is None:
            if reward_mean is None:
                raise ModelError("from_counts needs reward_sum or reward_mean")
            mean = np.broadcast_to(np.asarray(reward_mean, dtype=np.float64), counts.shape)
            reward_sum = mean * counts
            reward_sq_sum = mean**2 * counts
        if reward_sq_sum is None:
            safe = np.maximum(counts, 1)
            reward_sq_sum = np.asarray(reward_sum) ** 2 / safe
        prov = {"source": "counts", "steps": int(counts.sum())}
        prov.update(provenance or {})
        return cls(counts, reward_sum, reward_sq_sum, prov)

    @classmethod
    def from_transitions(
        cls, s, a, sp, r, n_states: int, n_actions: int, provenance: dict | None = None
    ) -> FrequentistModel:
        """A model from 1-based arrays of (s, a, s') and rewards, one entry per step."""
        check_model_sizes(n_states, n_actions)
        s = np.asarray(s, dtype=np.int64) - 1
        a = np.asarray(a, dtype=np.int64) - 1
        sp = np.asarray(sp, dtype=np.int64) - 1
        r = np.asarray(r, dtype=np.float64)
        for name, arr, n in (("s", s, n_states), ("a", a, n_actions), ("sp", sp, n_states)):
            if arr.size and (arr.min() < 0 or arr.max() >= n):
                raise ModelError(
                    f"{name} values must be in 1..{n}, got {arr.min() + 1}..{arr.max() + 1}"
                )
        shape = (n_states, n_actions, n_states)
        flat = np.ravel_multi_index((s, a, sp), shape) if s.size else np.zeros(0, dtype=np.int64)
        size = n_states * n_actions * n_states
        counts = np.bincount(flat, minlength=size).reshape(shape)
        rsum = np.bincount(flat, weights=r, minlength=size).reshape(shape)
        rsq = np.bincount(flat, weights=r * r, minlength=size).reshape(shape)
        prov = {"source": "transitions", "steps": int(s.size)}
        prov.update(provenance or {})
        return cls(counts, rsum, rsq, prov)

    @classmethod
    def from_steps_csv(
        cls,
        path: str | os.PathLike,
        task: str | None = None,
        *,
        n_states: int | None = None,
        n_actions: int | None = None,
    ) -> FrequentistModel:
        """A model from a run's ``steps.csv`` (simulator or real brick; columns by name, extra
        columns ignored). Sizes come from ``task`` (see :mod:`nxtsim.controller.registry`), from
        ``n_states``/``n_actions``, or else from the largest labels seen. A ``summary.json`` beside
        the file supplies arena and seed for the provenance."""
        path = Path(path)
        check_model_sizes(n_states, n_actions)  # before reading anything
        if task is not None:
            from nxtsim.controller.registry import controller_info

            info = controller_info(task)
            n_states = n_states or info.n_states
            n_actions = n_actions or info.n_actions
            task = (
                str(task) if Path(str(task)).exists() else info.name
            )  # a controller file: its path
        rows_s, rows_a, rows_sp, rows_r = [], [], [], []
        steps = read_steps(path, _REQUIRED_COLUMNS, error=ModelError, purpose="a model")
        for line, row in steps:
            s, a, sp, r = _transition(path, line, row, n_states, n_actions)
            rows_s.append(s)
            rows_a.append(a)
            rows_sp.append(sp)
            rows_r.append(r)
        if not rows_s:
            raise ModelError(f"{path}: no steps in the file")
        n_states = n_states or max(max(rows_s), max(rows_sp))
        n_actions = n_actions or max(rows_a)
        prov = {
            "source": str(path),
            "task": task,
            "steps": len(rows_s),
            "arena": None,
            "seed": None,
        }
        summary = path.with_name("summary.json")
        if os.path.lexists(summary):
            try:
                info = json.loads(read_text_file(summary, "run summary", ModelError))
                prov["arena"] = info.get("arena")
                prov["seed"] = info.get("seed")
                prov["task"] = prov["task"] or info.get("task")
                prov["state_names"] = info.get("state_names")  # labels for a user's controller
                prov["action_names"] = info.get("action_names")
            except (ModelError, ValueError, AttributeError):
                pass  # the provenance only: the model is the same without it
        return cls.from_transitions(rows_s, rows_a, rows_sp, rows_r, n_states, n_actions, prov)

    # ------------------------------------------------------------------ files
    def save(self, path: str | os.PathLike, flag: str = "--out") -> Path:
        """Write a ``.npz`` file holding the counts, reward sums and the provenance (JSON),
        whole or not at all (an older file of that name stays intact if the write fails); a
        ``path`` not ending in ``.npz`` is refused (ModelError naming ``flag``)."""
        path = check_output_file(path, flag, ".npz", ModelError)
        path.parent.mkdir(parents=True, exist_ok=True)
        prov = dict(self.provenance)
        prov["counts"] = self.n_samples
        data = io.BytesIO()  # the zip is built in memory, then written at once
        np.savez_compressed(
            data,
            format_version=np.array(MODEL_FORMAT_VERSION),
            counts=self.counts,
            reward_sum=self.reward_sum,
            reward_sq_sum=self.reward_sq_sum,
            provenance=np.array(json.dumps(prov, default=str)),
        )
        return write_atomic(path, data.getvalue())

    @classmethod
    def load(cls, path: str | os.PathLike) -> FrequentistModel:
        """Read a model written by :meth:`save`; a ModelError names the file and what is wrong."""
        from nxtsim.analysis.model_file import read_model_arrays

        path = Path(path)
        data = read_model_arrays(path)
        try:
            version = int(data["format_version"])
        except (TypeError, ValueError):
            raise ModelError(
                f"{short_path(path)}: field 'format_version' is not a number"
            ) from None
        if version != MODEL_FORMAT_VERSION:
            raise ModelError(
                f"{short_path(path)}: format_version {version} is not supported (this nxtsim "
                f"reads {MODEL_FORMAT_VERSION})"
            )
        try:
            prov = json.loads(str(data["provenance"]))
        except ValueError as exc:
            raise ModelError(f"{short_path(path)}: field 'provenance' is not JSON: {exc}") from None
        try:
            return cls(data["counts"], data["reward_sum"], data["reward_sq_sum"], prov)
        except ModelError as exc:
            raise ModelError(f"{short_path(path)}: {exc}") from None

    def summary(self) -> dict:
        """Sizes, samples, unseen pairs (1-based) and provenance, JSON-able."""
        unseen = [[int(s) + 1, int(a) + 1] for s, a in zip(*np.nonzero(self.unseen), strict=True)]
        return {
            "n_states": self.n_states,
            "n_actions": self.n_actions,
            "samples": self.n_samples,
            "unseen_pairs": unseen,
            "provenance": self.provenance,
        }


# ---------------------------------------------------------------------- value iteration


def _transition(
    path: Path, line: int, row: dict, n_states: int | None, n_actions: int | None
) -> tuple[int, int, int, float]:
    """(s, a, s', R) of one steps.csv row, or a ModelError naming the file, line and column."""
    labels = {}
    for col, prefix, limit, what in (
        ("s", "s", n_states, "states"),
        ("a", "a", n_actions, "actions"),
        ("sp", "s", n_states, "states"),
    ):
        try:
            labels[col] = parse_label(row[col] or "", prefix)
        except ValueError as exc:
            raise ModelError(f"{path}: line {line}, column {col!r}: {exc}") from None
        if limit is not None and labels[col] > limit:
            raise ModelError(
                f"{path}: line {line}, column {col!r}: {row[col]!r} is out of range; "
                f"the task has {limit} {what}"
            )
    try:
        reward = float(row["reward"])
        if not np.isfinite(reward):
            raise ValueError
    except (TypeError, ValueError):
        raise ModelError(
            f"{path}: line {line}, column 'reward': {row['reward']!r} is not a number"
        ) from None
    return labels["s"], labels["a"], labels["sp"], reward


# value iteration on the model, in a module of its own (imported last: it reads FrequentistModel)
from nxtsim.analysis.planning import (  # noqa: E402
    Solution,
    default_tie_tol,
    policy_values,
    regret,
    value_iteration,
)
