"""nxtsim analyze overflow|precision|memory (paper 5.1), from the project's own arithmetic."""

from __future__ import annotations

import json

import pytest

from nxtsim.analysis.fixedpoint_study import TABLE4_PAPER, converge_fixed, memory_study
from nxtsim.cli import main


def _json(capsys, argv):
    assert main(argv) == 0
    return json.loads(capsys.readouterr().out)


@pytest.mark.slow
def test_overflow_json_equals_table4_and_flags_099(capsys):
    out = _json(capsys, ["analyze", "overflow", "--json"])
    rows = {r["gamma"]: r for r in out["rows"]}
    assert sorted(rows) == [0.5, 0.6, 0.7, 0.8, 0.9, 0.95, 0.99]
    for g, paper in TABLE4_PAPER.items():
        assert rows[g]["q_max"] == pytest.approx(paper, abs=0.005)  # the paper's 2-3 digits
    assert rows[0.99]["fits_32bit"] is False and rows[0.99]["brick_overflows"] > 0
    assert rows[0.95]["fits_32bit"] is True and rows[0.95]["brick_overflows"] == 0
    assert all(rows[g]["fits_32bit"] for g in (0.5, 0.6, 0.7, 0.8, 0.9))
    # (FP - alpha_FP) * Q_FP at the limit: 9800 * 200000 for gamma 0.95
    assert rows[0.95]["max_intermediate"] == 9800 * 200000
    assert rows[0.9]["q_fixed"] == pytest.approx(9.905, abs=0.001)  # truncation bias
    first = rows[0.99]["brick_first_overflow"]
    assert 21.6 < first["q"] < 22.0
    sr = out["safe_region"]
    by_fp = {x["fp"]: x["max_gamma"] for x in sr["max_gamma_by_fp"]}
    assert 0.95 <= by_fp[10000] < 0.99


@pytest.mark.slow
def test_overflow_other_widths(capsys):
    out = _json(capsys, ["analyze", "overflow", "--bits", "64", "--json"])
    rows = {r["gamma"]: r for r in out["rows"]}
    assert rows[0.99]["fits_64bit"] is True and rows[0.99]["brick_overflows"] == 0
    assert rows[0.99]["fits_32bit"] is False
    out = _json(capsys, ["analyze", "overflow", "--fp", "1000", "--json"])
    assert all(r["fits_32bit"] for r in out["rows"])
    assert main(["analyze", "overflow", "--bits", "3"]) == 2


def test_converge_fixed_by_hand():
    res = converge_fixed(0.5, fp=100, alpha=0.5)
    # Q_{k+1} = 50*Q/100 + 50*(100 + 50*Q/100)/100 converges to an exact fixed point
    q = 0
    while True:
        new = 50 * q // 100 + 50 * (100 + 50 * q // 100) // 100
        if new == q:
            break
        q = new
    assert res["converged"] and res["q"] == q


def test_precision_json(capsys):
    out = _json(capsys, ["analyze", "precision", "--steps", "800", "--seeds", "6", "--json"])
    assert 0.0 < out["max_abs_dq"] < 0.5
    assert out["mean_dq"] < 0  # truncation pulls Q down
    assert 0.0 <= out["policy_agreement"] <= 1.0
    sl = out["self_loop"]
    assert sl["q_fixed"] == pytest.approx(9.905, abs=0.001)
    assert sl["q_float"] == pytest.approx(10.0, abs=1e-6)
    assert main(["analyze", "precision", "/nonexistent.npz"]) == 2


def test_memory(capsys):
    out = _json(capsys, ["analyze", "memory", "--json"])
    rows = {r["task"]: r for r in out["rows"]}
    w3 = rows["wander-3"]
    assert w3["bytes"]["Q"] == 16 * 9 * 4 and w3["bytes"]["frequentist"] == 16 * 9 * 16 * 4
    assert w3["learning_percent"] < 2.0  # the paper's "< 2 %"
    assert w3["total_percent"] > 10.0  # the frequentist counts change that
    assert memory_study(["wander-1"])["rows"][0]["learning_bytes"] == (16 + 4 + 4 + 16) * 4
    assert main(["analyze", "memory"]) == 0
