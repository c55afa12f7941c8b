"""reproduce --claims: wander-3's drift ablation and "C learns better than A", measured."""

import json

import pytest
from helpers import cli

from nxtsim.analysis.claims import EVAL_STEPS, drift_variant, evaluate_policy
from nxtsim.robot.spec import RobotSpec


def _deadbands(spec: RobotSpec) -> tuple[float, float]:
    return spec.motor_deadband_v, spec.motor_deadband_v + spec.motor_deadband_extra_right_v


def test_drift_variants_remove_and_mirror_the_drift():
    base = {"motor_gain_right": 0.985, "motor_deadband_extra_right_v": 0.1}
    spec = RobotSpec.from_dict(base)
    none = RobotSpec.from_dict(drift_variant(base, "none"))
    assert none.motor_gain_left == none.motor_gain_right
    assert _deadbands(none)[0] == _deadbands(none)[1]
    mirrored = RobotSpec.from_dict(drift_variant(base, "mirrored"))
    assert (mirrored.motor_gain_left, mirrored.motor_gain_right) == (
        spec.motor_gain_right, spec.motor_gain_left)  # fmt: skip
    assert _deadbands(mirrored) == pytest.approx(_deadbands(spec)[::-1])
    assert drift_variant(base, "default") == base
    with pytest.raises(ValueError):
        drift_variant(base, "sideways")


def test_a_greedy_evaluation_is_a_deterministic_reward_per_step():
    forward = [5] * 16  # a5: both wheels forward, in every state
    still = [1] * 16  # a1: both stopped
    a = evaluate_policy(("A", 0, {}, forward))
    assert a == evaluate_policy(("A", 0, {}, forward))
    assert -0.7 <= a <= 1.0
    assert evaluate_policy(("A", 0, {}, still)) == 0.0  # no motion, no contact: reward 0
    assert EVAL_STEPS >= 100


@pytest.mark.slow
def test_cli_claims_json_counts_the_runs(tmp_path):
    proc = cli("reproduce", "--claims", "--seeds", "2", "--workers", "2", "--json",
               "--out", str(tmp_path / "r.md"), timeout=600)  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    figures = json.loads(proc.stdout)
    claims = figures["claims"]
    by = {(d["drift"], d["arena"]): d for d in claims["drift_ablation"]}
    assert set(by) == {(v, a) for v in ("default", "none", "mirrored") for a in ("A", "C")}
    for exp in figures["experiments"]:
        if exp["task"] == "wander-3":  # the default drift's row is reproduce's own count
            row = by[("default", exp["arena"])]
            assert (row["clockwise"], row["runs"]) == (exp["matched"], exp["runs"])
    scores = claims["c_better_than_a"]
    own = {e["trained_in"]: e for e in scores["by_arena"] if e["evaluated_in"] != "B"}
    diff = sum(own["C"]["scores"]) / 2 - sum(own["A"]["scores"]) / 2
    assert scores["difference_own"]["c_minus_a"] == pytest.approx(diff)
    lo, hi = scores["difference_own"]["ci"]
    assert lo <= diff <= hi
    assert "clockwise share by drift" in (tmp_path / "r.md").read_text()
