"""What ``nxtsim run`` prints: the files it wrote and no others, an exploitation run as such, and a
warning when the battery runs below where the motors still move the robot."""

from __future__ import annotations

import json
import re

import pytest
from helpers import cli


def files_line(stdout: str, out) -> list[str]:
    m = re.search(rf"^files: {re.escape(str(out))}/ \((.*)\)$", stdout, re.M)
    assert m, stdout
    return m.group(1).split(", ")


@pytest.mark.slow
def test_files_line_lists_exactly_the_files_written(tmp_path):
    for extra, name in (([], "plots"), (["--no-plots"], "noplots")):
        out = tmp_path / name
        proc = cli("run", "--steps", "150", "--out", str(out), *extra, timeout=120)
        assert proc.returncode == 0, proc.stderr
        listed = files_line(proc.stdout, out)
        assert all((out / f).is_file() for f in listed), listed
        pictures = sorted(p.name for p in out.glob("*.png"))
        assert sorted(f for f in listed if f.endswith(".png")) == pictures
        assert pictures == ([] if extra else ["learning.png", "trajectory.png"])


@pytest.mark.slow
def test_exploit_says_it_is_an_exploitation_run_and_shows_its_reward(tmp_path):
    learned = tmp_path / "learned"
    assert cli("run", "--steps", "300", "--out", str(learned), "--no-plots").returncode == 0
    out = tmp_path / "exploit"
    proc = cli("run", "--exploit", str(learned), "--steps", "200", "--out", str(out),
               "--no-plots", timeout=120)  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert f"exploitation run: the greedy policy learned in {learned}" in proc.stdout
    assert "learned at step" not in proc.stdout
    rewards = [
        float(line.split(",")[5]) for line in (out / "steps.csv").read_text().splitlines()[1:]
    ]
    shown = re.search(r"^reward: (\S+) over 200 steps \((\S+) per step\)$", proc.stdout, re.M)
    assert shown, proc.stdout
    assert float(shown.group(1)) == pytest.approx(sum(rewards), rel=1e-5)
    assert float(shown.group(2)) == round(sum(rewards) / 200, 3)


@pytest.mark.slow
def test_a_battery_below_the_motors_stall_voltage_is_warned_and_the_robot_stands(tmp_path):
    """A deadband of 4.5 V at wander-1's 80 % power needs (4.5 + 0.06) / 0.8 = 5.7 V: at 5 V the
    wheels never turn (the encoders stay 0), and the run says so; at 9.4 V nothing is said."""
    robot = tmp_path / "weak.toml"
    robot.write_text("motor_deadband_v = 4.5\n")
    out = tmp_path / "flat"
    proc = cli("run", "--robot", str(robot), "--battery", "5", "--steps", "100", "--out", str(out),
               "--no-plots", timeout=120)  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert "warning: from step 1 the battery read below 5.70 V, where the controller's wheel powers no " \
           "longer turn the motors" in proc.stderr  # fmt: skip
    summary = json.loads((out / "summary.json").read_text())
    assert summary["motor_stall_battery_v"] == 5.7 and summary["motor_stall_at_step"] == 1
    encoders = {
        tuple(line.split(",")[10:12]) for line in (out / "steps.csv").read_text().splitlines()[1:]
    }
    assert encoders == {("0", "0")}  # below that voltage the robot does not move: physics agrees
    fresh = cli("run", "--robot", str(robot), "--steps", "100", "--out", str(tmp_path / "fresh"),
                "--no-plots", timeout=120)  # fmt: skip
    assert fresh.returncode == 0 and "warning" not in fresh.stderr, fresh.stderr
    moved = json.loads((tmp_path / "fresh" / "summary.json").read_text())
    assert moved["motor_stall_at_step"] is None and moved["battery_min_v"] > 5.7


@pytest.mark.slow
def test_the_readmes_first_session_is_what_nxtsim_run_prints(tmp_path):
    """README.md's "A first session" block, but for the speed and the folder's time stamp."""
    from pathlib import Path

    readme = (Path(__file__).resolve().parents[2] / "README.md").read_text(encoding="utf-8")
    shown = re.search(r"```\n\$ nxtsim run\n(.*?)```", readme, re.S).group(1)
    proc = cli("run", "--out", str(tmp_path / "first"), timeout=120)
    assert proc.returncode == 0, proc.stderr

    def normal(text: str, folder: str) -> str:
        text = re.sub(r"[\d,]+ steps/s", "N steps/s", text)
        return re.sub(r"^files: \S+/ ", f"files: {folder}/ ", text, flags=re.M).strip()

    assert normal(proc.stdout, "RUN") == normal(shown, "RUN")
