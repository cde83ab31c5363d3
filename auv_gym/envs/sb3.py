"""A stable-baselines3 ``VecEnv`` over :class:`~auv_gym.envs.core.TrackingCore` (needs the ``rl`` extra)."""

from __future__ import annotations

import numpy as np
from gymnasium.utils import seeding
from stable_baselines3.common.vec_env.base_vec_env import VecEnv

from .core import REASONS
from .vector import AUVVectorEnv, mission_for


class InProcessVecEnv(VecEnv):
    """The attribute plumbing SB3 asks of a VecEnv whose environments all live in this process."""

    def close(self):
        pass

    def get_attr(self, attr_name, indices=None):
        return [getattr(self, attr_name) for _ in self._get_indices(indices)]

    def set_attr(self, attr_name, value, indices=None):
        setattr(self, attr_name, value)

    def env_method(self, method_name, *method_args, indices=None, **method_kwargs):
        return [getattr(self, method_name)(*method_args, **method_kwargs) for _ in self._get_indices(indices)]

    def env_is_wrapped(self, wrapper_class, indices=None):
        return [False for _ in self._get_indices(indices)]

    def get_images(self):
        return [None for _ in range(self.num_envs)]


class AUVSB3VecEnv(InProcessVecEnv):
    """stable-baselines3 ``VecEnv`` over the same batched core (SB3 cannot consume a Gymnasium
    ``VectorEnv``). Autoreset is immediate, as SB3 expects: the observation returned for a finished
    env is the first of its next episode, and its ``info`` holds ``terminal_observation`` and
    ``TimeLimit.truncated``. Usable as ``PPO("MlpPolicy", AUVSB3VecEnv("AUVHeave-v0", 8))``.
    """

    def __init__(self, env: str = "AUVHeave-v0", num_envs: int = 1, **env_kwargs):
        self._vector = AUVVectorEnv(num_envs, mission=mission_for(env), **env_kwargs)
        self.core = self._vector.core
        self.render_mode = None
        self.env_id = env
        super().__init__(num_envs, self._vector.single_observation_space, self._vector.single_action_space)
        self._actions = None

    def reset(self):
        for i in range(self.num_envs):
            if self._seeds[i] is not None:
                self.core.rngs[i], _ = seeding.np_random(self._seeds[i])
            options = self._options[i] or {}
            self.core.reset_one(i, options.get("initial_error", "random"))
            self.reset_infos[i] = self.core.info(i)
        self._reset_seeds()
        self._reset_options()
        return self.core.obs.copy()

    def step_async(self, actions):
        self._actions = actions

    def step_wait(self):
        core = self.core
        rewards, reasons, truncated = core.step(self._actions)
        rewards = rewards.astype(np.float32)
        terminated = reasons > 0
        truncated = truncated & ~terminated
        dones = terminated | truncated
        infos = core.infos()
        for i in np.flatnonzero(dones):
            infos[i]["terminal_observation"] = core.obs[i].copy()
            infos[i]["TimeLimit.truncated"] = bool(truncated[i])
            if terminated[i]:
                infos[i]["termination_reason"] = REASONS[reasons[i]]
            core.reset_one(i, "random")
            self.reset_infos[i] = core.info(i)
        return core.obs.copy(), rewards, dones, infos
