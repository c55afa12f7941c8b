"""The scalar learner: Fig. 1's rules, the fixed random stream, checkpoints, and the policy helpers."""

from __future__ import annotations

import json

import numpy as np
import pytest

from nxtsim.errors import RunError
from nxtsim.learning.fixedpoint import q_update_fixed
from nxtsim.learning.policy import (
    format_policy_table,
    learned_at_step,
    make_expected,
    parse_label,
    policy_labels,
    policy_matches,
)
from nxtsim.learning.qlearning import (
    Constant,
    Decreasing,
    EpsilonGreedy,
    Greedy,
    InverseVisits,
    Learner,
    LeastExplored,
)
from nxtsim.learning.streams import CounterStream, selection_uniforms, stream_keys, words

TABLE5 = make_expected(4, 3, 2, {2, 3})


def test_starts_at_zero_and_initial_policy():
    ln = Learner(4, 4, rng=np.random.default_rng(0), initial_policy=[1, 2, 3, 4])
    assert ln.q.shape == (4, 4) and not ln.q.any() and not ln.v.any()
    assert ln.policy.tolist() == [1, 2, 3, 4]
    assert ln.q_raw.dtype == np.int64
    assert Learner(4, 4, rng=np.random.default_rng(0)).policy.tolist() == [1, 1, 1, 1]
    with pytest.raises(RunError, match="initial_policy"):
        Learner(4, 4, initial_policy=5)


def test_fixed_update_is_eq10_and_updates_v_policy():
    ln = Learner(4, 4, rng=np.random.default_rng(0))
    rec = ln.update(1, 4, 1.0, 1)
    assert rec.q_before == [0.0] * 4
    assert ln.q_raw[0, 3] == 200 and rec.q_after[3] == pytest.approx(0.02)
    assert ln.v_raw[0] == 200 and ln.policy[0] == 4
    assert rec.alpha == pytest.approx(0.02)
    # the second update uses V(s') = V(s1) = 200
    ln.update(1, 4, 1.0, 1)
    assert ln.q_raw[0, 3] == q_update_fixed(200, 10000, 200, 200, 9000)[0] == 399
    assert ln.exploration_counts[0, 3] == 2 and ln.frequentist_counts[0, 3, 0] == 2
    assert ln.step == 2


def test_policy_stays_on_tie_and_moves_to_lowest_max():
    ln = Learner(2, 3, arithmetic="float", rng=np.random.default_rng(0), initial_policy=3)
    ln.update(1, 2, 1.0, 2)  # Q(s1) = [0, .02, 0] -> policy a2
    assert ln.policy[0] == 2
    ln.update(1, 3, 1.0, 2)  # Q(s1) = [0, .02, .02]: a2 still attains the max -> stays
    assert ln.policy[0] == 2
    ln.update(1, 2, -1.0, 2)  # a2 drops below: a3 is the only max
    assert ln.policy[0] == 3
    # negative values: all of s2's row at 0, an update to -0.7 leaves the policy at its tie
    ln.update(2, 3, -0.7, 1)
    assert ln.policy[1] == 1  # the initial a3 no longer attains the max 0: lowest is a1
    assert ln.v[1] == 0.0


@pytest.mark.parametrize("arithmetic", ["fixed", "float"])
def test_update_record_says_what_the_tables_show(arithmetic):
    """``policy_changed`` and ``q_sa`` (what the run loop reads) agree with the learner's tables
    over many random updates, ties and moves of the greedy action included."""
    ln = Learner(3, 3, arithmetic=arithmetic, rng=np.random.default_rng(0), initial_policy=2)
    rng = np.random.default_rng(5)
    moves = 0
    for _ in range(400):
        s, a, sp = (int(x) for x in rng.integers(1, 4, 3))
        before = ln.policy.tolist()
        rec = ln.update(s, a, float(rng.choice([1.0, 0.1, 0.0, -0.2, -0.7])), sp)
        assert rec.policy_changed == (ln.policy.tolist() != before)
        assert rec.q_sa == rec.q_after[a - 1] == ln.q[s - 1, a - 1]
        moves += rec.policy_changed
    assert 10 < moves < 390  # both kinds of update were seen


def test_sarsa_uses_q_of_next_action():
    ln = Learner(2, 2, arithmetic="float", algorithm="sarsa", rng=np.random.default_rng(0))
    ln.update(2, 1, 1.0, 2, a_next=1)  # Q(s2,a1) = 0.02
    ln.update(2, 2, 5.0, 2, a_next=1)  # Q(s2,a2) = 0.02*5 + ... = 0.1
    rec = ln.update(1, 1, 0.0, 2, a_next=1)
    assert rec.q_after[0] == pytest.approx(0.02 * 0.9 * 0.02)  # Q(s2,a1), not V(s2)=0.1
    with pytest.raises(RunError, match="a_next"):
        ln.update(1, 1, 0.0, 2)


