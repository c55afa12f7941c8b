"""nxtsim calibrate from a "real" log: a non-default robot behind the emulated brick, driven over a
real pseudo-terminal by SerialBrick, calibrated from that log alone.

The robots (docs/physics.md, "What one real log settles"):

* ``STIFF``: stiff buttons far apart (touch force 3 N, buttons 8 cm apart): a spin towards the
  contact frees the bar ~0.95 of the time (found by scanning the four contact numbers and the
  motor speed one by one, then in pairs, for the shares of ``nxtsim analyze contacts``);
* ``GRIPPY``: a slow, lagging robot with grippy wheels and rough walls, soft buttons far apart
  (7 numbers away from the default): spins free the bar only ~0.6-0.7 of the time.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from helpers import cli

from nxtsim.analysis.contact_fit import CONTACT_BOX
from nxtsim.robot.spec import FIELD_RANGES

STIFF = {"touch_force_n": 3.0, "bumper_overlap_cm": 4.0}
GRIPPY = {
    "wheel_mu": 1.5,
    "wall_friction": 1.0,
    "bumper_overlap_cm": 4.0,
    "touch_force_n": 0.5,
    "motor_speed_per_volt_dps": 80.0,
    "motor_time_constant_ms": 90.0,
    "motor_gain_right": 0.97,
}
#: 10 x real time: the fastest the emulated brick stays faithful on a loaded 2-core machine (at
#: 20 x the link's round trips already add ~60 ms of brick time to every command)
SCALE = "10"
STEPS = "2500"
TURNS = [(s, a) for s in ("s2", "s3") for a in ("a2", "a3")]


def _toml(fields: dict, path: Path) -> Path:
    path.write_text("".join(f"{k} = {v!r}\n" for k, v in fields.items()))
    return path


def _start_serving(robot: Path) -> tuple[subprocess.Popen, str]:
    """``nxtsim serve --pty --robot ROBOT``; its output goes to a file (a pipe nobody reads
    could fill up and stall the brick), whose first line names the device."""
    log = robot.with_suffix(".serve.log")
    with open(log, "w") as out:
        proc = subprocess.Popen(
            [sys.executable, "-m", "nxtsim", "serve", "--pty", "--time-scale", SCALE,
             "--robot", str(robot)],
            stdout=out, stderr=subprocess.STDOUT, text=True,
        )  # fmt: skip
    deadline = time.monotonic() + 30.0
    while time.monotonic() < deadline:
        first = log.read_text().partition("\n")[0]
        if first.startswith("device: "):
            return proc, first.split(": ", 1)[1].strip()
        assert proc.poll() is None, log.read_text()
        time.sleep(0.1)
    _stop(proc)
    raise AssertionError("nxtsim serve printed no device within 30 s")


def _stop(proc: subprocess.Popen) -> None:
    proc.send_signal(signal.SIGTERM)
    try:
        proc.wait(10)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait(5)


def _real_logs(robots: dict[str, Path], base: Path) -> dict[str, Path]:
    """Both robots' 2500-step random walks over their own pty, at the same time."""
    served = {name: _start_serving(path) for name, path in robots.items()}
    runs = {}
    try:
        for name, (_, dev) in served.items():
            runs[name] = subprocess.Popen(
                [sys.executable, "-m", "nxtsim", "run", "random_walk", "--brick", f"serial:{dev}",
                 "--steps", STEPS, "--time-scale", SCALE, "--no-plots", "--out",
                 str(base / name)],
                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
            )  # fmt: skip
        for run in runs.values():
            _, err = run.communicate(timeout=600)
            assert run.returncode == 0, err
    finally:
        for proc, _ in served.values():
            _stop(proc)
    return {name: base / name for name in robots}


#: random-walk steps of the contact study that measures a robot's freeing shares: ~1,600 turns
#: from each of s2 and s3 per action, so each share is known to about 0.012 (one standard error)
#: and the fitted robot's against the true one's to about 0.017, well inside the 0.10 compared
SHARE_STEPS = "60000"


def _turn_shares(robot: Path) -> dict[tuple[str, str], float]:
    done = cli("analyze", "contacts", "wander-1", "--robot", str(robot), "--json", "--steps",
               SHARE_STEPS, "--seed", "7", "--png", str(robot.with_suffix(".png")), timeout=300)  # fmt: skip
    assert done.returncode == 0, done.stderr
    rows = json.loads(done.stdout)["rows"]
    return {
        (r["state"], r["action"]): r["freed"] for r in rows if (r["state"], r["action"]) in TURNS
    }


