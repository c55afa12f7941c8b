"""Counter-based random streams: every number a learner draws is a pure function of (key, index).

A stream is a 64-bit ``key``; its word ``k`` (0-based) is SplitMix64's ``k``-th output for the seed
``key`` (Steele, Lea and Flood, "Fast splittable pseudorandom number generators", OOPSLA 2014;
the finaliser constants are Stafford's "variant 13")::

    word(key, k) = mix64(key + (k + 1) * GOLDEN  mod 2**64)

Because a word depends on nothing but its key and its index, a block of words for many learners and
many steps is computed at once with numpy (:func:`words`), and the scalar learner, reading the same
key in order (:class:`CounterStream`), gets the very same numbers. Keys are derived from a seed and
any further integers by :func:`stream_keys` (a fold of ``mix64``), so learner ``i`` of a sweep and
the learner of a simulator run each own a stream that nothing else touches.

What a learner makes of a word (:func:`selection_uniforms`): three 21-bit uniforms
``u0 = (w >> 43) / 2**21``, ``u1 = ((w >> 22) & M21) / 2**21``, ``u2 = ((w >> 1) & M21) / 2**21``
(exploration decisions resolved to 2**-21, about 5e-7). A model step takes the 53-bit uniform
``(w >> 11) / 2**53`` of one word (:func:`word_uniform`), as numpy turns a word into a double.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "GOLDEN",
    "MASK64",
    "FIELD_BITS",
    "CounterStream",
    "mix64",
    "words",
    "stream_keys",
    "selection_uniforms",
    "word_uniform",
]

MASK64 = (1 << 64) - 1
#: the Weyl increment of SplitMix64: 2**64 divided by the golden ratio, odd
GOLDEN = 0x9E3779B97F4A7C15
_C1 = np.uint64(0xBF58476D1CE4E5B9)
_C2 = np.uint64(0x94D049BB133111EB)
_S30, _S27, _S31 = np.uint64(30), np.uint64(27), np.uint64(31)
FIELD_BITS = 21  # bits of each selection uniform
_M21 = (1 << FIELD_BITS) - 1
_INV21 = 1.0 / (1 << FIELD_BITS)
_INV53 = 1.0 / (1 << 53)


def mix64(z: np.ndarray, tmp: np.ndarray | None = None) -> np.ndarray:
    """SplitMix64's finaliser applied in place to a uint64 array (``tmp``: scratch of its shape)."""
    tmp = np.empty_like(z) if tmp is None else tmp
    np.right_shift(z, _S30, out=tmp)
    z ^= tmp
    z *= _C1
    np.right_shift(z, _S27, out=tmp)
    z ^= tmp
    z *= _C2
    np.right_shift(z, _S31, out=tmp)
    z ^= tmp
    return z


def words(keys: np.ndarray, start: int, count: int, out: np.ndarray | None = None) -> np.ndarray:
    """Words ``start .. start + count - 1`` of every stream in ``keys`` (uint64, shape (N,)), as a
    (count, N) uint64 array: ``out[j, n] = word(keys[n], start + j)``."""
    keys = np.asarray(keys, dtype=np.uint64)
    steps = (np.arange(start + 1, start + count + 1, dtype=np.uint64)) * np.uint64(GOLDEN)
    if out is None:
        out = np.empty((count, keys.shape[0]), dtype=np.uint64)
    np.add(steps[:, None], keys[None, :], out=out)
    return mix64(out)


def _as_u64(p) -> np.ndarray:
    """An integer or integer array as uint64 (negative values wrap as two's complement)."""
    if isinstance(p, (int, np.integer)):
        return np.array([int(p) & MASK64], dtype=np.uint64)
    arr = np.asarray(p)
    return arr.astype(np.int64).view(np.uint64) if arr.dtype.kind == "i" else arr.astype(np.uint64)


def stream_keys(seed: int, *parts) -> np.ndarray:
    """The keys (uint64 array) of the streams named by ``seed`` and ``parts`` (integers or integer
    arrays, which broadcast): ``h = mix64((h ^ p) + GOLDEN)`` folded over ``seed, *parts`` from 0."""
    h = np.zeros(1, dtype=np.uint64)
    for p in (seed, *parts):
        h = mix64((h ^ _as_u64(p)) + np.uint64(GOLDEN))
    return h


def selection_uniforms(w: int) -> tuple[float, float, float]:
    """(u0, u1, u2) of one word (see the module docstring); each ``m / 2**21``, exact in float."""
    return (w >> 43) * _INV21, ((w >> 22) & _M21) * _INV21, ((w >> 1) & _M21) * _INV21


def word_uniform(w: int) -> float:
    """The 53-bit uniform in [0, 1) of one word: ``(w >> 11) / 2**53``."""
    return (w >> 11) * _INV53


class CounterStream:
    """One stream read in order: ``next_word()`` returns word ``position`` and advances it.

    Words are computed :data:`BLOCK` at a time; the stream's whole state is ``(key, position)``,
    which a checkpoint saves (:meth:`state`) and :meth:`from_state` restores."""

    BLOCK = 256  # words computed at once

    def __init__(self, key: int, position: int = 0):
        self.key = int(key) & MASK64
        self.position = int(position)
        self._keys = np.array([self.key], dtype=np.uint64)
        self._cache: list[int] = []
        self._cache_start = 0

    @classmethod
    def from_generator(cls, rng: np.random.Generator) -> CounterStream:
        """A stream whose key is one 64-bit integer drawn from ``rng``."""
        return cls(int(rng.integers(0, MASK64, dtype=np.uint64, endpoint=True)))

    def next_word(self) -> int:
        i = self.position - self._cache_start
        if not 0 <= i < len(self._cache):
            self._cache_start = self.position
            self._cache = words(self._keys, self.position, self.BLOCK)[:, 0].tolist()
            i = 0
        self.position += 1
        return self._cache[i]

    def state(self) -> dict:
        return {"kind": "splitmix64-counter", "key": self.key, "position": self.position}

    @classmethod
    def from_state(cls, state: dict) -> CounterStream:
        return cls(int(state["key"]), int(state["position"]))
