"""A teacher's own controller file, in any folder, works everywhere a controller is named
(issue 9)."""

from __future__ import annotations

import json
import textwrap

import gymnasium as gym
import pytest
from gymnasium.utils.env_checker import check_env

import nxtsim.gym  # noqa: F401 - registers the environments
from nxtsim.cli import main
from nxtsim.controller.registry import controller_info, load_controller
from nxtsim.errors import ControllerError

WANDER4 = '''
"""wander-4: wander-2's states with the sonar split into near, medium and far (6 x 4)."""

from nxtsim import QLearningController
from nxtsim.controller.wander import SONAR, bumpers, encoder_reward, start_step, turn_or_go

SPEED = 50  # % power
NEAR_CM = 25  # sonar distance of the near state (cm)
MEDIUM_CM = 60  # sonar distance up to which an obstacle is "medium" (cm)


class Wander4(QLearningController):
    N_STATES = 6
    N_ACTIONS = 4
    STATE_NAMES = ("near", "left contact", "right contact", "front contact", "medium", "far")
    ACTION_NAMES = ("stop", "left-turn", "right-turn", "move forward")
    EXPECTED_POLICY = (
        frozenset({2, 3}), frozenset({3}), frozenset({2}), frozenset({2, 3}),
        frozenset({4}), frozenset({4}),
    )

    def observe_state(self, brick):
        left, right = bumpers(brick)
        self.pressed = (left, right)
        if left or right:
            return 1 + left + 2 * right
        d = brick.sensor_us(SONAR)
        return 1 if d <= NEAR_CM else 5 if d <= MEDIUM_CM else 6

    def execute_action(self, brick, a):
        start_step(brick)
        turn_or_go(brick, a, SPEED)

    def obtain_reward(self, brick, s, a, sp):
        return encoder_reward(brick, *self.pressed)
'''


@pytest.fixture()
def wander4(tmp_path):
    folder = tmp_path / "teacher"
    folder.mkdir()
    path = folder / "wander4.py"
    path.write_text(WANDER4, encoding="utf-8")
    return path


def test_wander4_runs_everywhere(wander4, tmp_path, capsys):
    path = str(wander4)
    info = controller_info(path)
    assert (info.name, info.n_states, info.n_actions) == ("wander4", 6, 4)

    run_dir = tmp_path / "run"
    assert main(["run", path, "--steps", "300", "--out", str(run_dir), "--no-plots"]) == 0
    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["task"] == "wander4" and summary["controller"] == path
    assert summary["steps"] == 300 and len(summary["q"]) == 6
    rows = (run_dir / "steps.csv").read_text().splitlines()[1:]
    assert len(rows) == 300 and {r.split(",")[2] for r in rows} <= {f"s{i}" for i in range(1, 7)}

    model = tmp_path / "wander4.npz"
    assert main(["collect", path, "--steps", "300", "--out", str(model)]) == 0
    capsys.readouterr()
    assert main(["solve", str(model), "--task", path, "--json"]) == 0
    solved = json.loads(capsys.readouterr().out)
    assert solved["task"] == "wander4" and len(solved["policy"]) == 6
    assert isinstance(solved["expected_policy_match"], bool)

    sweep = tmp_path / "sweep"
    args = ["sweep", "--physics", path, "--seeds", "2", "--steps", "150", "--out", str(sweep)]
    assert main([*args, "--workers", "1", "--no-plots", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert len(rows) == 1 and rows[0]["seeds"] == 2


def test_wander4_is_a_gymnasium_env(wander4):
    env = gym.make("nxtsim/Task-v0", task=str(wander4), arena="A", max_steps=50)
    assert env.observation_space.n == 6 and env.action_space.n == 4
    check_env(env.unwrapped, skip_render_check=True)
    obs, _ = env.reset(seed=0)
    total = 0
    for _ in range(50):
        obs, r, terminated, truncated, info = env.step(3)  # move forward
        total += 1
        assert 0 <= obs < 6
    assert truncated and total == 50


def test_loading_a_controller_changes_no_class_and_keeps_sys_path(wander4):
    import sys

    before = list(sys.path)
    cls = load_controller(wander4)
    assert cls.SOURCE == str(wander4) and cls.NAME == "wander4" and sys.path == before
    snapshot = dict(vars(cls))
    assert load_controller(str(wander4)) is cls and dict(vars(cls)) == snapshot  # imported once
    derived = type("Derived", (cls,), {"N_STEPS": 10})
    snapshot = dict(vars(derived))
    assert load_controller(derived) is derived and dict(vars(derived)) == snapshot


def test_a_controller_folder_imports_its_neighbours(tmp_path):
    pkg = tmp_path / "mycontroller"
    pkg.mkdir()
    (pkg / "helpers.py").write_text("N = 3\n")
    (pkg / "__init__.py").write_text(
        textwrap.dedent("""
        from nxtsim import QLearningController
        from .helpers import N

        class Mine(QLearningController):
            N_STATES = N
            N_ACTIONS = 2
    """)
    )
    cls = load_controller(pkg)
    assert (cls.NAME, cls.N_STATES) == ("mycontroller", 3)
    with pytest.raises(ControllerError, match="unknown controller 'nowhere.py'"):
        load_controller("nowhere.py")
