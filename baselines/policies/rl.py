"""Trained RL agents (stable-baselines3) as policies on raw observations."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

ALGOS = ("ppo", "sac", "td3")
"""The stable-baselines3 algorithms auv-gym trains and loads."""


def algo_class(algo: str):
    """The stable-baselines3 class of ``algo`` (one of :data:`ALGOS`)."""
    import stable_baselines3 as sb3

    if algo not in ALGOS:
        raise ValueError(f"unknown algorithm {algo!r}; choose one of {list(ALGOS)}")
    return {"ppo": sb3.PPO, "sac": sb3.SAC, "td3": sb3.TD3}[algo]


class TrainedPolicy:
    """A saved SB3 model with its observation normalisation, with the ``predict`` API on raw obs."""

    def __init__(self, path: str | os.PathLike):
        path = Path(path)
        folder = path if path.is_dir() else path.parent
        model_file = path if path.is_file() else folder / "model.zip"
        config_file = folder / "config.json"
        if not model_file.exists():
            raise ValueError(f"no model at {model_file}")
        if not config_file.exists():
            raise ValueError(f"no config.json beside {model_file} (not an auv-gym training run)")
        try:
            self.config = json.loads(config_file.read_text())
            cls = algo_class(self.config["algo"])
            self.model = cls.load(str(model_file), device="cpu")
        except Exception as exc:  # corrupt zip, pickle or JSON: one clear message
            raise ValueError(f"cannot load model {model_file}: {type(exc).__name__}: {exc}") from None
        norm_name = "best_vecnormalize.pkl" if model_file.name.startswith("best") else "vecnormalize.pkl"
        self.obs_rms, self.clip_obs, self.epsilon = None, 10.0, 1e-8
        if self.config.get("normalize", False):
            import pickle

            try:
                with open(folder / norm_name, "rb") as f:
                    vecnorm = pickle.load(f)
            except Exception as exc:
                raise ValueError(f"cannot load normalisation {folder / norm_name}: {exc}") from None
            self.obs_rms, self.clip_obs, self.epsilon = vecnorm.obs_rms, vecnorm.clip_obs, vecnorm.epsilon
        self.env = self.config["env"]
        self.env_options = self.config.get("env_options", {})

    def normalize(self, obs: np.ndarray) -> np.ndarray:
        if self.obs_rms is None:
            return obs
        z = (obs - self.obs_rms.mean) / np.sqrt(self.obs_rms.var + self.epsilon)
        return np.clip(z, -self.clip_obs, self.clip_obs).astype(np.float32)

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        return self.model.predict(self.normalize(np.asarray(observation)), state, episode_start, deterministic)
