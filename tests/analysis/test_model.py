"""The frequentist model (paper 4.3.2), its files, steps.csv parsing, value iteration (3.1)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from nxtsim.analysis.examples import illustrative_wander1_model, random_model
from nxtsim.analysis.model import FrequentistModel, policy_values, regret, value_iteration
from nxtsim.cli import main
from nxtsim.controller.registry import controller_info
from nxtsim.errors import ControllerError, ModelError

HEADER = (
    "step,time_ms,s,a,sp,reward,strategy,alpha,q_sa,policy,enc_left,enc_right,sensor_S1,"
    "sensor_S2,sensor_S3,sensor_S4,battery_mv,x_cm,y_cm,heading_deg,extra\n"
)


def _write_steps(path, rows):
    lines = [HEADER]
    for i, (s, a, sp, r) in enumerate(rows, start=1):
        lines.append(
            f"{i},{250 * i},s{s},a{a},s{sp},{r},explore,0.02,0.0,a1 a1 a1 a1,0,0,0,0,0,255,"
            f"9000,35,35,90,x\n"
        )
    path.write_text("".join(lines))


def test_counts_to_T_rewards_and_unseen_self_loop():
    s = [1, 1, 1, 2, 2]
    a = [4, 4, 4, 1, 1]
    sp = [1, 1, 2, 2, 2]
    r = [1.0, 0.8, -0.2, -0.2, -0.4]
    m = FrequentistModel.from_transitions(s, a, sp, r, 2, 4)
    T = m.T
    assert T[0, 3].tolist() == pytest.approx([2 / 3, 1 / 3])
    assert T[1, 0].tolist() == [0.0, 1.0]
    assert np.allclose(T.sum(axis=2), 1.0)
    assert m.reward_mean[0, 3, 0] == pytest.approx(0.9)
    assert m.reward_std[0, 3, 0] == pytest.approx(np.std([1.0, 0.8], ddof=1))
    assert m.reward_std[0, 3, 1] == 0.0
    # never-seen pairs: self-loop with reward 0, flagged
    assert m.unseen[0, 0] and m.unseen[1, 3] and not m.unseen[0, 3]
    assert T[0, 0, 0] == 1.0 and T[1, 3, 1] == 1.0
    assert m.expected_reward[0, 0] == 0.0
    assert m.expected_reward[0, 3] == pytest.approx((1.0 + 0.8 - 0.2) / 3)
    assert m.state_distribution.tolist() == pytest.approx([0.6, 0.4])
    assert [1, 1] in m.summary()["unseen_pairs"]


def test_save_load_roundtrip_and_bad_files(tmp_path):
    m = random_model(5, 4, seed=3)
    m.provenance.update(task="wander-2", arena="A", seed=7)
    p = m.save(tmp_path / "m.npz")
    back = FrequentistModel.load(p)
    assert np.array_equal(back.counts, m.counts)
    assert np.array_equal(back.reward_sum, m.reward_sum)
    assert back.provenance["arena"] == "A" and back.provenance["counts"] == m.n_samples
    with pytest.raises(ModelError, match="no such model file"):
        FrequentistModel.load(tmp_path / "nope.npz")
    (tmp_path / "junk.npz").write_text("not a zip")
    with pytest.raises(ModelError, match="junk.npz"):
        FrequentistModel.load(tmp_path / "junk.npz")
    np.savez(tmp_path / "partial.npz", counts=m.counts)
    with pytest.raises(ModelError, match="missing field"):
        FrequentistModel.load(tmp_path / "partial.npz")


def test_from_steps_csv_by_column_name(tmp_path):
    rows = [(1, 4, 1, 1.0), (1, 4, 2, -0.2), (2, 3, 1, 0.1), (1, 4, 1, 1.0)]
    f = tmp_path / "steps.csv"
    _write_steps(f, rows)
    (tmp_path / "summary.json").write_text(json.dumps({"arena": "B", "seed": 11}))
    m = FrequentistModel.from_steps_csv(f, "wander-1")
    assert (m.n_states, m.n_actions) == (4, 4)
    assert m.counts[0, 3, 0] == 2 and m.counts[0, 3, 1] == 1 and m.counts[1, 2, 0] == 1
    assert m.provenance["arena"] == "B" and m.provenance["seed"] == 11
    assert m.provenance["task"] == "wander-1" and m.provenance["steps"] == 4


def test_steps_csv_errors_name_file_line_column(tmp_path):
    f = tmp_path / "steps.csv"
    _write_steps(f, [(1, 4, 1, 1.0), (1, 5, 1, 1.0)])
    with pytest.raises(ModelError, match=r"steps.csv: line 3, column 'a'.*4 actions"):
        FrequentistModel.from_steps_csv(f, "wander-1")
    f.write_text(HEADER + "1,250,s1,a4,sX,1.0\n")
    with pytest.raises(ModelError, match=r"line 2, column 'sp'"):
        FrequentistModel.from_steps_csv(f, "wander-1")
    f.write_text(HEADER + "1,250,s1,a4,s1,abc\n")
    with pytest.raises(ModelError, match=r"line 2, column 'reward'"):
        FrequentistModel.from_steps_csv(f, "wander-1")
    f.write_text("step,s,a\n1,s1,a1\n")
    with pytest.raises(ModelError, match="missing column"):
        FrequentistModel.from_steps_csv(f, "wander-1")
    with pytest.raises(ControllerError, match="unknown controller"):
        FrequentistModel.from_steps_csv(f, "wander-9")


def test_value_iteration_on_a_two_state_chain_by_hand():
    # s1 --a1--> s1 with R=1 ; s1 --a2--> s2 R=0 ; s2 any -> s2 R=2
    counts = np.zeros((2, 2, 2), dtype=np.int64)
    mean = np.zeros((2, 2, 2))
    counts[0, 0, 0] = 1
    mean[0, 0, 0] = 1.0
    counts[0, 1, 1] = 1
    counts[1, :, 1] = 1
    mean[1, :, 1] = 2.0
    m = FrequentistModel.from_counts(counts, reward_mean=mean)
    sol = value_iteration(m, 0.5, tie_tol=0.0)
    # V(s2) = 2/(1-0.5) = 4; Q(s1,a2) = 0 + 0.5*4 = 2; Q(s1,a1) = 1 + 0.5 V(s1); V(s1) = 2
    assert sol.V == pytest.approx([2.0, 4.0])
    assert sol.Q[0] == pytest.approx([2.0, 2.0])
    assert sol.policy_sets == (frozenset({1, 2}), frozenset({1, 2}))
    sol9 = value_iteration(m, 0.9, tie_tol=0.0)
    assert sol9.policy_sets[0] == frozenset({2})  # far-sighted: go to the rich state
    assert sol9.V[1] == pytest.approx(20.0)


def test_illustrative_model_gives_table5_and_regret():
    m = illustrative_wander1_model()
    sol = value_iteration(m, 0.9)
    assert sol.policy_sets == controller_info("wander-1").expected
    assert regret(m, sol.greedy, 0.9, sol) == pytest.approx(0.0, abs=1e-9)
    bad = np.array([[1, 1, 1, 1], [4, 2, 3, 4]])
    rg = regret(m, bad, 0.9, sol)
    assert rg.shape == (2,) and (rg > 0.5).all()
    # V^pi of the optimal policy equals V*
    assert policy_values(m, sol.greedy, 0.9) == pytest.approx(sol.V, abs=1e-8)


def test_solve_command_json(tmp_path, capsys):
    p = illustrative_wander1_model().save(tmp_path / "w1.npz")
    assert main(["solve", str(p), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["policy"] == {"s1": ["a4"], "s2": ["a3"], "s3": ["a2"], "s4": ["a2", "a3"]}
    assert out["expected_policy_match"] is True
    assert main(["solve", str(p), "--markdown"]) == 0
    assert "| s4 (both bumpers pressed) |" in capsys.readouterr().out
    assert main(["solve", str(tmp_path / "missing.npz")]) == 2
    assert "no such model file" in capsys.readouterr().err


def test_model_command(tmp_path, capsys):
    f = tmp_path / "steps.csv"
    _write_steps(f, [(1, 4, 1, 1.0), (1, 2, 2, -0.2), (2, 3, 1, 0.1)])
    out = tmp_path / "m.npz"
    assert main(["model", str(f), "--task", "wander-1", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "never seen" in text and "(s1, a1)" in text
    assert FrequentistModel.load(out).n_samples == 3


def test_collect_builds_a_model_from_random_steps(tmp_path, capsys):
    out = tmp_path / "rw.npz"
    rc = main(["collect", "random_walk", "--arena", "A", "--steps", "1500", "--seed", "3",
               "--out", str(out), "--keep-run", str(tmp_path / "run")])  # fmt: skip
    assert rc == 0
    m = FrequentistModel.load(out)
    assert m.n_samples == 1500 and (m.n_states, m.n_actions) == (4, 4)
    prov = m.provenance
    assert prov["task"] == "wander-1" and prov["arena"] == "A" and prov["seed"] == 3
    assert prov["counts"] == 1500 and prov["controller"] == "random_walk"
    # uniform actions: each action about a quarter of the steps
    per_action = m.counts.sum(axis=(0, 2)) / 1500
    assert (abs(per_action - 0.25) < 0.05).all()
    # moving forward with no contact and staying free earns the forward reward
    assert m.reward_mean[0, 3, 0] == pytest.approx(1.0)
    # the kept steps.csv rebuilds the very same model
    again = FrequentistModel.from_steps_csv(tmp_path / "run" / "steps.csv", "wander-1")
    assert np.array_equal(again.counts, m.counts)


@pytest.mark.slow
def test_collected_wander1_model_solves_to_table5(tmp_path):
    """Issue 4: a model from 20,000 random steps of wander-1 in arena A solves to Table 5."""
    from nxtsim.analysis.collect import collect_model

    model, _ = collect_model("random_walk", arena="A", steps=20000, seed=0)
    sol = value_iteration(model, 0.9)
    assert sol.policy_sets == controller_info("wander-1").expected