def test_alpha_schedules():
    ln = Learner(1, 1, alpha=InverseVisits(), rng=np.random.default_rng(0))
    alphas = [ln.update(1, 1, 1.0, 1).alpha for _ in range(3)]
    assert alphas == [1.0, 0.5, 0.3333]  # c_div(10000, 3) = 3333
    lf = Learner(2, 1, alpha=InverseVisits(), arithmetic="float", rng=np.random.default_rng(0))
    for r in (2.0, 4.0, 0.0, 6.0):
        lf.update(1, 1, r, 2)  # V(s2) stays 0: 1/k makes Q the sample average of R
    assert lf.q[0, 0] == pytest.approx(3.0)
    d = Decreasing(0.2, 0.02, 100)
    assert d.alpha(1, 1) == pytest.approx(0.2)
    assert d.alpha(101, 1) == pytest.approx(0.1)
    assert d.alpha(10**6, 1) == pytest.approx(0.02)
    assert Constant(0.5).alpha(7, 3) == 0.5
    with pytest.raises(RunError):
        Constant(0.0)


def test_select_action_reads_one_word_each_call():
    ln = Learner(4, 4, exploration=EpsilonGreedy(0.3), rng=CounterStream(42))
    twin = words(np.array([42], dtype=np.uint64), 0, 201)[:, 0].tolist()
    for k in range(200):
        a, label = ln.select_action(2)
        u0, _, u2 = selection_uniforms(twin[k])
        if u0 < 0.3:
            assert label == "explore" and a == int(u2 * 4) + 1
        else:
            assert label == "exploit" and a == 1
    assert ln.rng.position == 200 and ln.rng.next_word() == twin[200]


def test_greedy_reads_too_and_never_explores():
    ln = Learner(3, 3, exploration=Greedy(), rng=CounterStream(1), initial_policy=2)
    assert {ln.select_action(1) for _ in range(50)} == {(2, "exploit")}
    assert ln.rng.next_word() == int(words(np.array([1], dtype=np.uint64), 50, 1)[0, 0])


def test_learner_stream_is_keyed_by_the_generator_it_is_given():
    a = Learner(4, 4, rng=np.random.default_rng(7))
    b = Learner(4, 4, rng=np.random.default_rng(7))
    c = Learner(4, 4, rng=np.random.default_rng(8))
    assert [a.select_action(1) for _ in range(300)] == [b.select_action(1) for _ in range(300)]
    assert a.rng.key == b.rng.key != c.rng.key


def test_checkpoint_resumes_the_stream_where_it_stopped():
    ln = Learner(4, 4, rng=CounterStream(5))
    for _ in range(37):
        ln.update(1, ln.select_action(1)[0], 1.0, 2)
    twin = Learner.from_state_dict(json.loads(json.dumps(ln.state_dict())))
    assert [ln.select_action(2) for _ in range(500)] == [twin.select_action(2) for _ in range(500)]
    old = ln.state_dict()
    old["rng"] = {"bit_generator": "PCG64", "state": {}}
    with pytest.raises(RunError, match="numpy generator state"):
        Learner.from_state_dict(old)


def test_least_explored_takes_lowest_numbered_least_counted():
    ln = Learner(1, 3, exploration=LeastExplored(1.0, 1.0), rng=np.random.default_rng(3))
    assert ln.select_action(1) == (1, "least-explored")
    ln.update(1, 1, 0.0, 1)
    assert ln.select_action(1) == (2, "least-explored")
    ln.update(1, 2, 0.0, 1)
    ln.update(1, 1, 0.0, 1)
    assert ln.select_action(1) == (3, "least-explored")
    # with least_explored=0.6 both kinds occur, in about the right proportion
    lm = Learner(1, 9, exploration=LeastExplored(1.0, 0.6), rng=np.random.default_rng(5))
    labels = [lm.select_action(1)[1] for _ in range(2000)]
    assert 0.55 < labels.count("least-explored") / 2000 < 0.65


def test_epsilon_rate_and_uniform_actions():
    ln = Learner(1, 4, exploration=EpsilonGreedy(0.3), rng=np.random.default_rng(11))
    picks = [ln.select_action(1) for _ in range(4000)]
    explore = [a for a, lab in picks if lab == "explore"]
    assert 0.27 < len(explore) / 4000 < 0.33
    assert set(explore) == {1, 2, 3, 4}


