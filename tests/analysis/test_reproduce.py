"""nxtsim reproduce: the paper's experiments run and land in the report."""

import json
import subprocess
import sys

import pytest
from helpers import cli

from nxtsim.analysis.reproduce import CASES, format_report, reproduce, run_case


@pytest.mark.slow
def test_every_case_runs_and_is_reported():
    results = reproduce(seeds=1, workers=1)
    assert [(r["task"], r["arena"]) for r in results] == [(c.task, c.arena) for c in CASES]
    report = format_report(results, 1)
    for c in CASES:
        assert f"| {c.task} | {c.arena} | {c.steps} |" in report
    w1 = results[0]
    assert w1["match"] in (True, False) and w1["longest_stuck_steps"] >= 0
    if w1["learned_at_step"] is not None:
        assert w1["policy_reached_at_step"] <= w1["learned_at_step"]
    assert "first reached at step" in report


def test_robot_overrides_reach_the_runs():
    plain = run_case(("wander-1", "A", 300, 0))
    late = run_case(("wander-1", "A", 300, 0, {"command_latency_ms": 60.0}))
    assert plain["net_turn_deg"] != late["net_turn_deg"]


@pytest.mark.slow
def test_cli_writes_the_markdown(tmp_path):
    out = tmp_path / "r.md"
    proc = cli("reproduce", "--seeds", "1", "--workers", "2", "--out", str(out), timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert out.read_text().startswith("Simulator figures over 1 seeds")
    assert "| wander-3 | C | 2000 |" in proc.stdout


def test_wilson_interval_matches_a_known_value_and_scipy():
    from scipy.stats import binomtest, norm

    from nxtsim.analysis.contacts import wilson_interval

    lo, hi = wilson_interval(7, 20)  # by hand: centre 0.3742, half-width 0.1930
    assert lo == pytest.approx(0.1812, abs=1e-4) and hi == pytest.approx(0.5671, abs=1e-4)
    for k, n in ((0, 20), (3, 20), (20, 20), (11, 40)):
        ci = binomtest(k, n).proportion_ci(method="wilson")
        exact = wilson_interval(k, n, z=float(norm.ppf(0.975)))  # scipy's z, not 1.96
        assert exact == pytest.approx((ci.low, ci.high), abs=1e-12)
        assert wilson_interval(k, n) == pytest.approx(exact, abs=1e-6)


def test_the_same_seed_draws_the_same_robot_inside_the_ranges():
    from nxtsim.analysis.vary import BLOCK, draw_robots
    from nxtsim.robot.sources import ESTIMATED

    block = draw_robots(range(BLOCK))
    assert draw_robots([7])[7] == block[7]  # whatever the other seeds of the call
    assert draw_robots([BLOCK + 7])[BLOCK + 7] != block[7]  # another block, another hypercube
    for name, est in ESTIMATED.items():
        values = sorted(r[name] for r in block.values())
        assert est.low <= values[0] and values[-1] <= est.high, name
        if isinstance(values[0], float):  # Latin: one draw in each twentieth of the range
            strata = {int((v - est.low) / (est.high - est.low) * BLOCK) for v in values}
            assert strata == set(range(BLOCK)), name
    pinned = draw_robots([7], frozenset({"touch_force_n"}))[7]
    assert "touch_force_n" not in pinned
    assert pinned == {k: v for k, v in block[7].items() if k != "touch_force_n"}


def test_spearman_against_scipy_and_the_ranking_order():
    from scipy.stats import spearmanr

    from nxtsim.analysis.vary import sensitivity, spearman

    x = [0.3, 0.1, 0.9, 0.5, 0.7, 0.2]
    y = [0, 0, 1, 1, 1, 0]
    assert spearman(x, y) == pytest.approx(spearmanr(x, y).statistic)
    assert spearman(x, [1] * 6) is None
    seeds = list(range(6))
    robots = {s: {"touch_force_n": x[s], "wall_friction": x[::-1][s]} for s in seeds}
    results = [{"task": c.task, "arena": c.arena, "seed": s, "match": bool(y[s]),
                "net_turn_deg": -1.0 if y[s] else 1.0} for c in CASES for s in seeds]  # fmt: skip
    ranking = sensitivity(results, robots)
    assert [r["parameter"] for r in ranking] == ["touch_force_n", "wall_friction"]
    assert ranking[0]["table5"] == pytest.approx(spearman(x, y))


@pytest.mark.slow
def test_vary_json_intervals_match_a_direct_count(tmp_path):
    from nxtsim.analysis.contacts import wilson_interval

    out = tmp_path / "r.md"
    proc = cli("reproduce", "--vary", "--seeds", "2", "--first-seed", "5", "--workers", "2",
               "--json", "--out", str(out), timeout=300)  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    figures = json.loads(proc.stdout)
    assert [(e["task"], e["arena"]) for e in figures["experiments"]] == [
        (c.task, c.arena) for c in CASES
    ]
    drawn = {r["seed"]: r["robot"] for r in figures["runs"]}
    assert sorted(drawn) == [5, 6] and drawn[5] != drawn[6]
    for e in figures["experiments"]:
        case = next(c for c in CASES if c.key == e["key"])
        # rerun each seed on its drawn robot: the count and the interval follow from these runs
        direct = [case.succeeded(run_case((case.task, case.arena, case.steps, s, drawn[s])))
                  for s in e["seeds"]]  # fmt: skip
        assert e["outcomes"] == [int(d) for d in direct]
        assert (e["matched"], e["runs"]) == (sum(direct), 2)
        assert e["ci"] == pytest.approx(list(wilson_interval(sum(direct), 2)))
    names = {s["parameter"] for s in figures["sensitivity"]}
    assert names == set(drawn[5])
    assert (tmp_path / "sensitivity.png").stat().st_size > 10_000
    assert out.read_text().startswith("Simulator figures over 2 seeds (5..6), each run")


def test_bad_seeds_are_refused():
    proc = cli("reproduce", "--vary", "--first-seed", "-3", "--seeds", "2")
    assert proc.returncode != 0 and "--first-seed -3" in proc.stderr


@pytest.mark.slow
def test_nxtsim_run_does_not_import_scipy(tmp_path):
    code = ("import sys; from nxtsim.cli import main; "
            f"main(['run', '--steps', '3', '--no-plots', '--out', {str(tmp_path / 'r')!r}]); "
            "print('scipy' in sys.modules)")  # fmt: skip
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=120)  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip().splitlines()[-1] == "False"
