"""The native Gymnasium ``VectorEnv`` (``gym.make_vec``) over :class:`~auv_gym.envs.core.TrackingCore`."""

from __future__ import annotations

import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from ..missions import get_mission
from .core import REASONS, TrackingCore

ENV_IDS = {"attitude": "AUVAttitude-v0", "heave": "AUVHeave-v0", "surge": "AUVSurge-v0", "survey": "AUVSurvey-v0"}
MISSION_OF_ID = {v: k for k, v in ENV_IDS.items()}


def mission_for(env: str) -> str:
    """Mission name for an env id (``AUVHeave-v0``) or a mission name (``heave``)."""
    if env in MISSION_OF_ID:
        return MISSION_OF_ID[env]
    if env in ENV_IDS:
        return env
    raise ValueError(f"unknown environment {env!r}; choose one of {sorted(MISSION_OF_ID)}")


def _seed_list(seed, n):
    if seed is None:
        return [None] * n
    if isinstance(seed, int | np.integer):
        return [int(seed) + i for i in range(n)]
    seeds = list(seed)
    if len(seeds) != n:
        raise ValueError(f"seed must be an int, None or a list of {n} seeds, got {len(seeds)}")
    return seeds


class AUVVectorEnv(VectorEnv):
    """N vehicles on one mission, stepped together by the batched core (NEXT_STEP autoreset).

    Created by ``gym.make_vec("AUVHeave-v0", num_envs=N, **env_kwargs)``; the keyword arguments are
    those of the single env. ``reset(seed=s)`` seeds env i with ``s + i``, exactly like N single
    envs seeded alike, which give the same trajectories. After an episode ends, the next ``step``
    resets that env (its action is ignored, its reward is 0). ``infos`` holds the single env's keys
    as arrays, each with its ``_key`` mask.
    """

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}
    mission_name = "heave"

    def __init__(self, num_envs: int = 1, control_dt=0.05, sim_dt=0.01, integrator="rkcg4", duration=None,
                 render_mode=None, mission=None, action_mode="direct", residual_scale=0.2,
                 residual_gains=None, disturbances=None):  # fmt: skip
        if render_mode is not None:
            raise ValueError("the vector env does not render; render a single env (gym.make) instead")
        if not (isinstance(num_envs, int | np.integer) and num_envs >= 1):
            raise ValueError(f"num_envs must be an integer >= 1, got {num_envs!r}")
        if mission is None:
            mission = self.mission_name
        elif isinstance(mission, str):
            mission = mission_for(mission)
        self.core = TrackingCore(get_mission(mission), num_envs, control_dt, sim_dt, integrator, duration,
                                 action_mode, residual_scale, residual_gains, disturbances)  # fmt: skip
        self.num_envs = int(num_envs)
        self.single_action_space = spaces.Box(-1.0, 1.0, (self.core.action_dim,), np.float32)
        self.single_observation_space = spaces.Box(self.core.obs_low, self.core.obs_high, dtype=np.float32)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.render_mode = None
        self._autoreset = np.zeros(self.num_envs, dtype=bool)

    def reset(self, *, seed=None, options=None):
        options = {} if options is None else dict(options)
        initial_error = options.pop("initial_error", "random")
        if options:
            raise ValueError(f"unknown reset options {sorted(options)}; allowed: ['initial_error']")
        for i, s in enumerate(_seed_list(seed, self.num_envs)):
            if s is not None or self.core.rngs[i] is None:
                self.core.rngs[i], _ = seeding.np_random(s)
            self.core.reset_one(i, initial_error)
        self._autoreset[:] = False
        return self.core.obs.copy(), self._infos(np.zeros(self.num_envs, dtype=bool), np.zeros(self.num_envs, int))

    def step(self, actions):
        core = self.core
        rewards, reasons, truncated = core.step(actions)
        terminated = reasons > 0
        for i in np.flatnonzero(self._autoreset):
            core.reset_one(i, "random")
            rewards[i], terminated[i], truncated[i], reasons[i] = 0.0, False, False, 0
        self._autoreset = terminated | truncated
        return core.obs.copy(), rewards, terminated, truncated, self._infos(terminated, reasons)

    def _infos(self, terminated, reasons) -> dict:
        core = self.core
        everyone = np.ones(self.num_envs, dtype=bool)
        infos = {
            "t": core.t.astype(np.float64),
            "position_error": core.err[:, 0].copy(),
            "attitude_error": core.err[:, 1].copy(),
            "velocity_error": core.err[:, 2].copy(),
            "angular_velocity_error": core.err[:, 3].copy(),
            "control": core.control.copy(),
        }
        for key in list(infos):
            infos[f"_{key}"] = everyone
        if terminated.any():
            infos["termination_reason"] = np.array([REASONS[r] for r in reasons], dtype=object)
            infos["_termination_reason"] = terminated.copy()
        return infos


class AUVHeaveVectorEnv(AUVVectorEnv):
    """:class:`AUVVectorEnv` on Mission 1 (``gym.make_vec("AUVHeave-v0", num_envs=N)``)."""

    mission_name = "heave"


class AUVSurgeVectorEnv(AUVVectorEnv):
    """:class:`AUVVectorEnv` on Mission 2 (``gym.make_vec("AUVSurge-v0", num_envs=N)``)."""

    mission_name = "surge"


class AUVSurveyVectorEnv(AUVVectorEnv):
    """:class:`AUVVectorEnv` on Mission 3 (``gym.make_vec("AUVSurvey-v0", num_envs=N)``)."""

    mission_name = "survey"


class AUVAttitudeVectorEnv(AUVVectorEnv):
    """:class:`AUVVectorEnv` on the attitude mission (``gym.make_vec("AUVAttitude-v0", num_envs=N)``)."""

    mission_name = "attitude"