def test_overflow_events_recorded_with_step_and_cell():
    ln = Learner(1, 1, gamma=0.99, rng=np.random.default_rng(0))
    for _ in range(1400):
        ln.update(1, 1, 1.0, 1)
    assert ln.overflow_events
    e = ln.overflow_events[0]
    assert e["state"] == 1 and e["action"] == 1 and 1 <= e["step"] <= 1400
    assert e["exact"] > 2**31 - 1 and e["wrapped"] != e["exact"]
    ok = Learner(1, 1, gamma=0.9, rng=np.random.default_rng(0))
    for _ in range(3000):
        ok.update(1, 1, 1.0, 1)
    assert ok.overflow_events == []
    assert 9.90 < ok.q[0, 0] < 9.91


@pytest.mark.parametrize("arithmetic", ["fixed", "float"])
def test_state_dict_roundtrip_resumes_identically(arithmetic):
    def drive(ln, n, rng):
        for _ in range(n):
            s = int(rng.integers(1, 5))
            a, _ = ln.select_action(s)
            ln.update(s, a, float(rng.choice([1.0, 0.1, -0.2, -0.7])), int(rng.integers(1, 5)))

    env = np.random.default_rng(9)
    a = Learner(4, 4, arithmetic=arithmetic, alpha=InverseVisits(), rng=np.random.default_rng(7))
    drive(a, 300, env)
    blob = json.dumps(a.state_dict())
    b = Learner.from_state_dict(json.loads(blob))
    env_b = np.random.default_rng()
    env_b.bit_generator.state = env.bit_generator.state
    drive(a, 300, env)
    drive(b, 300, env_b)
    assert np.array_equal(a.q_raw, b.q_raw) and np.array_equal(a.policy, b.policy)
    assert np.array_equal(a.frequentist_counts, b.frequentist_counts)
    assert a.step == b.step == 600
    with pytest.raises(RunError, match="checkpoint"):
        Learner.from_state_dict({"config": {}})


def test_bad_arguments_are_run_errors():
    ln = Learner(4, 4, rng=np.random.default_rng(0))
    with pytest.raises(RunError, match=r"state must be an integer in 1\.\.4, got 0"):
        ln.update(0, 1, 1.0, 1)
    with pytest.raises(RunError, match="state must"):
        ln.select_action(5)
    with pytest.raises(RunError, match="action must"):
        ln.update(1, 0, 1.0, 1)
    with pytest.raises(RunError, match="arithmetic"):
        Learner(4, 4, arithmetic="double")


def test_policy_helpers():
    assert policy_matches([4, 3, 2, 3], TABLE5) and policy_matches([4, 3, 2, 2], TABLE5)
    assert not policy_matches([4, 3, 3, 2], TABLE5) and not policy_matches([4, 3, 2], TABLE5)
    assert learned_at_step([False, True, False, True, True]) == 4
    assert learned_at_step([True] * 3) == 1
    assert learned_at_step([True, False]) is None
    assert (
        parse_label("s3", "s") == 3 and parse_label("a12", "a") == 12 and parse_label("2", "s") == 2
    )
    with pytest.raises(ValueError):
        parse_label("x3", "s")
    assert policy_labels([4, 3]) == {"s1": "a4", "s2": "a3"}
    text = format_policy_table([4, 3, 3, 2], TABLE5, action_names=["stop", "l", "r", "fwd"])
    assert "a4 (fwd)" in text and "a2 (l) or a3 (r)" in text
    assert text.splitlines()[-2].rstrip().endswith("no")  # s3 learned a3, expected a2
    md = format_policy_table([4, 3, 2, {2, 3}], TABLE5, markdown=True)
    assert md.splitlines()[1].startswith("|---") and md.count("| yes |") == 4


def test_stream_words_are_splitmix64_and_blocks_are_the_sequence():
    # SplitMix64's published first output for seed 0
    assert int(words(np.array([0], dtype=np.uint64), 0, 1)[0, 0]) == 0xE220A8397B1DCDAF
    keys = stream_keys(3, np.arange(5), 0)
    block = words(keys, 100, 300)  # (300, 5): words 100..399 of five streams
    for n in range(5):
        st = CounterStream(int(keys[n]), position=100)
        assert [st.next_word() for _ in range(300)] == block[:, n].tolist()
    assert len(set(keys.tolist())) == 5
    assert stream_keys(3, 2, 0)[0] == keys[2] and stream_keys(-3, 2, 0)[0] != keys[2]
