"""The vectorised learner equals the scalar learner, learner by learner, bit for bit."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import core_params
from hypothesis import given, settings
from hypothesis import strategies as st

from nxtsim.analysis.examples import illustrative_wander1_model, random_model, single_state_model
from nxtsim.analysis.model import value_iteration
from nxtsim.analysis.vectorised import learner_streams, run_vectorised, simulate_scalar
from nxtsim.errors import ModelError
from nxtsim.learning.core import (
    KIND_EXPLOIT,
    KIND_EXPLORE,
    KIND_LEAST,
    choose,
    eq10_counted,
    field_threshold,
    stream_word,
)
from nxtsim.learning.fixedpoint import q_update_fixed
from nxtsim.learning.policy import learned_at_step, policy_matches
from nxtsim.learning.qlearning import (
    Decreasing,
    EpsilonGreedy,
    Greedy,
    InverseVisits,
    LeastExplored,
    choose_action,
)
from nxtsim.learning.streams import CounterStream, selection_uniforms, stream_keys, word_uniform

I64 = st.integers(-(2**31), 2**31 - 1)
KIND_NAMES = {KIND_EXPLOIT: "exploit", KIND_EXPLORE: "explore", KIND_LEAST: "least-explored"}


@settings(max_examples=300, deadline=None)  # the first call loads the compiled kernel
@given(I64, I64, I64, st.integers(0, 10000), st.integers(0, 10000), st.sampled_from([16, 32]))
def test_compiled_update_equals_scalar_update(q, r, v, alpha, gamma, bits):
    got, n_ov = eq10_counted(q, r, v, alpha, core_params(gamma_fp=gamma, bits=bits))
    ref, events = q_update_fixed(q, r, v, alpha, gamma, 10000, bits)
    assert got == ref and n_ov == len(events)


@pytest.mark.parametrize("eps,least,n_actions", [(0.3, 0.0, 4), (0.3, 0.6, 9), (1.0, 0.5, 3)])
def test_compiled_choice_equals_the_scalar_choice(eps, least, n_actions):
    stream = CounterStream(int(stream_keys(5, 2, 0)[0]))
    counts = np.array([3, 1, 4, 1, 5, 9, 2, 6, 5][:n_actions], dtype=np.int64)
    exploration = LeastExplored(eps, least)
    kinds = set()
    for k in range(400):
        w = stream.next_word()
        assert int(stream_word(np.uint64(stream.key), k)) == w
        par = core_params(n_actions=n_actions, explore_below=field_threshold(eps),
                          least_below=field_threshold(least))  # fmt: skip
        a, kind = choose(np.uint64(w), 2, counts, 0, par)
        ref, label = choose_action(selection_uniforms(w), exploration, 3, counts.tolist())
        assert a + 1 == ref and KIND_NAMES[kind] == label
        kinds.add(label)
    assert len(kinds) == (3 if least and eps < 1 else 2)


CASES = [
    dict(arithmetic="fixed"),
    dict(arithmetic="float"),
    dict(arithmetic="fixed", alpha=InverseVisits()),
    dict(arithmetic="float", alpha=InverseVisits()),
    dict(arithmetic="fixed", alpha=Decreasing(0.3, 0.02, 50)),
    dict(arithmetic="float", alpha=Decreasing(0.3, 0.02, 50)),
    dict(arithmetic="fixed", exploration=LeastExplored(0.3, 0.6)),
    dict(arithmetic="float", exploration=LeastExplored(0.3, 0.6), initial_policy=[2, 1, 4, 3, 1]),
    dict(arithmetic="fixed", algorithm="sarsa"),
    dict(arithmetic="float", algorithm="sarsa", exploration=EpsilonGreedy(0.5)),
    dict(arithmetic="fixed", exploration=Greedy(), gamma=0.5),
    dict(arithmetic="fixed", gamma=0.99, fp=1000, bits=16),  # overflows
]


@pytest.mark.parametrize("kw", CASES, ids=[str(i) for i in range(len(CASES))])
def test_vectorised_rows_equal_scalar_learners(kw):
    model = random_model(5, 4, seed=1)
    steps, ids = 400, [0, 3, 7]
    res = run_vectorised(model, steps, ids=ids, seed=42, **kw)
    for n, i in enumerate(ids):
        ln = simulate_scalar(model, steps, seed=42, i=i, **kw)
        assert np.array_equal(res.q_raw[n], ln.q_raw), f"learner {i}: Q differs"
        assert np.array_equal(res.v_raw[n], ln.v_raw)
        assert np.array_equal(res.policy[n], ln.policy)
        assert np.array_equal(res.exploration_counts[n], ln.exploration_counts)
        assert res.overflow_count[n] == len(ln.overflow_events)
    if kw.get("gamma") == 0.99:
        assert res.overflow_count.sum() > 0


def test_learner_is_the_same_whatever_runs_beside_it():
    model = illustrative_wander1_model()
    alone = run_vectorised(model, 300, ids=[5], seed=9)
    crowd = run_vectorised(model, 300, n_learners=12, seed=9)
    assert np.array_equal(alone.q_raw[0], crowd.q_raw[5])
    other = run_vectorised(model, 300, ids=[5], seed=10)
    assert not np.array_equal(alone.q_raw[0], other.q_raw[0])


def test_learned_at_and_curves_match_scalar_definition():
    model = illustrative_wander1_model()
    sol = value_iteration(model, 0.9)
    steps = 600
    res = run_vectorised(model, steps, ids=[0, 1, 2, 3], seed=3, expected=sol.policy_sets,
                         record_every=100, alpha=0.1)  # fmt: skip
    assert res.curve_steps.tolist() == [100, 200, 300, 400, 500, 600]
    assert res.curve_match.shape == (4, 6) and res.curve_reward.shape == (4, 6)
    for n, i in enumerate(res.ids):
        # replay the scalar learner step by step to build the match flags
        flags = []
        from nxtsim.learning.qlearning import Learner

        sel, trans = learner_streams(3, int(i))
        ln = Learner(4, 4, alpha=0.1, rng=sel)
        cum_t = np.cumsum(model.T, axis=2)
        u = word_uniform(trans.next_word())
        s = min(int((np.cumsum(model.state_distribution) <= u).sum()), 3) + 1
        for _ in range(steps):
            a, _ = ln.select_action(s)
            u = word_uniform(trans.next_word())
            sp = min(int((cum_t[s - 1, a - 1] <= u).sum()), 3) + 1
            ln.update(s, a, float(model.reward_mean[s - 1, a - 1, sp - 1]), sp)
            flags.append(policy_matches(ln.policy, sol.policy_sets))
            s = sp
        assert res.learned_at_list()[n] == learned_at_step(flags)
        assert bool(res.final_match[n]) == flags[-1]
        assert res.curve_match[n, -1] == np.mean(
            [ln.policy[k] in sol.policy_sets[k] for k in range(4)]
        )
    assert any(x is not None for x in res.learned_at_list())


def test_fixed_and_float_converge_to_table4_values():
    m = single_state_model(1.0)
    fx = run_vectorised(m, 8000, n_learners=2, gamma=0.9, exploration=Greedy())
    fl = run_vectorised(m, 8000, n_learners=2, gamma=0.9, exploration=Greedy(), arithmetic="float")
    assert 9.90 < fx.q[0, 0, 0] < 9.91  # truncation bias of eq. (10)
    assert fl.q[0, 0, 0] == pytest.approx(10.0, abs=1e-3)


def test_bad_parameters():
    m = single_state_model()
    with pytest.raises(ModelError, match="bits"):
        run_vectorised(m, 10, n_learners=1, bits=64)
    with pytest.raises(ModelError, match="n_learners"):
        run_vectorised(m, 10)
