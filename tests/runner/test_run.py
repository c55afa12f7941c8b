"""The run loop: files, determinism, resume, broken controllers, the Octave data file."""

import json
import subprocess
import sys

import numpy as np
import pytest
from helpers import cli

from nxtsim.controller.registry import load_controller
from nxtsim.errors import ControllerError
from nxtsim.runner.octave_log import read_octave_log
from nxtsim.runner.run import STEP_COLUMNS, RunOptions, run_controller


def run(tmp_path, name, **kw):
    kw.setdefault("seed", 0)
    return run_controller(RunOptions(out=str(tmp_path / name), **kw), plots=kw.pop("plots", False))


@pytest.mark.slow
def test_bumper_demo_cli_writes_log_and_trajectory(tmp_path):
    out = tmp_path / "demo"
    proc = cli(
        "run",
        "bumper_demo",
        "--arena",
        "B",
        "--steps",
        "400",
        "--seed",
        "1",
        "--out",
        str(out),
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr
    lines = (out / "steps.csv").read_text().splitlines()
    assert lines[0] == (
        "step,time_ms,enc_left,enc_right,sensor_S1,sensor_S2,sensor_S3,sensor_S4,"
        "battery_mv,x_cm,y_cm,heading_deg"
    )
    assert len(lines) == 401
    assert lines[-1].startswith("400,100000,")
    png = (out / "trajectory.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    # the demo bumps into things and recovers
    pressed = [line.split(",")[5:7] for line in lines[1:]]
    assert any("1" in p for p in pressed)


def test_same_seed_same_csv_other_seed_other_noise(tmp_path):
    a = run(tmp_path, "a", controller="wander-2", steps=300, seed=3)
    b = run(tmp_path, "b", controller="wander-2", steps=300, seed=3)
    c = run(tmp_path, "c", controller="wander-2", steps=300, seed=4)
    ta, tb, tc = ((r.out / "steps.csv").read_bytes() for r in (a, b, c))
    assert ta == tb
    assert ta != tc
    assert (a.out / "summary.json").read_bytes() == (b.out / "summary.json").read_bytes()


def test_bumper_demo_same_seed_byte_identical(tmp_path):
    a = run(tmp_path, "a", controller="bumper_demo", arena="B", steps=200, seed=1)
    b = run(tmp_path, "b", controller="bumper_demo", arena="B", steps=200, seed=1)
    c = run(tmp_path, "c", controller="bumper_demo", arena="B", steps=200, seed=2)
    assert (a.out / "steps.csv").read_bytes() == (b.out / "steps.csv").read_bytes()
    assert (a.out / "steps.csv").read_bytes() != (c.out / "steps.csv").read_bytes()


def test_summary_and_columns(tmp_path):
    r = run(tmp_path, "w1", controller="wander-1", steps=400)
    s = json.loads((r.out / "summary.json").read_text())
    for key in (
        "task",
        "arena",
        "seed",
        "steps",
        "arithmetic",
        "policy",
        "expected_policy_match",
        "learned_at_step",
        "overflow_events",
        "q",
        "v",
        "exploration",
        "frequentist_counts",
    ):
        assert key in s
    assert s["task"] == "wander-1" and s["arena"] == "A" and s["steps"] == 400
    assert set(s["policy"]) == {"s1", "s2", "s3", "s4"}
    assert np.sum(s["frequentist_counts"]) == 400
    header = (r.out / "steps.csv").read_text().splitlines()[0].split(",")
    assert header == STEP_COLUMNS


def test_octave_log_parses_back(tmp_path):
    r = run(tmp_path, "w1", controller="wander-1", steps=300)
    data = read_octave_log(r.out / "wander1.log")
    s = r.summary
    np.testing.assert_array_equal(data["Q_FP"], np.array(s["q_fp"]))
    np.testing.assert_allclose(data["Q"], np.array(s["q"]), atol=1e-9)
    np.testing.assert_allclose(data["V"], np.array(s["v"]), atol=1e-9)
    assert [f"a{a}" for a in data["Policy"]] == list(s["policy"].values())
    np.testing.assert_array_equal(data["frequentist_data"], np.array(s["frequentist_counts"]))
    np.testing.assert_array_equal(data["exploration"], np.array(s["exploration"]))
    assert data["GAMMA"] == 0.9 and data["FP"] == 10000


@pytest.mark.slow
def test_resume_equals_uninterrupted(tmp_path):
    whole = run(tmp_path, "whole", controller="wander-1", steps=1500, checkpoint_every=250)

    stop_at = 1000

    def interrupt(info):
        if info["step"] == stop_at:
            raise KeyboardInterrupt

    part = run_controller(
        RunOptions(
            controller="wander-1",
            steps=1500,
            seed=0,
            out=str(tmp_path / "part"),
            checkpoint_every=250,
        ),
        plots=False,
        on_step=interrupt,
    )
    assert part.status == "interrupted" and part.summary["steps"] == stop_at
    assert len((tmp_path / "part" / "steps.csv").read_text().splitlines()) == stop_at + 1
    ck = json.loads((tmp_path / "part" / "checkpoint.json").read_text())
    assert ck["step"] == stop_at
    resumed = run_controller(resume=tmp_path / "part", plots=False)
    assert resumed.status == "complete"
    for name in ("steps.csv", "summary.json"):
        assert (tmp_path / "part" / name).read_bytes() == (whole.out / name).read_bytes(), name


def test_fixed_and_float_agree_on_the_same_experience(tmp_path):
    """The float learner fed the fixed-point run's own steps learns the same policy, Q within the
    truncation bound.

    (In closed loop the two arithmetics can take different greedy actions at a near-tie, and the
    robot's paths then part: see the README's precision figures.)
    """
    import csv

    from nxtsim.learning.qlearning import Learner

    fixed = run(tmp_path, "fixed", controller="wander-1", steps=2000, arithmetic="fixed")
    flt = Learner(
        4,
        4,
        alpha=0.02,
        gamma=0.9,
        arithmetic="float",
        initial_policy=1,
        rng=np.random.default_rng(0),
    )
    with open(fixed.out / "steps.csv", newline="") as f:
        for row in csv.DictReader(f):
            flt.update(
                int(row["s"][1:]), int(row["a"][1:]), float(row["reward"]), int(row["sp"][1:])
            )
    q_fixed = np.array(fixed.summary["q"])
    assert [f"a{a}" for a in flt.policy] == list(fixed.summary["policy"].values())
    # each update of eq. (10) truncates < 2/FP; through (1 - alpha) Q and gamma V that adds up to
    # at most 2 / (FP alpha (1 - gamma)) = 0.1 (the self-loop's 9.905 instead of 10, README)
    assert np.abs(q_fixed - flt.q).max() <= 2 / (10000 * 0.02 * (1 - 0.9))
    # truncating division only ever loses: the fixed-point Q sits at or below the float one
    assert (q_fixed <= flt.q + 1e-4).all()


BROKEN = {
    "out of range": ("return 7", "returned 7, outside the states 1..4"),
    "wrong type": ("return 's1'", "returned 's1' (str)"),
    "raises": (
        "raise RuntimeError('sensor unplugged')",
        "observe_state() raised RuntimeError: sensor unplugged",
    ),
}


@pytest.mark.slow
@pytest.mark.parametrize("kind", sorted(BROKEN))
def test_broken_controller_messages(tmp_path, kind):
    body, expected = BROKEN[kind]
    path = tmp_path / "broken.py"
    path.write_text(
        "from nxtsim import QLearningController\n\n"
        "class Broken(QLearningController):\n"
        "    N_STATES = 4\n    N_ACTIONS = 2\n"
        "    def observe_state(self, brick):\n"
        f"        {body}\n"
        "    def execute_action(self, brick, a):\n        brick.wait(1)\n"
        "    def obtain_reward(self, brick, s, a, sp):\n        return 0.0\n"
    )
    with pytest.raises(ControllerError) as info:
        run_controller(
            RunOptions(controller=str(path), steps=5, out=str(tmp_path / "r")), plots=False
        )
    msg = str(info.value)
    assert str(path) in msg and "observe_state" in msg and expected in msg, msg
    proc = cli("run", str(path), "--steps", "5", "--out", str(tmp_path / "cli"), timeout=120)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr and expected in proc.stderr


@pytest.mark.slow
def test_default_run_prints_the_papers_table(tmp_path):
    proc = cli("run", "--steps", "300", "--out", str(tmp_path / "d"), timeout=300)
    assert proc.returncode == 0, proc.stderr
    out = proc.stdout
    assert "wander-1 in arena A" in out
    for label in (
        "s1 (no bumper pressed)",
        "s4 (both bumpers pressed)",
        "Expected action",
        "Match",
    ):
        assert label in out
    for f in ("steps.csv", "summary.json", "wander1.log", "learning.png", "trajectory.png"):
        assert (tmp_path / "d" / f).exists(), f


def test_exploit_runs_greedy_without_learning(tmp_path):
    learned = run(tmp_path, "learn", controller="wander-1", steps=600)
    ex = run(tmp_path, "ex", controller="wander-1", steps=100, exploit=str(learned.out))
    assert ex.summary["policy"] == learned.summary["policy"]
    assert ex.summary["q"] == learned.summary["q"]
    rows = (ex.out / "steps.csv").read_text().splitlines()[1:]
    assert all(r.split(",")[6] == "exploit" for r in rows)


def test_debug_pauses_after_each_step_and_q_saves(tmp_path):
    out = tmp_path / "dbg"
    proc = cli(
        "run",
        "--steps",
        "50",
        "--out",
        str(out),
        "--debug",
        "--no-plots",
        input="\n\nq\n",
        timeout=120,
    )
    assert proc.returncode == 130, proc.stderr
    shown = [line for line in proc.stdout.splitlines() if line.startswith("step ")]
    assert [s.split(":")[0] for s in shown] == ["step 1", "step 2", "step 3"]
    assert "Q(s1,:) before" in proc.stdout and "Q(s1,:) after" in proc.stdout
    assert "--resume" in proc.stderr
    assert json.loads((out / "checkpoint.json").read_text())["step"] == 3
    assert len((out / "steps.csv").read_text().splitlines()) == 4


@pytest.mark.slow
@pytest.mark.parametrize("signame,shown", [("SIGTERM", "SIGTERM"), ("SIGINT", "Ctrl-C")])
def test_signal_saves_and_resume_completes(tmp_path, signame, shown):
    """SIGTERM or Ctrl-C stops the run at the end of a step, with its checkpoint; resume ends it."""
    import signal
    import time

    out = tmp_path / "term"
    cmd = [
        sys.executable,
        "-m",
        "nxtsim",
        "run",
        "--steps",
        "20000",
        "--out",
        str(out),
        "--no-plots",
    ]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 60
    while not (out / "steps.csv").exists() or (out / "steps.csv").stat().st_size < 20000:
        assert time.time() < deadline and proc.poll() is None
        time.sleep(0.05)
    proc.send_signal(getattr(signal, signame))
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert f"({shown})" in err and "--resume" in err
    ck = json.loads((out / "checkpoint.json").read_text())
    rows = (out / "steps.csv").read_text().splitlines()
    assert 0 < ck["step"] < 20000 and len(rows) == ck["step"] + 1
    done = cli("run", "--resume", str(out), "--no-plots", timeout=120)
    assert done.returncode == 0, done.stderr
    assert len((out / "steps.csv").read_text().splitlines()) == 20001
    assert json.loads((out / "summary.json").read_text())["status"] == "complete"


@pytest.mark.skipif(not __import__("shutil").which("octave-cli"), reason="octave-cli not installed")
def test_octave_itself_reads_the_data_file(tmp_path):
    """GNU Octave sources the run's .log as the course's scripts do, and sees the same tables."""
    r = run(tmp_path, "oct", controller="wander-2", steps=300)
    script = (
        "source('wander2.log'); printf('%d ', Policy); printf('\\n'); "
        "printf('%.4f ', Q'); printf('\\n'); printf('%d ', size(frequentist_data)); "
        "printf('\\n'); printf('%d\\n', sum(frequentist_data(:)));"
    )
    proc = subprocess.run(
        ["octave-cli", "--no-gui", "--quiet", "--eval", script],
        cwd=r.out,
        capture_output=True,
        text=True,
        timeout=120,
    )
    lines = proc.stdout.splitlines()
    assert len(lines) >= 4, proc.stdout + proc.stderr
    assert [f"a{x}" for x in lines[0].split()] == list(r.summary["policy"].values())
    np.testing.assert_allclose(
        [float(x) for x in lines[1].split()], np.array(r.summary["q"]).ravel(), atol=1e-4
    )
    assert lines[2].split() == ["5", "4", "5"] and int(lines[3]) == 300


@pytest.mark.slow
def test_policy_reached_and_learned_steps_agree_with_the_log(tmp_path):
    from nxtsim.learning.policy import policy_matches
    from nxtsim.runner.steps_csv import parse_policy, read_columns

    expected = load_controller("wander-1").EXPECTED_POLICY
    reached = []
    for seed in range(6):  # runs that reach Table 5 and runs that do not: both must agree
        out = tmp_path / f"w1-{seed}"
        opts = RunOptions(controller="wander-1", steps=600, seed=seed, out=str(out))
        s = run_controller(opts, plots=False).summary
        flags = [policy_matches(parse_policy(p), expected)
                 for p in read_columns(out / "steps.csv", "policy")["policy"]]  # fmt: skip
        first = next((k + 1 for k, f in enumerate(flags) if f), None)
        assert s["policy_reached_at_step"] == first, seed
        reached.append(first is not None)
        if s["learned_at_step"] is not None:
            assert s["policy_reached_at_step"] <= s["learned_at_step"]
            learned = s["learned_at_step"]
            assert all(flags[learned - 1 :]) and (learned == 1 or not flags[learned - 2])
    assert any(reached), "no seed of 0-5 reached Table 5 within 600 steps: the test shows nothing"
