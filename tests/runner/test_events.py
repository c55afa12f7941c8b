"""``--events`` for a controller: scripted sounds in the Simulation's sound field, heard by a sound
sensor a robot file's [[sensors]] places, kept in run.json and summary.json for a resume."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from helpers import cli, one_line_error

from nxtsim.commands.run import robot_overrides
from nxtsim.errors import RunError
from nxtsim.robot.spec import RobotSpec
from nxtsim.runner.run import RunOptions, run_controller

LISTENER = '''
from nxtsim import QLearningController, S1


class Listener(QLearningController):
    """State 2 while the sound sensor on S1 hears more than half its scale."""

    N_STATES, N_ACTIONS, N_STEPS, STEP_TIME = 2, 2, 14, 250

    def observe_state(self, brick):
        return 2 if brick.sensor(S1) > 50 else 1

    def execute_action(self, brick, a):
        pass

    def obtain_reward(self, brick, s, a, sp):
        return 0
'''
ROBOT = """
[[sensors]]
port = "S1"
kind = "sound"

[[sensors]]
port = "S2"
kind = "touch"
side = "right"

[[sensors]]
port = "S3"
kind = "touch"
side = "left"
"""


@pytest.fixture
def listener(tmp_path: Path) -> tuple[Path, Path]:
    controller, robot = tmp_path / "listener.py", tmp_path / "robot.toml"
    controller.write_text(LISTENER)
    robot.write_text(ROBOT)
    return controller, robot


def test_a_robot_file_with_sensor_tables_is_the_same_robot_through_run_json(listener):
    robot = listener[1]
    overrides = robot_overrides(str(robot))
    json.dumps(overrides)  # run.json can hold it
    assert RobotSpec.from_dict(overrides) == RobotSpec.load(robot)


def test_a_clap_is_heard_when_the_script_says(listener, tmp_path):
    controller, robot = listener
    out = tmp_path / "run"
    opts = RunOptions(controller=str(controller), out=str(out), events="2.0:clap",
                      robot=robot_overrides(str(robot)))  # fmt: skip
    run_controller(opts, plots=False)
    rows = (out / "steps.csv").read_text().splitlines()[1:]
    heard = [int(r.split(",")[1]) for r in rows if r.split(",")[4] == "s2"]
    assert heard and all(2000 <= t <= 2250 for t in heard), heard  # a clap is short
    assert json.loads((out / "summary.json").read_text())["events"] == "2.0:clap"
    assert json.loads((out / "run.json").read_text())["events"] == "2.0:clap"
    quiet = tmp_path / "quiet"
    run_controller(RunOptions(controller=str(controller), out=str(quiet),
                              robot=robot_overrides(str(robot))), plots=False)  # fmt: skip
    assert ",s2," not in (quiet / "steps.csv").read_text()
    assert "events" not in json.loads((quiet / "summary.json").read_text())


def test_bad_events_are_refused_before_anything_runs(tmp_path):
    with pytest.raises(RunError, match="--events item '2:bang'"):
        RunOptions(events="2:bang").validate()
    with pytest.raises(RunError, match="a real brick hears its room"):
        RunOptions(events="2:clap", brick="serial:/dev/null").validate()
    line = one_line_error(cli("run", "--events", "1:clap", "--brick", "serial:/dev/null",
                              "--out", str(tmp_path / "r")))  # fmt: skip
    assert "--events" in line and "real brick" in line
    assert not (tmp_path / "r").exists()
