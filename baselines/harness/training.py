"""Training RL agents (stable-baselines3, or SBX for ``sbx-sac`` and ``sbx-td3``) on the batched envs, and
loading them back as policies.

A training run writes into its output folder: ``model.zip`` and ``vecnormalize.pkl`` (final),
``best_model.zip`` and ``best_vecnormalize.pkl`` (best periodic evaluation), ``checkpoints/``,
``evaluations.npz`` and ``config.json`` (env, options, hyperparameters, seed, the steps that ran, timing,
provenance). Every file is written through a temporary name and a rename. While it learns, a line per
periodic evaluation reports the evaluation return and the recent training episodes' return, beside
SB3's progress bar.

Hyperparameters come in rl-zoo3's YAML format; its Python-literal strings (``policy_kwargs``,
``normalize``) are read by :func:`baselines.policies.rl.parse_literal`, never evaluated.
"""

from __future__ import annotations

import os
import time
from pathlib import Path

import numpy as np
import yaml

from auv_gym.envs.registry import env_id_of

from ..io import provenance, write_json_atomic
from ..policies.rl import ENV_OPTION_KEYS, SBX_ALGOS, algo_class, float32_jax, parse_literal


def shipped_hyperparams(algo: str) -> str:
    """The text of the shipped rl-zoo3 hyperparameter file of ``algo`` (``baselines/hyperparams/{algo}.yml``)."""
    from importlib import resources

    return resources.files("baselines").joinpath("hyperparams", f"{algo}.yml").read_text()


def load_hyperparams(algo: str, env_id: str, path: str | os.PathLike | None = None) -> dict:
    """The rl-zoo3-format entry for ``env_id`` in the shipped ``baselines/hyperparams/{algo}.yml`` (or ``path``)."""
    text = shipped_hyperparams(algo) if path is None else Path(path).read_text()
    table = yaml.safe_load(text) or {}
    if env_id not in table:
        raise ValueError(f"no {algo} hyperparameters for {env_id!r} in {path or f'{algo}.yml'}")
    return dict(table[env_id])


def model_kwargs(hp: dict, action_dim: int, algo: str | None = None) -> dict:
    """Constructor keyword arguments from an rl-zoo3 entry (policy_kwargs string, noise keys). A string
    ``policy_kwargs`` is parsed as a literal (:func:`~baselines.policies.rl.parse_literal`): anything but
    literals, ``dict(...)`` and the ``nn.`` activations raises ``ValueError`` naming the key. For an SBX
    ``algo`` (:data:`~baselines.policies.rl.SBX_ALGOS`), an ``nn.X`` activation becomes flax's function of
    the same name (SBX's networks are flax modules, which take a function, not a torch class)."""
    kwargs = {k: v for k, v in hp.items() if k not in ("n_envs", "n_timesteps", "policy", "normalize")}
    if isinstance(kwargs.get("policy_kwargs"), str):
        kwargs["policy_kwargs"] = parse_literal(kwargs["policy_kwargs"], "policy_kwargs")
    if not isinstance(kwargs.get("policy_kwargs", {}), dict):
        raise ValueError(f"policy_kwargs: expected a dict, got {kwargs['policy_kwargs']!r}")
    if algo in SBX_ALGOS and "activation_fn" in kwargs.get("policy_kwargs", {}):
        kwargs["policy_kwargs"] = {**kwargs["policy_kwargs"], "activation_fn": _flax_activation(kwargs)}
    noise_type, noise_std = kwargs.pop("noise_type", None), kwargs.pop("noise_std", None)
    if noise_type == "normal":
        from stable_baselines3.common.noise import NormalActionNoise

        kwargs["action_noise"] = NormalActionNoise(np.zeros(action_dim), noise_std * np.ones(action_dim))
    return kwargs


_FLAX_ACTIVATIONS = {"Tanh": "tanh", "ReLU": "relu", "ELU": "elu", "LeakyReLU": "leaky_relu", "SiLU": "silu",
                     "GELU": "gelu"}  # fmt: skip
"""flax.linen's function for each torch activation class of :data:`~baselines.policies.rl.ACTIVATIONS`."""


