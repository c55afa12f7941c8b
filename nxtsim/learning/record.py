"""What one update of the scalar learner did (:class:`UpdateRecord`, the brick's debug view)."""

from __future__ import annotations

__all__ = ["UpdateRecord"]


class UpdateRecord:
    """What one :meth:`Learner.update` did (the brick's step-by-step debug view).

    ``q_before`` and ``q_after`` are Q(s, .) in reward units, converted when read (the debug view
    reads the whole rows; the run loop reads ``q_sa``, the one entry of the action taken).
    ``policy_changed`` is whether the update moved Policy(s)."""

    __slots__ = ("step", "s", "a", "r", "sp", "a_next", "alpha", "overflows", "raw_before",
                 "raw_after", "fp", "policy_changed")  # fmt: skip

    def __init__(self, step: int, s: int, a: int, r: float, sp: int, a_next: int | None,
                 raw_before: list, raw_after: list, alpha: float, overflows: list[dict],
                 fp: int | None = None, policy_changed: bool = False):  # fmt: skip
        self.step, self.s, self.a, self.r, self.sp, self.a_next = step, s, a, r, sp, a_next
        self.raw_before, self.raw_after, self.alpha, self.overflows = (
            raw_before, raw_after, alpha, overflows)  # fmt: skip
        self.fp = fp  # the fixed-point scale of the raw rows, None for float rows
        self.policy_changed = policy_changed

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
