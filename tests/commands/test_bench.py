"""nxtsim bench's baseline: the minimal pymunk loop runs in the same process and is reported."""

from __future__ import annotations

import json

import pytest
from helpers import cli
from nxtsim.benchmarks.baseline_bench import baseline_loop, baseline_robot

from nxtsim.commands.bench import FIGURES, REALTIME, over_baseline_key


def test_the_baseline_robot_drives_into_the_walls_and_back_out():
    # the loop must do the task's physics, not an idle space: its random walk reaches the walls
    pressed = [hit for _, hit in baseline_robot(steps=600, seed=0)]
    assert 0 < sum(pressed) < len(pressed)
    assert baseline_loop(steps=50) > 0


def test_every_physics_figure_has_a_ratio_key():
    assert set(REALTIME) <= set(FIGURES)
    assert {over_baseline_key(k) for k in REALTIME} == {
        "physics_over_baseline",
        "physics_sonar_over_baseline",
        "wander1_over_baseline",
        "wander3_over_baseline",
    }


@pytest.mark.slow
def test_bench_json_reports_the_baseline():
    out = cli("bench", "--json", "--only", "baseline_steps_per_s")
    assert out.returncode == 0, out.stderr
    figures = json.loads(out.stdout)
    assert figures["baseline_steps_per_s"] > 0


@pytest.mark.slow
def test_the_start_up_figure_times_whole_processes_against_the_minimal_script(tmp_path):
    from nxtsim.benchmarks.minimal_wander import main as minimal
    from nxtsim.benchmarks.startup_bench import startup_times

    minimal(str(tmp_path / "m.csv"), steps=300)  # the reference does the task: it meets walls
    rows = (tmp_path / "m.csv").read_text().splitlines()
    assert len(rows) == 301 and any(r.split(",")[3] != "1" for r in rows[1:])
    figures = startup_times(rounds=1)
    assert set(figures) == {"minimal_script_s", "default_run_s", "default_run_plots_s",
                            "startup_s", "default_run_over_minimal",
                            "default_run_plots_over_minimal"}  # fmt: skip
    assert figures["default_run_plots_s"] > figures["startup_s"] > 0
    assert figures["default_run_over_minimal"] == pytest.approx(
        figures["default_run_s"] / figures["minimal_script_s"]
    )
