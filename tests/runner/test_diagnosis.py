"""A run that does not learn its expected policy says why, from its own log and summary."""

from __future__ import annotations

import pytest
from helpers import cli

from nxtsim.runner.diagnosis import why_not_learned
from nxtsim.runner.run import RunOptions, run_controller


def _run(tmp_path, seed):
    result = run_controller(RunOptions(seed=seed, out=str(tmp_path / f"s{seed}")), plots=False)
    return result.summary, result.out / "steps.csv"


def test_a_run_that_locked_in_says_which_state_and_why(tmp_path):
    summary, steps = _run(tmp_path, 0)
    assert not summary["expected_policy_match"]
    lines = why_not_learned(summary, steps)
    wrong = [
        s for s, want in summary["expected_policy"].items() if summary["policy"][s] not in want
    ]
    assert lines[0].startswith(f"{wrong[0]} learned {summary['policy'][wrong[0]]}, not ")
    i = int(wrong[0][1:]) - 1
    for a in summary["expected_policy"][wrong[0]]:  # the counts are the summary's own
        assert f"{a} {summary['exploration'][i][int(a[1:]) - 1]} times" in lines[0]
    first = next(r for r in steps.read_text().splitlines()[1:]
                 if r.split(",")[2:4] == [wrong[0], summary["policy"][wrong[0]]])  # fmt: skip
    assert f"(step {first.split(',')[0]})" in lines[0]
    assert "--alpha-schedule inverse-visits" in lines[-1] and "reproduce --vary" in lines[-1]


def test_a_run_that_learned_says_nothing_more(tmp_path):
    summary, steps = _run(tmp_path, 2)
    assert summary["expected_policy_match"]
    assert why_not_learned(summary, steps) == []


@pytest.mark.slow
def test_nxtsim_run_prints_it_under_the_verdict(tmp_path):
    done = cli("run", "--no-plots", "--out", str(tmp_path / "run"))
    assert done.returncode == 0, done.stderr
    verdict = done.stdout.split("expected policy: not matched", 1)[1].splitlines()
    assert verdict[1].startswith("  s") and "learned" in verdict[1]
