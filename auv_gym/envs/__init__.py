"""Gymnasium environments: one per mission, a native vector env and an SB3 VecEnv.

Registered on ``import auv_gym`` (see :mod:`auv_gym.envs.registry`, the one list of ids):
``AUVAttitude-v0``, ``AUVHeave-v0``, ``AUVSurge-v0``, ``AUVSurvey-v0`` (the thesis' missions) and
``AUVTrack-v0`` (references drawn per episode, a train/test split: :mod:`auv_gym.envs.track`).
The SB3 VecEnv lives in :mod:`auv_gym.envs.sb3` (it needs stable-baselines3).
"""

from .core import FORCE_LIMIT, TORQUE_LIMIT, TrackingCore
from .registry import ENV_IDS, ENVS, MISSION_OF_ID, env_id_of, make_core, mission_for, register_envs
from .track import AUVTrackEnv, AUVTrackVectorEnv
from .tracking import AUVAttitudeEnv, AUVHeaveEnv, AUVSurgeEnv, AUVSurveyEnv, AUVTrackingEnv
from .vector import AUVVectorEnv

__all__ = [
    "AUVAttitudeEnv", "AUVHeaveEnv", "AUVSurgeEnv", "AUVSurveyEnv", "AUVTrackEnv", "AUVTrackVectorEnv",
    "AUVTrackingEnv", "AUVVectorEnv", "ENVS", "ENV_IDS", "FORCE_LIMIT", "MISSION_OF_ID", "TORQUE_LIMIT",
    "TrackingCore", "env_id_of", "make_core", "mission_for", "register_envs",
]  # fmt: skip