def _flax_activation(kwargs: dict):
    """flax's function for the torch activation class in ``kwargs["policy_kwargs"]["activation_fn"]``."""
    activation = kwargs["policy_kwargs"]["activation_fn"]
    name = getattr(activation, "__name__", None)
    if name not in _FLAX_ACTIVATIONS:
        raise ValueError(f"policy_kwargs: activation_fn {activation!r} for SBX; allowed: nn."
                         + "/nn.".join(_FLAX_ACTIVATIONS))  # fmt: skip
    import flax.linen

    return getattr(flax.linen, _FLAX_ACTIVATIONS[name])


def normalize_kwargs(hp: dict) -> dict | None:
    """VecNormalize keyword arguments of an rl-zoo3 entry's ``normalize`` (default true): None when false,
    ``{}`` when true, the dict (or dict-literal string, e.g. ``"dict(norm_obs=True, norm_reward=False)"``)."""
    entry = hp.get("normalize", True)
    if isinstance(entry, str):
        entry = parse_literal(entry, "normalize")
    if entry is False or entry is None:
        return None
    if entry is True:
        return {}
    if not isinstance(entry, dict):
        raise ValueError(f"normalize: expected a bool or a dict of VecNormalize arguments, got {entry!r}")
    return dict(entry)


def _progress_callback(progress):
    """An SB3 callback for EvalCallback's ``callback_after_eval``: one line per evaluation (steps so far,
    evaluation return mean and std, best so far, mean return of the last training episodes)."""
    from stable_baselines3.common.callbacks import BaseCallback

    class EvalProgress(BaseCallback):
        def _on_step(self) -> bool:
            ev = self.parent
            returns = ev.evaluations_results[-1] if ev.evaluations_results else [ev.last_mean_reward]
            episodes = [info["r"] for info in (self.model.ep_info_buffer or [])]
            train = f"{np.mean(episodes):.2f} (last {len(episodes)} episodes)" if episodes else "no episode ended yet"
            progress(f"  {self.num_timesteps} steps: evaluation return {np.mean(returns):.2f} ± {np.std(returns):.2f} "
                     f"(best {ev.best_mean_reward:.2f}), training episode return {train}")  # fmt: skip
            return True

    return EvalProgress()


def _save_atomic(obj, path: Path) -> None:
    """Save an SB3 model or VecNormalize to ``path`` via a temporary file and a rename."""
    tmp = path.with_name(f".{path.name}.tmp")
    obj.save(str(tmp))
    written = tmp if tmp.exists() else tmp.with_name(tmp.name + ".zip")  # SB3 appends .zip if missing
    os.replace(written, path)


