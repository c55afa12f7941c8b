"""The batch learner equals its scalar learners, learner by learner, bit for bit."""

from __future__ import annotations

import numpy as np
import pytest

from nxtsim.learning.batch import BatchLearner
from nxtsim.learning.qlearning import Decreasing, InverseVisits, Learner, LeastExplored

CASES = [
    dict(arithmetic="fixed"),
    dict(arithmetic="float"),
    dict(arithmetic="fixed", alpha=InverseVisits(), exploration=LeastExplored(0.3, 0.6)),
    dict(arithmetic="float", alpha=Decreasing(0.3, 0.02, 50), algorithm="sarsa"),
    dict(arithmetic="fixed", algorithm="sarsa", initial_policy=[2, 1, 3, 3, 1]),
    dict(arithmetic="fixed", gamma=0.99, fp=1000, bits=16),  # overflows
]


@pytest.mark.parametrize("kw", CASES, ids=[str(i) for i in range(len(CASES))])
def test_batch_learner_equals_its_scalar_learners(kw):
    n, S, A, steps = 5, 5, 3, 300
    scalar = [Learner(S, A, rng=1000 + i, **kw) for i in range(n)]
    batch = BatchLearner([Learner(S, A, rng=1000 + i, **kw) for i in range(n)])
    env = np.random.default_rng(7)  # the "world": next states and rewards, the same for both
    s = env.integers(1, S + 1, n)
    sarsa = kw.get("algorithm") == "sarsa"
    if sarsa:
        ref_choice = [ln.select_action(int(x)) for ln, x in zip(scalar, s, strict=True)]
        a_b, labels_b = batch.select(s)
    for _ in range(steps):
        if sarsa:
            a_b, labels = a_b, labels_b
            ref = ref_choice
        else:
            ref = [ln.select_action(int(x)) for ln, x in zip(scalar, s, strict=True)]
            a_b, labels = batch.select(s)
        assert a_b.tolist() == [c[0] for c in ref] and labels == [c[1] for c in ref]
        sp = env.integers(1, S + 1, n)
        r = env.choice([-10.0, -1.0, 0.5, 1.0, 30.0], n)
        a_next = None
        if sarsa:
            ref_choice = [ln.select_action(int(x)) for ln, x in zip(scalar, sp, strict=True)]
            a_b_next, labels_b = batch.select(sp)
            a_next = a_b_next
        alpha, q_sa, changed = batch.update(s, a_b, r, sp, a_next)
        for i, ln in enumerate(scalar):
            before = int(ln.policy[s[i] - 1])
            rec = ln.update(int(s[i]), int(a_b[i]), float(r[i]), int(sp[i]),
                            int(a_next[i]) if sarsa else None)  # fmt: skip
            assert rec.alpha == alpha[i] and rec.q_after[a_b[i] - 1] == q_sa[i]
            assert bool(changed[i]) == (int(ln.policy[s[i] - 1]) != before)
        if sarsa:
            a_b = a_b_next
        s = sp
    for i, ln in enumerate(scalar):
        back = batch.learner(i)
        assert back.state_dict() == ln.state_dict()
    if kw.get("bits") == 16:
        assert sum(len(ln.overflow_events) for ln in scalar) > 0
