"""The specialised loop of the vectorised learner (fixed point, Q-learning) equals the general one
bit for bit, and its divisions by a multiplier equal the true divisions."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import core_params
from hypothesis import given, settings
from hypothesis import strategies as st

from nxtsim.analysis import vector_kernel
from nxtsim.analysis.examples import random_model
from nxtsim.analysis.model import value_iteration
from nxtsim.analysis.vectorised import run_vectorised, simulate_scalar
from nxtsim.learning.core import division_magic, eq10, eq10_counted, eq10_wrapped
from nxtsim.learning.fixedpoint import q_update_fixed
from nxtsim.learning.qlearning import Decreasing, EpsilonGreedy, Greedy, LeastExplored

U32 = st.integers(0, 2**32 - 1)
DIVISORS = st.one_of(st.integers(2, 2**32), st.sampled_from([2, 3, 7, 1000, 10000, 2**31 - 1]))
FIELDS = ("q_raw", "v_raw", "policy", "exploration_counts", "overflow_count", "reward_total",
          "learned_at", "final_match", "curve_steps", "curve_match", "curve_reward")  # fmt: skip


@pytest.mark.slow
@settings(max_examples=2000, deadline=None)
@given(U32, DIVISORS)
def test_division_by_multiplier_is_exact(n, d):
    c = division_magic(d)
    assert 0 < c < 2**64 and (n * c) >> 64 == n // d


@pytest.mark.slow
@settings(max_examples=1000)
@given(st.integers(2, 2**32), st.integers(1, 2**31))
def test_division_by_multiplier_is_exact_next_to_multiples(d, k):
    c = division_magic(d)
    for n in (k * d - 1, k * d, k * d + d - 1, 2**32 - 1):
        if n < 2**32:
            assert (n * c) >> 64 == n // d


def test_no_multiplier_where_none_is_exact():
    assert division_magic(1) == 0 and division_magic(2**32 + 1) == 0


I32 = st.integers(-(2**31), 2**31 - 1)


@pytest.mark.slow
@settings(max_examples=500, deadline=None)  # the first call compiles
@given(I32, I32, I32, st.integers(0, 10000), st.integers(0, 10000), st.sampled_from([8, 16, 32]),
       st.sampled_from([10000, 1000, 2, 4096, 99991]))  # fmt: skip
def test_update_by_multiplier_equals_update_by_division(q, r, v, alpha, gamma, bits, fp):
    half = 1 << (bits - 1)
    q, r, v = (((x + half) % (1 << bits)) - half for x in (q, r, v))  # values a table can hold
    by_multiplier = core_params(fp=fp, bits=bits, gamma_fp=gamma)
    by_division = by_multiplier._replace(fp_magic=np.uint64(0))
    assert by_multiplier.fp_magic == division_magic(fp) != 0
    new_q, events = q_update_fixed(q, r, v, alpha, gamma, fp, bits)  # the scalar reference
    ref = (new_q, len(events))
    assert eq10_counted(q, r, v, alpha, by_multiplier) == ref == eq10_counted(q, r, v, alpha,
                                                                              by_division)  # fmt: skip
    new, in_range = eq10(q, r, v, alpha, by_multiplier)
    if in_range:  # then the unchecked forms give the same value
        assert (new, 0) == ref and eq10(q, r, v, alpha, by_division) == (new, True)
        for par in (by_multiplier, by_division):
            assert eq10(q, r, v, alpha, par._replace(checked=False)) == (new, True)
    else:
        assert eq10_wrapped(q, r, v, alpha, by_multiplier) == ref
        assert eq10_wrapped(q, r, v, alpha, by_division) == ref


EXPLORATIONS = st.sampled_from([EpsilonGreedy(0.3), EpsilonGreedy(1.0), Greedy(),
                                LeastExplored(0.3, 0.6), LeastExplored(0.8, 1.0)])  # fmt: skip
ALPHAS = st.sampled_from([0.02, 0.3, 1.0, Decreasing(0.3, 0.02, 50)])
ARITHMETIC = st.sampled_from([(10000, 32), (1000, 16), (100, 12), (10000, 24), (7, 32)])


@settings(max_examples=40, deadline=None)
@given(st.integers(1, 6), st.integers(1, 5), st.integers(0, 10**6), st.integers(0, 300),
       st.integers(1, 7), ALPHAS, st.sampled_from([0.0, 0.5, 0.9, 0.99]), EXPLORATIONS,
       ARITHMETIC, st.booleans(), st.booleans(), st.sampled_from([0, 1, 7, 50]))  # fmt: skip
def test_specialised_loop_equals_general_loop(n_states, n_actions, seed, steps, n_learners, alpha,
                                              gamma, exploration, arithmetic, expect, start,
                                              record_every):  # fmt: skip
    model = random_model(n_states, n_actions, seed=seed % 1000)
    fp, bits = arithmetic
    kw = dict(n_learners=n_learners, seed=seed, alpha=alpha, gamma=gamma, exploration=exploration,
              fp=fp, bits=bits, record_every=record_every,
              initial_policy=[1 + (seed + k) % n_actions for k in range(n_states)],
              start_state=1 + seed % n_states if start else None,
              expected=value_iteration(model, 0.9).policy_sets if expect else None)  # fmt: skip
    fast = run_vectorised(model, steps, **kw)
    general = run_vectorised(model, steps, specialised=False, **kw)
    for name in FIELDS:
        a, b = getattr(fast, name), getattr(general, name)
        assert (a is None and b is None) or np.array_equal(a, b), name


def test_specialised_loop_counts_overflows_as_the_scalar_learner():
    model = random_model(4, 3, seed=5)
    kw = dict(gamma=0.99, fp=1000, bits=16, alpha=0.5, exploration=LeastExplored(0.5, 0.5))
    res = run_vectorised(model, 500, ids=[0, 1, 2], seed=8, **kw)
    assert res.overflow_count.min() > 0
    for n in range(3):
        ln = simulate_scalar(model, 500, seed=8, i=n, **kw)
        assert res.overflow_count[n] == len(ln.overflow_events)
        assert np.array_equal(res.q_raw[n], ln.q_raw) and np.array_equal(res.policy[n], ln.policy)


@pytest.mark.slow
@settings(max_examples=60, deadline=None)
@given(st.integers(1, 9), st.integers(1, 4), st.integers(0, 10**6),
       st.lists(st.integers(0, 2**53 - 1), max_size=40))  # fmt: skip
def test_bucket_table_gives_the_threshold_counts(n_states, n_actions, seed, draws):
    model = random_model(n_states, n_actions, seed=seed % 1000)
    cum = np.cumsum(model.T, axis=2).reshape(n_states * n_actions, n_states)[:, : n_states - 1]
    th = vector_kernel.thresholds(cum)
    table, shift = vector_kernel.bucket_table(th)
    assert table.shape[1] == 1 << (53 - shift) and (table >= 0).mean() > 0.9
    edges = [x + d for x in th.reshape(-1).tolist() for d in (-1, 0, 1) if 0 <= x + d < 2**53]
    for row in range(th.shape[0]):
        for m in draws + edges + [0, 2**53 - 1, (1 << shift) - 1, 1 << shift]:
            entry = table[row, m >> shift]
            assert entry == -1 or entry == int((th[row] <= m).sum())