def train(
    algo: str,
    env: str,
    timesteps: int | None = None,
    seed: int = 0,
    n_envs: int | None = None,
    out_dir: str | os.PathLike = "runs/train",
    env_options: dict | None = None,
    hyperparams: str | None = None,
    tensorboard: bool = False,
    progress_bar: bool = True,
    eval_episodes: int = 5,
    n_evals: int = 10,
    callbacks: list | None = None,
    progress=print,
    command: str | None = None,
) -> dict:
    """Train ``algo`` on ``env`` and write the run folder; returns its config dict. ``callbacks``: extra SB3
    callbacks run beside the periodic evaluation and checkpoints (e.g. ``tune-rl``'s reporting).
    ``progress``: called with a line per periodic evaluation (``None``: silent); ``progress_bar``: SB3's bar.
    ``command``: what the config's provenance records as the command (default: this process's command line).

    SB3 collects whole rollouts, so more steps than ``timesteps`` may run (PPO: a multiple of
    ``n_steps * n_envs``); the config's ``timesteps`` is the number that ran, ``requested_timesteps`` the
    number asked for."""
    from stable_baselines3.common.callbacks import BaseCallback, CallbackList, CheckpointCallback, EvalCallback
    from stable_baselines3.common.logger import Logger
    from stable_baselines3.common.vec_env import VecMonitor, VecNormalize

    from auv_gym.envs.sb3 import AUVSB3VecEnv

    env_id = env_id_of(env)
    cls = algo_class(algo)
    hp = load_hyperparams(algo, env_id, hyperparams)
    timesteps = int(hp.get("n_timesteps", 1e5)) if timesteps is None else int(timesteps)
    if timesteps <= 0:
        raise ValueError(f"timesteps must be > 0, got {timesteps}")
    n_envs = int(hp.get("n_envs", 8)) if n_envs is None else int(n_envs)
    if n_envs < 1:
        raise ValueError(f"n_envs must be >= 1, got {n_envs}")
    env_options = dict(env_options or {})
    unknown = set(env_options) - set(ENV_OPTION_KEYS)
    if unknown:
        raise ValueError(f"unknown env options {sorted(unknown)}; allowed {list(ENV_OPTION_KEYS)}")
    norm_kwargs = normalize_kwargs(hp)
    model_kwargs(hp, 1, algo)  # the hyperparameters checked before any file is written
    if tensorboard:
        import importlib.util

        if importlib.util.find_spec("tensorboard") is None:
            raise ValueError("--tensorboard needs the tensorboard package (pip install tensorboard)")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)

    venv = AUVSB3VecEnv(env_id, n_envs, **env_options)
    if venv.core.residual_gains is not None:  # record the base law, so evaluation uses the same one
        env_options["residual_gains"] = venv.core.residual_gains.to_dict()
    venv.seed(seed)
    venv = VecMonitor(venv)
    gamma = hp.get("gamma", 0.99)
    normalize = norm_kwargs is not None
    if normalize:
        venv = VecNormalize(venv, **{"norm_obs": True, "norm_reward": True, "gamma": gamma, **norm_kwargs})
    eval_env = VecMonitor(AUVSB3VecEnv(env_id, min(eval_episodes, 5), **env_options))
    eval_env.seed(seed + 10_000)
    if normalize:
        eval_env = VecNormalize(eval_env, training=False, norm_reward=False, gamma=gamma)

    class SaveNormalization(BaseCallback):
        def _on_step(self) -> bool:
            if normalize:
                _save_atomic(venv, out / "best_vecnormalize.pkl")
            return True

    eval_freq = max(timesteps // (n_evals * n_envs), 1)
    callbacks = CallbackList([
        EvalCallback(eval_env, callback_on_new_best=SaveNormalization(), best_model_save_path=str(out),
                     log_path=str(out), eval_freq=eval_freq, n_eval_episodes=eval_episodes, deterministic=True,
                     verbose=0, callback_after_eval=_progress_callback(progress) if progress else None),
        CheckpointCallback(save_freq=max(timesteps // (4 * n_envs), 1), save_path=str(out / "checkpoints"),
                           save_vecnormalize=normalize),
        *(callbacks or []),
    ])  # fmt: skip
    kwargs = model_kwargs(hp, venv.action_space.shape[0], algo)
    with float32_jax(algo):  # (SBX: JAX in float32 whatever the process set)
        model = cls(hp.get("policy", "MlpPolicy"), venv, seed=seed, device="cpu", verbose=0,
                    tensorboard_log=str(out / "tensorboard") if tensorboard else None, **kwargs)  # fmt: skip
        if not tensorboard:  # SB3's default logger makes an empty /tmp/SB3-DATE folder per run; this one writes nothing
            model.set_logger(Logger(folder=None, output_formats=[]))
        start = time.time()
        model.learn(total_timesteps=timesteps, callback=callbacks, progress_bar=progress_bar)
        wall = time.time() - start
        _save_atomic(model, out / "model.zip")
    if normalize:
        _save_atomic(venv, out / "vecnormalize.pkl")
    config = {
        "algo": algo,
        "env": env_id,
        "env_options": env_options,
        "timesteps": int(model.num_timesteps),
        "requested_timesteps": timesteps,
        "n_envs": n_envs,
        "seed": seed,
        "normalize": normalize,
        "normalize_kwargs": norm_kwargs or {},
        "hyperparams": {k: (str(v) if k == "policy_kwargs" else v) for k, v in hp.items()},
        "wall_time_s": wall,
        "steps_per_s": model.num_timesteps / wall,
        "provenance": provenance(seeds=[seed], command=command),
    }
    write_json_atomic(out / "config.json", config)
    return config
