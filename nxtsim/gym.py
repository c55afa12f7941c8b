"""Gymnasium environments: the paper's tasks ``nxtsim/Wander1-v0``, ``Wander2-v0``, ``Wander3-v0``
and any controller's task as ``nxtsim/Task-v0`` (``task=`` a controller: a built-in name, a ``.py``
path or a folder).

Each environment is a controller of the registry (:mod:`nxtsim.controller.registry`) on a fresh
:class:`~nxtsim.sim.simulation.Simulation`: an action runs the controller's ``execute_action``
for ``STEP_TIME`` ms of simulated time; the observation is ``observe_state`` and the reward
``obtain_reward`` (paper 4.3.1, Table 2). Gymnasium numbers from 0, the paper from 1: observation
``k`` is state ``s{k+1}``, action ``k`` is ``a{k+1}``. Episodes are truncated after the
controller's ``N_STEPS``. Needs the optional extra ``nxtsim[gym]``::

    import gymnasium as gym
    import nxtsim.gym  # registers the environments
    env = gym.make("nxtsim/Wander1-v0", arena="A")
    obs, info = env.reset(seed=0)
    env = gym.make("nxtsim/Task-v0", task="path/to/wander4.py", arena="A")
    envs = gym.make_vec("nxtsim/Wander1-v0", num_envs=8, vectorization_mode="vector_entry_point")

The vector form (:class:`NxtTaskVectorEnv`, every id's ``vector_entry_point``) steps N robots in
one process; sub-environment i reset with ``seed`` is the single environment reset with
``seed + i``, step for step (the tests compare it with Gymnasium's own ``SyncVectorEnv``). Finished
sub-environments reset on the next step (Gymnasium's next-step autoreset).
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import numpy as np

try:
    import gymnasium as gym
    from gymnasium import spaces
    from gymnasium.vector import AutoresetMode, VectorEnv
    from gymnasium.vector.utils import batch_space
except ImportError as exc:  # pragma: no cover - depends on the extra
    from nxtsim.errors import NxtsimError

    raise NxtsimError(
        "the Gymnasium environments need gymnasium: pip install 'nxtsim[gym]'"
    ) from exc

from nxtsim.controller.registry import PAPER_TASKS, load_controller
from nxtsim.controller.template import QLearningController
from nxtsim.errors import ControllerError
from nxtsim.learning.step import (
    act_and_observe,
    call_controller,
    first_state,
    learning_step,
    new_controller,
)
from nxtsim.runner.options import RunOptions
from nxtsim.runner.setup import build_simulation

__all__ = ["NxtTaskEnv", "NxtTaskVectorEnv", "ENV_IDS", "TASK_ENV_ID"]

#: the paper's tasks by environment id (``wander-1`` is ``nxtsim/Wander1-v0``)
ENV_IDS = {f"nxtsim/{name.replace('-', '').capitalize()}-v0": name for name in PAPER_TASKS}
#: any controller of the registry: ``gym.make(TASK_ENV_ID, task="wander4.py")``
TASK_ENV_ID = "nxtsim/Task-v0"


class NxtTaskEnv(gym.Env):
    """The task of a Q-learning controller as a Gymnasium environment (Discrete observations
    and actions).

    Parameters: ``task`` (a controller name or path), ``arena`` (``A``, ``B``, ``C`` or a file),
    ``max_steps`` (default the controller's ``N_STEPS``), ``robot`` (RobotSpec overrides), and
    ``render_mode`` ``"rgb_array"`` (a frame from nxtsim's viewer, pygame imported only then).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 4}

    def __init__(
        self,
        task: str = "wander-1",
        arena: str = "A",
        max_steps: int | None = None,
        robot: dict[str, Any] | None = None,
        render_mode: str | None = None,
    ):
        cls = load_controller(task)
        if not issubclass(cls, QLearningController):
            raise ControllerError(
                f"{cls.SOURCE}: {cls.__name__} is not a Q-learning controller (it has no states and actions)"
            )
        self.options = RunOptions(controller=task, arena=arena, steps=max_steps, robot=robot or {})
        self.options.validate(cls)
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode must be one of {self.metadata['render_modes']}, got {render_mode!r}"
            )
        self.controller_cls = cls
        self.arena = arena
        self.robot = robot
        self.max_steps = self.options.n_steps(cls)
        self.render_mode = render_mode
        self.observation_space = spaces.Discrete(cls.N_STATES)
        self.action_space = spaces.Discrete(cls.N_ACTIONS)
        self.sim = None
        self._renderer = None

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        sim_seed = int(self.np_random.integers(0, 2**31 - 1)) if seed is None else int(seed)
        self.sim = build_simulation(replace(self.options, seed=sim_seed))
        self.controller = new_controller(self.controller_cls)
        call_controller(self.controller, "setup", self.sim.brick)
        self.steps = 0
        self.s = first_state(self.controller, self.sim.brick)
        return self.s - 1, {"state": f"s{self.s}", "pose": self.sim.robot_pose()}

    def step(self, action):
        if self.sim is None:
            raise RuntimeError("call reset() before step()")
        if not self.action_space.contains(action):
            raise ValueError(f"action {action!r} is outside {self.action_space}")
        self.steps += 1
        a = int(action) + 1  # Gymnasium numbers actions from 0, the paper from 1
        brick = self.sim.brick
        rec = learning_step(self.controller, None, brick, self.s, self.steps, choice=(a, "agent"))
        self.s = rec.sp
        truncated = self.steps >= self.max_steps
        info = {"state": f"s{rec.sp}", "action": f"a{rec.a}", "pose": self.sim.robot_pose()}
        return rec.sp - 1, rec.r, False, truncated, info

    def render(self):
        if self.render_mode != "rgb_array" or self.sim is None:
            return None
        from nxtsim.ui.drawing import render_frame

        return render_frame(self.sim)

    def close(self):
        self.sim = None


class NxtTaskVectorEnv(VectorEnv):
    """``num_envs`` copies of :class:`NxtTaskEnv` stepped together (the parameters are its own).

    Observations, rewards and flags are arrays over the sub-environments; ``infos`` holds
    ``state`` and ``action`` labels and ``pose`` per sub-environment."""

    metadata = {"render_modes": [], "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(self, num_envs: int = 1, task: str = "wander-1", arena: str = "A",
                 max_steps: int | None = None, robot: dict[str, Any] | None = None):  # fmt: skip
        if int(num_envs) < 1:
            raise ValueError(f"num_envs must be >= 1, got {num_envs!r}")
        self.envs = [NxtTaskEnv(task, arena, max_steps, robot) for _ in range(int(num_envs))]
        self.num_envs = int(num_envs)
        self.single_observation_space = self.envs[0].observation_space
        self.single_action_space = self.envs[0].action_space
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._ended = np.zeros(self.num_envs, dtype=np.bool_)

    def reset(self, *, seed: int | list[int | None] | None = None, options: dict | None = None):
        super().reset(seed=seed)
        seeds = seed if isinstance(seed, list) else [
            None if seed is None else int(seed) + i for i in range(self.num_envs)]  # fmt: skip
        if len(seeds) != self.num_envs:
            raise ValueError(f"reset(seed=...) needs {self.num_envs} seeds, got {len(seeds)}")
        obs = [env.reset(seed=k)[0] for env, k in zip(self.envs, seeds, strict=True)]
        self._ended[:] = False
        return np.array(obs, dtype=np.int64), self._infos()

    def step(self, actions):
        actions = np.asarray(actions)
        if actions.shape != (self.num_envs,) or not self.action_space.contains(
                actions.astype(np.int64)):  # fmt: skip
            raise ValueError(f"actions {actions!r} are outside {self.action_space}")
        obs = np.empty(self.num_envs, dtype=np.int64)
        rewards = np.zeros(self.num_envs)
        truncated = np.zeros(self.num_envs, dtype=np.bool_)
        for i, env in enumerate(self.envs):
            if self._ended[i]:  # next-step autoreset: this step only resets
                obs[i] = env.reset()[0]  # as SyncVectorEnv: the sub-environment draws its seed
                continue
            env.steps += 1
            a = int(actions[i]) + 1
            sp, rewards[i] = act_and_observe(env.controller, env.sim.brick, env.s, a)
            env.s = sp
            obs[i] = sp - 1
            truncated[i] = env.steps >= env.max_steps
        self._ended = truncated.copy()
        return obs, rewards, np.zeros(self.num_envs, dtype=np.bool_), truncated, self._infos()

    def _infos(self) -> dict:
        return {
            "state": np.array([f"s{env.s}" for env in self.envs]),
            "pose": np.array([env.sim.robot_pose() for env in self.envs]),
        }

    def close_extras(self, **kwargs):
        for env in self.envs:
            env.close()


for _env_id, _task in ENV_IDS.items():
    if _env_id not in gym.registry:
        gym.register(id=_env_id, entry_point="nxtsim.gym:NxtTaskEnv",
                     vector_entry_point="nxtsim.gym:NxtTaskVectorEnv", kwargs={"task": _task})  # fmt: skip
if TASK_ENV_ID not in gym.registry:
    gym.register(id=TASK_ENV_ID, entry_point="nxtsim.gym:NxtTaskEnv",
                 vector_entry_point="nxtsim.gym:NxtTaskVectorEnv")  # fmt: skip
