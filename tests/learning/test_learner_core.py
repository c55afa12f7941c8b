"""Every compiled learner equals the scalar Learner in every combination of the learner's options.

The learner core (nxtsim/learning/core.py) is the one compiled implementation of Fig. 1's choice
and update; the batch learner and the two model loops (general and specialised) are loops around
it, and the scalar :class:`Learner` (the run loop's, plain Python) is its readable view. Here each
of them runs next to scalar learners fed the same streams, for arithmetic x algorithm x alpha
schedule x exploration (and, in fixed point, a configuration that overflows), and must end with
the same tables bit for bit.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from nxtsim.analysis.examples import random_model
from nxtsim.analysis.vectorised import run_vectorised, simulate_scalar
from nxtsim.learning.batch import BatchLearner
from nxtsim.learning.qlearning import (
    Decreasing,
    EpsilonGreedy,
    Greedy,
    InverseVisits,
    Learner,
    LeastExplored,
)

ARITHMETIC = {
    "fixed": dict(arithmetic="fixed"),
    "fixed-overflowing": dict(arithmetic="fixed", fp=1000, bits=16, gamma=0.99),
    "float": dict(arithmetic="float"),
}
ALGORITHMS = {"q": dict(algorithm="q"), "sarsa": dict(algorithm="sarsa")}
ALPHAS = {
    "constant": dict(alpha=0.3),
    "inverse-visits": dict(alpha=InverseVisits()),
    "decreasing": dict(alpha=Decreasing(0.5, 0.05, 40)),
}
EXPLORATIONS = {
    "greedy": dict(exploration=Greedy()),
    "epsilon-greedy": dict(exploration=EpsilonGreedy(0.3)),
    "least-explored": dict(exploration=LeastExplored(0.4, 0.6)),
}
COMBINATIONS = {
    "/".join(names): {**ARITHMETIC[names[0]], **ALGORITHMS[names[1]], **ALPHAS[names[2]],
                      **EXPLORATIONS[names[3]]}
    for names in itertools.product(ARITHMETIC, ALGORITHMS, ALPHAS, EXPLORATIONS)
}  # fmt: skip


def _same_tables(got: Learner, ref: Learner) -> None:
    assert np.array_equal(got.q_raw, ref.q_raw), "Q differs"
    assert np.array_equal(got.v_raw, ref.v_raw), "V differs"
    assert np.array_equal(got.policy, ref.policy), "Policy differs"
    assert np.array_equal(got.exploration_counts, ref.exploration_counts)


def test_the_combinations_are_all_there():
    assert len(COMBINATIONS) == 3 * 2 * 3 * 3
    assert len({repr(sorted(kw.items(), key=str)) for kw in COMBINATIONS.values()}) == 54


@pytest.mark.parametrize("name", list(COMBINATIONS))
def test_batch_learner_equals_scalar_learners(name):
    kw, n, S, A, steps = COMBINATIONS[name], 3, 4, 3, 150
    scalar = [Learner(S, A, rng=500 + i, **kw) for i in range(n)]
    batch = BatchLearner([Learner(S, A, rng=500 + i, **kw) for i in range(n)])
    env = np.random.default_rng(11)  # the world: next states and rewards, the same for both
    sarsa = kw["algorithm"] == "sarsa"
    s = env.integers(1, S + 1, n)
    a, labels = batch.select(s)
    ref = [ln.select_action(int(x)) for ln, x in zip(scalar, s, strict=True)]
    for _ in range(steps):
        assert a.tolist() == [c[0] for c in ref] and labels == [c[1] for c in ref]
        sp, r = env.integers(1, S + 1, n), env.choice([-20.0, -1.0, 0.25, 1.0, 40.0], n)
        a_next, labels_next = batch.select(sp)  # SARSA's a', or the next step's choice
        ref_next = [ln.select_action(int(x)) for ln, x in zip(scalar, sp, strict=True)]
        alpha, q_sa, changed = batch.update(s, a, r, sp, a_next if sarsa else None)
        for i, ln in enumerate(scalar):
            before = int(ln.policy[s[i] - 1])
            rec = ln.update(int(s[i]), int(a[i]), float(r[i]), int(sp[i]),
                            int(a_next[i]) if sarsa else None)  # fmt: skip
            assert rec.alpha == alpha[i] and rec.q_sa == q_sa[i]
            assert bool(changed[i]) == (int(ln.policy[s[i] - 1]) != before)
        s, a, labels, ref = sp, a_next, labels_next, ref_next
    for i, ln in enumerate(scalar):
        assert batch.learner(i).state_dict() == ln.state_dict()
    if name.startswith("fixed-overflowing"):
        assert sum(len(ln.overflow_events) for ln in scalar) > 0


@pytest.mark.parametrize("specialised", [True, False], ids=["specialised", "general"])
@pytest.mark.parametrize("name", list(COMBINATIONS))
def test_model_learner_equals_scalar_learners(name, specialised):
    kw, steps, ids = COMBINATIONS[name], 250, [0, 5]
    model = random_model(4, 3, seed=3)
    res = run_vectorised(model, steps, ids=ids, seed=21, specialised=specialised, **kw)
    for n, i in enumerate(ids):
        ln = simulate_scalar(model, steps, seed=21, i=i, **kw)
        assert np.array_equal(res.q_raw[n], ln.q_raw), f"learner {i}: Q differs"
        assert np.array_equal(res.v_raw[n], ln.v_raw)
        assert np.array_equal(res.policy[n], ln.policy)
        assert np.array_equal(res.exploration_counts[n], ln.exploration_counts)
        assert res.overflow_count[n] == len(ln.overflow_events)
    if name.startswith("fixed-overflowing"):
        assert res.overflow_count.sum() > 0