@pytest.mark.slow
@pytest.mark.skipif(
    os.environ.get("NXTSIM_REALTIME_TESTS") != "1",
    reason="two 2500-step logs in real time, then their calibrations: about 4 minutes on an idle "
    "2-core machine, more than the suite's budget (run it with NXTSIM_REALTIME_TESTS=1)",
)
def test_calibrated_robots_free_the_bar_as_the_real_ones_do(tmp_path):
    robots = {"stiff": _toml(STIFF, tmp_path / "stiff.toml"),
              "grippy": _toml(GRIPPY, tmp_path / "grippy.toml")}  # fmt: skip
    logs = _real_logs(robots, tmp_path)
    for name, folder in logs.items():
        assert json.loads((folder / "summary.json").read_text())["brick"].startswith("serial:")
        fitted = tmp_path / f"{name}-fitted.toml"
        started = time.perf_counter()
        done = cli("calibrate", str(folder), "--out", str(fitted), timeout=600)
        assert done.returncode == 0, done.stderr
        assert time.perf_counter() - started < 300
        assert (tmp_path / "calibration.png").read_bytes()[:4] == b"\x89PNG"
        report = (tmp_path / "calibration.txt").read_text()
        assert "contact table" in report and "not pinned down by the log(s):" in report
        true, got = _turn_shares(robots[name]), _turn_shares(fitted)
        shares = {f"{s} {a}": [true[(s, a)], got[(s, a)]] for s, a in TURNS}
        (tmp_path / f"{name}-shares.json").write_text(json.dumps(shares))  # true, fitted
        for cell in TURNS:
            assert abs(got[cell] - true[cell]) <= 0.10, (name, cell, got, true)
        if name == "stiff":  # the spin towards the contact frees the bar ~0.95 of the time
            assert true[("s2", "a2")] > 0.9 and true[("s3", "a3")] > 0.9
    done = cli("reproduce", "--robot", str(tmp_path / "grippy-fitted.toml"), "--seeds", "1",
               "--workers", "2", "--out", str(tmp_path / "r.md"), timeout=900)  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert "Robot overrides" in (tmp_path / "r.md").read_text()


@pytest.fixture(scope="module")
def short_log(tmp_path_factory) -> Path:
    """A simulated random walk of a non-default robot: motors to recover, few contacts."""
    from nxtsim.runner.run import RunOptions, run_controller

    out = tmp_path_factory.mktemp("cal") / "walk"
    robot = {"motor_speed_per_volt_dps": 120.0, "motor_time_constant_ms": 30.0,
             "motor_gain_right": 0.98}  # fmt: skip
    run_controller(RunOptions(controller="random_walk", steps=300, seed=2, out=str(out), robot=robot),
             plots=False)  # fmt: skip
    return out


def test_the_motors_are_recovered_and_too_few_contacts_keep_the_defaults(short_log, tmp_path):
    from nxtsim.analysis.calibration import CalibrationOptions, calibrate_runs
    from nxtsim.analysis.calibration_report import report_text, robot_toml
    from nxtsim.robot.spec import RobotSpec

    cal = calibrate_runs([short_log], CalibrationOptions())
    assert cal.fields["motor_speed_per_volt_dps"] == pytest.approx(120.0, rel=0.01)
    assert cal.fields["motor_time_constant_ms"] == pytest.approx(30.0, abs=1.0)
    assert cal.fields["motor_gain_right"] == pytest.approx(0.98, abs=0.003)
    assert cal.contacts is None and set(CONTACT_BOX) <= set(cal.not_pinned())
    assert "only" in cal.notes["wall_friction"] and "steps begun in contact" in report_text(cal)
    path = tmp_path / "robot.toml"
    path.write_text(robot_toml(cal))
    spec = RobotSpec.load(path)  # the file nxtsim run --robot reads
    assert spec.wall_friction == RobotSpec().wall_friction
    assert spec.motor_speed_per_volt_dps == cal.fields["motor_speed_per_volt_dps"]


