"""The one registry of auv-gym's environment ids.

Every part of the package that turns an env id into a mission, a class or an episode length reads
this table; nothing else holds a list of ids.
"""

from __future__ import annotations

from dataclasses import dataclass

import gymnasium as gym

DEFAULT_CONTROL_DT = 0.05
"""The control interval (s) the registered ``max_episode_steps`` assume."""


@dataclass(frozen=True)
class EnvEntry:
    """One registered environment.

    Attributes:
        env_id: the Gymnasium id, e.g. ``"AUVHeave-v0"``.
        mission: the name of the mission it tracks (:data:`auv_gym.missions.MISSIONS`).
        class_name: the single env's class in :mod:`auv_gym.envs.tracking`; the vector env's class
            in :mod:`auv_gym.envs.vector` has ``Vector`` before ``Env``.
    """

    env_id: str
    mission: str
    class_name: str

    @property
    def duration(self) -> float:
        """The mission's duration (s)."""
        from ..missions import MISSIONS

        return MISSIONS[self.mission].duration

    @property
    def max_episode_steps(self) -> int:
        """Episode length in control steps, ``duration / DEFAULT_CONTROL_DT`` (Gymnasium's TimeLimit)."""
        return int(round(self.duration / DEFAULT_CONTROL_DT))


ENVS: dict[str, EnvEntry] = {
    e.env_id: e
    for e in (
        EnvEntry("AUVAttitude-v0", "attitude", "AUVAttitudeEnv"),
        EnvEntry("AUVHeave-v0", "heave", "AUVHeaveEnv"),
        EnvEntry("AUVSurge-v0", "surge", "AUVSurgeEnv"),
        EnvEntry("AUVSurvey-v0", "survey", "AUVSurveyEnv"),
    )
}
"""Env id -> :class:`EnvEntry`, for every environment auv-gym registers."""

ENV_IDS = {e.mission: e.env_id for e in ENVS.values()}
"""Mission name -> env id."""

MISSION_OF_ID = {e.env_id: e.mission for e in ENVS.values()}
"""Env id -> mission name."""


def env_entry(env: str) -> EnvEntry:
    """The :class:`EnvEntry` of an env id (``"AUVHeave-v0"``) or a mission name (``"heave"``)."""
    if isinstance(env, str):
        if env in ENVS:
            return ENVS[env]
        if env in ENV_IDS:
            return ENVS[ENV_IDS[env]]
    raise ValueError(f"unknown environment {env!r}; choose one of {sorted(ENVS)} (or a mission name {sorted(ENV_IDS)})")


def env_id_of(env: str) -> str:
    """The env id for an env id or a mission name; ``ValueError`` listing the ids otherwise."""
    return env_entry(env).env_id


def mission_for(env: str) -> str:
    """The mission name for an env id or a mission name; ``ValueError`` listing the ids otherwise."""
    return env_entry(env).mission


def register_envs() -> None:
    """Register every environment of :data:`ENVS` with Gymnasium (idempotent).

    Each id gets its TimeLimit (``max_episode_steps``), a single-env entry point and a native vector
    entry point (``gym.make_vec(id, num_envs=N)``).
    """
    for entry in ENVS.values():
        if entry.env_id in gym.registry:
            continue
        gym.register(
            id=entry.env_id,
            entry_point=f"auv_gym.envs.tracking:{entry.class_name}",
            vector_entry_point=f"auv_gym.envs.vector:{entry.class_name.replace('Env', 'VectorEnv')}",
            max_episode_steps=entry.max_episode_steps,
            kwargs={},
        )
