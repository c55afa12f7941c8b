"""What one update of the scalar learner did (:class:`UpdateRecord`, the brick's debug view)."""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["UpdateRecord"]


@dataclass(slots=True)
class UpdateRecord:
    """What one :meth:`Learner.update` did (the brick's step-by-step debug view).

    ``raw_before`` and ``raw_after`` are the rows Q(s, .) as the learner holds them; ``q_before``
    and ``q_after`` the same in reward units, converted when read (the debug view reads the whole
    rows; the run loop reads ``q_sa``, the one entry of the action taken). ``fp`` is the
    fixed-point scale of the raw rows (None for float rows); ``policy_changed`` is whether the
    update moved Policy(s)."""

    step: int
    s: int
    a: int
    r: float
    sp: int
    a_next: int | None
    raw_before: list
    raw_after: list
    alpha: float
    overflows: list[dict]
    fp: int | None = None
    policy_changed: bool = False

    @property
    def q_before(self) -> list[float]:
        return [x / self.fp for x in self.raw_before] if self.fp else list(self.raw_before)

    @property
    def q_after(self) -> list[float]:
        return [x / self.fp for x in self.raw_after] if self.fp else list(self.raw_after)

    @property
    def q_sa(self) -> float:
        """Q(s, a) after the update, in reward units (``q_after[a - 1]``)."""
        x = self.raw_after[self.a - 1]
        return x / self.fp if self.fp else x
