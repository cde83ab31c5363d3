"""Gymnasium environments: one per mission, a native vector env and an SB3 VecEnv.

Registered on ``import auv_gym``: ``AUVAttitude-v0``, ``AUVHeave-v0``, ``AUVSurge-v0``, ``AUVSurvey-v0``.
The SB3 VecEnv lives in :mod:`auv_gym.envs.sb3` (it needs stable-baselines3).
"""

import gymnasium as gym

from .core import FORCE_LIMIT, TORQUE_LIMIT, TrackingCore
from .tracking import AUVAttitudeEnv, AUVHeaveEnv, AUVSurgeEnv, AUVSurveyEnv, AUVTrackingEnv
from .vector import ENV_IDS, AUVVectorEnv, mission_for

_CLASSES = {"attitude": "AUVAttitudeEnv", "heave": "AUVHeaveEnv", "surge": "AUVSurgeEnv", "survey": "AUVSurveyEnv"}


def register_envs() -> None:
    """Register the four environments with Gymnasium (idempotent)."""
    for mission, env_id in ENV_IDS.items():
        if env_id in gym.registry:
            continue
        gym.register(
            id=env_id,
            entry_point=f"auv_gym.envs.tracking:{_CLASSES[mission]}",
            vector_entry_point=f"auv_gym.envs.vector:{_CLASSES[mission].replace('Env', 'VectorEnv')}",
            kwargs={},
        )


__all__ = [
    "AUVAttitudeEnv", "AUVHeaveEnv", "AUVSurgeEnv", "AUVSurveyEnv", "AUVTrackingEnv", "AUVVectorEnv", "ENV_IDS",
    "FORCE_LIMIT", "TORQUE_LIMIT", "TrackingCore", "mission_for", "register_envs",
]  # fmt: skip
