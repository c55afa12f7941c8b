"""The Gymnasium environments pass gymnasium's own checker and behave like the tasks."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import nxtsim.gym  # noqa: F401  (registers the environments)


@pytest.mark.parametrize(
    "env_id,n_states,n_actions",
    [("nxtsim/Wander1-v0", 4, 4), ("nxtsim/Wander2-v0", 5, 4), ("nxtsim/Wander3-v0", 16, 9)],
)
def test_check_env_and_spaces(env_id, n_states, n_actions):
    env = gym.make(env_id)
    assert env.observation_space.n == n_states and env.action_space.n == n_actions
    check_env(env.unwrapped, skip_render_check=True)


def test_seeded_reset_is_reproducible_and_truncates():
    def rollout(seed):
        env = gym.make("nxtsim/Wander1-v0", max_steps=40)
        obs, _ = env.reset(seed=seed)
        rng = np.random.default_rng(0)
        out = [obs]
        truncated = False
        while not truncated:
            obs, r, terminated, truncated, info = env.step(int(rng.integers(4)))
            out.append((obs, r, info["pose"]))
            assert not terminated
        return out

    a, b = rollout(5), rollout(5)
    assert a == b and len(a) == 41


def test_forward_in_the_open_earns_the_forward_reward():
    env = gym.make("nxtsim/Wander1-v0", arena="C")
    obs, _ = env.reset(seed=0)
    assert obs == 0  # s1: no bumper pressed
    obs, r, *_ = env.step(3)  # a4: forward
    assert r == 1.0


def test_rgb_array_render_shows_the_robot():
    env = gym.make("nxtsim/Wander1-v0", render_mode="rgb_array")
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (480, 480, 3) and frame.dtype == np.uint8
    # the robot (drawn in colours the empty floor does not have) sits in the middle of arena A
    floor = frame[5, 5]
    centre = frame[200:280, 200:280].reshape(-1, 3)
    assert (np.abs(centre.astype(int) - floor.astype(int)).sum(axis=1) > 60).mean() > 0.05