@pytest.mark.slow
def test_same_log_and_seed_give_the_same_file(tmp_path):
    log = tmp_path / "walk"
    done = cli("run", "random_walk", "--steps", "2500", "--seed", "1", "--out", str(log),
               "--no-plots")  # fmt: skip
    assert done.returncode == 0, done.stderr
    texts = []
    for k in range(2):
        out = tmp_path / f"fit{k}" / "robot.toml"
        out.parent.mkdir()
        done = cli("calibrate", str(log), "--out", str(out), "--design", "16", "--sim-steps",
                   "1000", "--check-steps", "1000", "--jobs", str(k + 1), timeout=300)  # fmt: skip
        assert done.returncode == 0, done.stderr
        texts.append(out.read_text())
    assert "bootstrap interval" in texts[0]  # the contact numbers were fitted
    assert texts[0] == texts[1]  # also whatever the number of worker processes


@pytest.mark.slow
def test_bad_folders_get_a_clear_error(tmp_path, short_log):
    empty = tmp_path / "empty"
    empty.mkdir()
    done = cli("calibrate", str(empty))
    assert done.returncode != 0 and "no steps.csv: not a run folder" in done.stderr
    assert "Traceback" not in done.stderr
    done = cli("calibrate", str(tmp_path / "nowhere"))
    assert "no such run folder" in done.stderr
    lone = tmp_path / "lone"
    lone.mkdir()
    (lone / "steps.csv").write_text((short_log / "steps.csv").read_text())
    done = cli("calibrate", str(lone))
    assert "no summary.json" in done.stderr
    few = tmp_path / "few"
    few.mkdir()
    lines = (short_log / "steps.csv").read_text().splitlines()[:50]
    (few / "steps.csv").write_text("\n".join(lines) + "\n")
    (few / "summary.json").write_text((short_log / "summary.json").read_text())
    done = cli("calibrate", str(few))
    assert "49 steps; calibration needs at least 200" in done.stderr


def test_the_search_box_is_inside_the_allowed_ranges():
    for name, (low, high, _) in CONTACT_BOX.items():
        allowed = FIELD_RANGES[name]
        assert allowed.low <= low < high <= allowed.high


def test_serve_refuses_a_bad_robot_file(tmp_path):
    bad = _toml({"touch_force_n": 50.0}, tmp_path / "bad.toml")
    done = cli("serve", "--pty", "--robot", str(bad), timeout=60)
    assert done.returncode != 0 and "touch_force_n" in done.stderr and "out of range" in done.stderr


def _as_linked_log(folder: Path, into: Path, latency_ms: float, time_scale: float) -> Path:
    """``folder``'s run presented as a real brick's log over a link whose round trips took
    ``latency_ms`` of wall time at ``time_scale`` (what SerialBrick writes in summary.json)."""
    into.mkdir()
    for name in ("steps.csv", "run.json"):
        (into / name).write_bytes((folder / name).read_bytes())
    summary = json.loads((folder / "summary.json").read_text())
    summary["brick"] = "serial:/dev/pts/9"
    summary["link"] = {"time_scale": time_scale, "latency_ms": {"mean": latency_ms}}
    (into / "summary.json").write_text(json.dumps(summary))
    return into


@pytest.mark.slow
def test_the_links_delay_is_taken_out_of_the_time_constants(tmp_path):
    """A robot driven with its commands 30 ms late: the link's measured delay (3 ms round trips
    at 10 x) goes into the motor fit, so the time constant found is the motor's own, and the
    robot file has no latency (the robot under NXC on the brick has no link)."""
    from nxtsim.analysis.calibration import CalibrationOptions, calibrate_runs
    from nxtsim.analysis.real_log import read_run
    from nxtsim.runner.run import RunOptions, run_controller

    robot = {"motor_time_constant_ms": 30.0, "command_latency_ms": 30.0}
    run_controller(RunOptions(controller="random_walk", steps=400, seed=4, out=str(tmp_path / "sim"),
                        robot=robot), plots=False)  # fmt: skip
    linked = _as_linked_log(tmp_path / "sim", tmp_path / "linked", 3.0, 10.0)
    assert read_run(linked).link_delay_ms == pytest.approx(30.0)
    unlinked = _as_linked_log(tmp_path / "sim", tmp_path / "unlinked", 0.0, 10.0)
    only_motors = CalibrationOptions(motors_only=True)
    cal = calibrate_runs([linked], only_motors)
    assert cal.fields["motor_time_constant_ms"] == pytest.approx(30.0, abs=2.0)
    assert "command_latency_ms" not in cal.fields  # the default 0 is written
    assert "30 ms of brick time" in cal.notes["command_latency_ms"]
    assert "command_latency_ms" not in cal.not_pinned()
    blind = calibrate_runs([unlinked], only_motors)  # the delay unknown: the lag absorbs it
    assert blind.fields["motor_time_constant_ms"] > 45.0
