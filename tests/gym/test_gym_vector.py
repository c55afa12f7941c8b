"""The vector Gymnasium environment equals Gymnasium's own SyncVectorEnv of the single ones."""

from __future__ import annotations

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium")
from gymnasium.utils.env_checker import data_equivalence  # noqa: E402

import nxtsim.gym  # noqa: E402,F401 - registers the environments


@pytest.mark.parametrize("env_id", ["nxtsim/Wander1-v0", "nxtsim/Wander2-v0"])
def test_vector_env_steps_as_gymnasiums_sync_vector_env(env_id):
    kw = dict(num_envs=3, max_steps=6)
    ours = gym.make_vec(env_id, vectorization_mode="vector_entry_point", **kw)
    sync = gym.make_vec(env_id, vectorization_mode="sync", **kw)
    assert isinstance(ours, nxtsim.gym.NxtTaskVectorEnv) and isinstance(ours, gym.vector.VectorEnv)
    assert ours.observation_space == sync.observation_space
    assert ours.action_space == sync.action_space
    o1, o2 = ours.reset(seed=4)[0], sync.reset(seed=4)[0]
    assert data_equivalence(o1, o2, exact=True)
    rng = np.random.default_rng(1)
    rewards, truncations = [], 0
    for _ in range(20):  # three episodes and a bit: crosses the next-step autoresets
        a = rng.integers(0, ours.single_action_space.n, 3)
        got, want = ours.step(a), sync.step(a)
        for x, y in zip(got[:4], want[:4], strict=True):
            assert data_equivalence(x, y, exact=True)
        assert got[4]["state"].tolist() == want[4]["state"].tolist()
        assert np.array_equal(got[4]["pose"], np.array(want[4]["pose"].tolist()))
        rewards.append(got[1])
        truncations += int(got[3].sum())
    assert truncations == 9 and len({tuple(r) for r in rewards}) > 1
    ours.close()
    sync.close()


def test_vector_env_rejects_bad_actions():
    envs = gym.make_vec("nxtsim/Wander1-v0", num_envs=2, vectorization_mode="vector_entry_point")
    envs.reset(seed=0)
    with pytest.raises(ValueError, match="outside"):
        envs.step(np.array([0, 7]))
    with pytest.raises(ValueError, match="outside"):
        envs.step(np.array([0]))
