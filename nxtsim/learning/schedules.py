"""The learning rate's schedules (paper Table 3 and 4.4.3): constant alpha (0.02), eq. (9)'s
alpha_k = 1/k per cell, and a decreasing profile; each gives alpha in float and, as the brick
holds it, scaled by FP (:mod:`nxtsim.learning.fixedpoint`). ``ALPHA_SCHEDULES`` maps the names
the command line and the files use to the classes, in one place."""

from __future__ import annotations

from nxtsim.errors import RunError
from nxtsim.learning.fixedpoint import c_div, to_fixed

__all__ = [
    "ALPHA_SCHEDULE_NAMES",
    "AlphaSchedule",
    "Constant",
    "InverseVisits",
    "Decreasing",
    "ALPHA_SCHEDULES",
    "alpha_schedule_named",
    "alpha_from_dict",
]

#: the alpha schedules a controller or a run may name (``--alpha-schedule``)
ALPHA_SCHEDULE_NAMES = ("constant", "inverse-visits", "decreasing")


class AlphaSchedule:
    """The learning rate of each update. ``step`` is the 1-based learning step, ``visits`` the
    number of updates of the cell (s, a) including this one."""

    kind = "base"

    def alpha(self, step: int, visits: int) -> float:  # pragma: no cover - abstract
        raise NotImplementedError

    def alpha_fixed(self, step: int, visits: int, fp: int) -> int:
        """alpha scaled by ``fp``, as the brick holds it (default: :func:`to_fixed` of alpha)."""
        return to_fixed(self.alpha(step, visits), fp)

    def to_dict(self) -> dict:
        return {"kind": self.kind, **self.__dict__}

    def __eq__(self, other: object) -> bool:
        return type(self) is type(other) and self.__dict__ == other.__dict__

    def __repr__(self) -> str:
        args = ", ".join(f"{k}={v!r}" for k, v in self.__dict__.items())
        return f"{type(self).__name__}({args})"


class Constant(AlphaSchedule):
    """A constant alpha (Table 3: 0.02)."""

    kind = "constant"

    def __init__(self, value: float = 0.02):
        if not 0.0 < float(value) <= 1.0:
            raise RunError(f"alpha must be in (0, 1], got {value!r}")
        self.value = float(value)

    def alpha(self, step: int, visits: int) -> float:
        return self.value

    def alpha_fixed(self, step: int, visits: int, fp: int) -> int:
        key = (self.value, fp)
        got = _CONSTANT_FIXED.get(key)
        if got is None:  # converted once per value and scale: the learner asks every step
            got = _CONSTANT_FIXED[key] = to_fixed(self.value, fp)
        return got


#: to_fixed(alpha, fp) of the constant schedules seen
_CONSTANT_FIXED: dict[tuple[float, int], int] = {}


class InverseVisits(AlphaSchedule):
    """alpha_k = 1/k, k = visits of the cell including this one (eq. (9)); the sample average.

    In fixed point alpha_FP = c_div(FP, k), as an NXC program would compute it.
    """

    kind = "inverse-visits"

    def alpha(self, step: int, visits: int) -> float:
        return 1.0 / visits

    def alpha_fixed(self, step: int, visits: int, fp: int) -> int:
        return c_div(fp, visits)


class Decreasing(AlphaSchedule):
    """A decreasing profile (section 4.4.3): ``alpha_t = max(alpha_min, alpha0 * tau / (tau + t - 1))``
    with t the learning step (1-based): alpha0 at the first step, halved after ``tau`` steps,
    decaying like 1/t and never below ``alpha_min``. Fixed point: ``to_fixed(alpha_t, FP)``."""

    kind = "decreasing"

    def __init__(self, alpha0: float = 0.2, alpha_min: float = 0.02, tau: float = 100.0):
        if not (0.0 < float(alpha_min) <= float(alpha0) <= 1.0) or float(tau) <= 0:
            raise RunError(
                f"decreasing alpha needs 0 < alpha_min <= alpha0 <= 1 and tau > 0, got "
                f"alpha0={alpha0!r}, alpha_min={alpha_min!r}, tau={tau!r}"
            )
        self.alpha0 = float(alpha0)
        self.alpha_min = float(alpha_min)
        self.tau = float(tau)

    def alpha(self, step: int, visits: int) -> float:
        return max(self.alpha_min, self.alpha0 * self.tau / (self.tau + step - 1))


#: every alpha schedule by the name options, files and the command line use
ALPHA_SCHEDULES: dict[str, type[AlphaSchedule]] = {
    c.kind: c for c in (Constant, InverseVisits, Decreasing)
}


def alpha_schedule_named(kind: str, alpha: float) -> AlphaSchedule:
    """The schedule called ``kind`` around the controller's or option's ``alpha``: constant ``alpha``;
    inverse-visits 1/k (eq. 9, ``alpha`` unused); decreasing from max(alpha, 0.2) down to alpha."""
    if kind == "constant":
        return Constant(alpha)
    if kind == "inverse-visits":
        return InverseVisits()
    if kind == "decreasing":
        return Decreasing(alpha0=max(alpha, 0.2), alpha_min=alpha)
    raise RunError(f"alpha schedule {kind!r} unknown; allowed: {', '.join(ALPHA_SCHEDULES)}")


def alpha_from_dict(d: dict | float | AlphaSchedule) -> AlphaSchedule:
    """An :class:`AlphaSchedule` from its ``to_dict()``, a number (constant) or a schedule."""
    if isinstance(d, AlphaSchedule):
        return d
    if isinstance(d, (int, float)):
        return Constant(float(d))
    d = dict(d)
    kind = d.pop("kind", None)
    if kind not in ALPHA_SCHEDULES:
        raise RunError(f"unknown alpha schedule {kind!r}; allowed: {', '.join(ALPHA_SCHEDULES)}")
    return ALPHA_SCHEDULES[kind](**d)
