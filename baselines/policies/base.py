"""The base of the baseline policies acting on environment observations, with the stable-baselines3 ``predict`` API.

Each policy reads the observation alone (see the env docstrings for its fields), works on a single
observation or a batch, and returns normalised actions in [-1, 1] (forces and torques divided by the
actuator limits, saturated), so it plugs into ``stable_baselines3.common.evaluation.evaluate_policy``.
Give them the raw observations: an env wrapped in ``VecNormalize`` must be evaluated unnormalised.
"""

from __future__ import annotations

import numpy as np

from auv_gym.envs.core import SE3_FIELDS, SO3_FIELDS, TrackingCore, field_slices
from auv_gym.missions import get_mission


def env_core(env):
    """The :class:`~auv_gym.envs.core.TrackingCore` behind a single env, vector env or SB3 VecEnv
    (through wrappers such as ``VecNormalize``), or the core itself."""
    if isinstance(env, TrackingCore):
        return env
    seen = env
    for _ in range(10):
        for candidate in (getattr(seen, "core", None), getattr(getattr(seen, "unwrapped", None), "core", None)):
            if candidate is not None:
                return candidate
        seen = getattr(seen, "venv", None) or getattr(seen, "env", None)
        if seen is None:
            break
    raise ValueError(f"{env!r} is not an auv-gym environment (no TrackingCore found)")


class ObservationPolicy:
    """Base: parses observations into named fields and maps forces/torques to normalised actions.

    The observation layout is the mission's standard one (``SE3_FIELDS`` or ``SO3_FIELDS``) until
    :meth:`set_layout` gives another; :meth:`for_env` gives the env's own (e.g. AUVTrack-v0's, which
    adds a preview: the policies read the fields they need by name and ignore the others).
    """

    def __init__(self, mission, action_scale=None, params=None):
        self.mission = get_mission(mission)
        self.attitude_only = self.mission.attitude_only
        self.set_layout(SO3_FIELDS if self.attitude_only else SE3_FIELDS)
        self.params = self.mission.params if params is None else params
        if action_scale is None:
            from auv_gym.envs.core import FORCE_LIMIT, TORQUE_LIMIT

            action_scale = [TORQUE_LIMIT] * 3 if self.attitude_only else [FORCE_LIMIT] * 3 + [TORQUE_LIMIT] * 3
        self.action_scale = np.asarray(action_scale, dtype=np.float64)

    def set_layout(self, fields) -> None:
        """Read observations laid out by the field table ``fields`` (rows (name, size, bound, meaning), as
        the core's ``fields``). Raises ``ValueError`` if a field the policies read is missing."""
        needed = ("Q", "omega", "g", "Omega_r", "dOmega_r")
        if not self.attitude_only:
            needed += ("x", "v", "nu_r", "dnu_r")
        slices = field_slices(fields)
        missing = [name for name in needed if name not in slices]
        if missing:
            raise ValueError(f"fields: the observation layout lacks {missing}")
        self.fields = slices
        self.obs_dim = max(s.stop for s in slices.values())

    uses_control_dt = False
    """True for policies that integrate over time (their constructor takes ``control_dt``)."""

    @classmethod
    def for_env(cls, env, **kwargs):
        """The policy for the mission, actuator limits and observation layout of ``env`` (and its
        control interval, for the policies that integrate)."""
        core = env_core(env)
        if cls.uses_control_dt:
            kwargs.setdefault("control_dt", core.control_dt)
        policy = cls(core.mission, action_scale=core.action_scale, **kwargs)
        policy.set_layout(core.fields)
        return policy

    @staticmethod
    def integral_state(state, episode_start, n: int, size: int = 6) -> np.ndarray:
        """The recurrent integrator state as a fresh (n, size) array: zeros when ``state`` is None, and
        zeroed for the vehicles whose ``episode_start`` is set (SB3's recurrent-policy convention)."""
        if state is None:
            integral = np.zeros((n, size))
        else:
            integral = np.array(state, dtype=np.float64)
            if integral.size != size * n:
                raise ValueError(f"state must have shape ({size},) or ({n}, {size}) for {n} observations, "
                                 f"got {integral.shape}")  # fmt: skip
            integral = integral.reshape(n, size)
        if episode_start is not None:
            integral[np.asarray(episode_start, dtype=bool).reshape(n)] = 0.0
        return integral

    def parse(self, obs: np.ndarray) -> dict:
        out = {name: obs[:, s] for name, s in self.fields.items()}
        out["Q"] = out["Q"].reshape(-1, 3, 3)
        if self.attitude_only:
            zeros = np.zeros((obs.shape[0], 3))
            out.update(x=zeros, v=zeros, nu_r=zeros, dnu_r=zeros)
        return out

    def forces(self, fields: dict) -> tuple[np.ndarray, np.ndarray]:  # pragma: no cover - interface
        raise NotImplementedError

    def as_batch(self, observation) -> tuple[np.ndarray, bool]:
        """(observations as a float64 (N, dim) batch, whether a single observation was given)."""
        obs = np.asarray(observation, dtype=np.float64)
        single = obs.ndim == 1
        obs = obs[None] if single else obs
        if obs.ndim != 2 or obs.shape[1] != self.obs_dim:
            raise ValueError(f"observation must have shape ({self.obs_dim},) or (N, {self.obs_dim}), got {obs.shape}")
        return obs, single

    def to_actions(self, force, torque, single: bool) -> np.ndarray:
        """Normalised, saturated float32 actions from body force and torque (N, 3)."""
        u = torque if self.attitude_only else np.concatenate([force, torque], axis=1)
        action = np.clip(u / self.action_scale, -1.0, 1.0).astype(np.float32)
        return action[0] if single else action

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        """Normalised actions for one observation (dim,) or a batch (N, dim); SB3's signature."""
        obs, single = self.as_batch(observation)
        return self.to_actions(*self.forces(self.parse(obs)), single), state
