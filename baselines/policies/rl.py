"""Trained RL agents (stable-baselines3, and SBX: stable-baselines3 in JAX) as policies on raw observations.

:class:`TrainedPolicy` loads the run folders of both trainers a user has:

- ``auv-gym train``: ``OUT/config.json`` (algo, env, env options, normalisation), ``OUT/model.zip`` with
  ``OUT/vecnormalize.pkl`` (final), ``OUT/best_model.zip`` with ``OUT/best_vecnormalize.pkl`` (best
  periodic evaluation) and the checkpoints ``OUT/checkpoints/rl_model_N_steps.zip``, each with its own
  ``rl_model_vecnormalize_N_steps.pkl``;
- ``python -m rl_zoo3.train``: ``logs/ALGO/ENV_ID_N/`` holding ``ENV_ID.zip`` (final), ``best_model.zip``
  and ``rl_model_*_steps.zip`` (checkpoints), and the parameter folder ``ENV_ID/`` with ``config.yml`` (the
  hyperparameters, ``normalize`` among them), ``args.yml`` (the command line: algo, env, env_kwargs) and
  ``vecnormalize.pkl``. As in ``rl_zoo3.enjoy``, every model of such a run is normalised with that one
  ``vecnormalize.pkl`` (rl-zoo3 keeps no separate statistics for the best model).

:func:`parse_literal` reads the Python-literal strings of rl-zoo3 hyperparameter files (``policy_kwargs``,
``normalize``) without executing anything.
"""

from __future__ import annotations

import ast
import dataclasses
import json
import os
import pickle
import re
from pathlib import Path

import numpy as np

from auv_gym.envs.options import OPTION_NAMES, WORLD_OPTION_NAMES
from auv_gym.envs.time_limits import episode_steps

ALGOS = ("ppo", "sac", "td3", "sbx-sac", "sbx-td3")
"""The algorithms auv-gym trains and loads: stable-baselines3's PPO, SAC and TD3 (PyTorch), and SBX's
SAC and TD3 (stable-baselines3 in JAX, the ``sbx-rl`` package: ``pip install 'auv-gym[sbx]'``)."""

SBX_ALGOS = {"sbx-sac": "SAC", "sbx-td3": "TD3"}
"""The SBX algorithms of :data:`ALGOS` and their class names in ``sbx``. Same algorithm and hyperparameters
as SB3's, same run-folder format (``model.zip``, ``vecnormalize.pkl``); the networks are flax modules, the
update a jitted JAX function (docs/edition2.md, "Off-policy backend", measures the speed)."""


def float32_jax(algo: str):
    """A context in which an SBX algorithm builds, trains and acts: JAX in float32. A process that switched
    JAX to float64 (``auv_gym.jax``'s users, the twin's tests) would otherwise leak it into SBX's jitted
    update, whose ``lax.cond`` branches then differ in dtype (a TypeError). For other algorithms: nothing."""
    import contextlib

    if algo not in SBX_ALGOS:
        return contextlib.nullcontext()
    import jax

    return jax.enable_x64(False)


ENV_OPTION_KEYS = OPTION_NAMES
"""The env constructor options a trained run may record (and evaluation then reuses): every env option
(:mod:`auv_gym.envs.options`)."""

CHECKPOINTS = "checkpoints"
"""The subfolder of an ``auv-gym train`` run that holds its periodic checkpoints."""


def checkpoint_run(path: str | os.PathLike) -> Path | None:
    """The run folder of ``path`` if it is a model file in an ``auv-gym train`` run's
    ``checkpoints/`` (the run's ``config.json`` one level up), else None."""
    path = Path(path)
    run = path.parent.parent
    if path.is_file() and path.parent.name == CHECKPOINTS and (run / "config.json").is_file():
        return run
    return None


ACTIVATIONS = ("Tanh", "ReLU", "ELU", "LeakyReLU", "SiLU", "GELU")
"""The ``torch.nn`` activation classes a hyperparameter string may name (as ``nn.X``, ``th.nn.X`` or ``torch.nn.X``)."""

_UNSUPPORTED_ZOO_KEYS = ("env_wrapper", "frame_stack", "vec_env_wrapper")
"""rl-zoo3 hyperparameters that change what the agent observes: evaluation on raw observations can't honour them."""


def algo_class(algo: str):
    """The stable-baselines3 (or SBX) class of ``algo`` (one of :data:`ALGOS`). ``ValueError`` for an unknown
    name, or for an SBX algorithm when ``sbx-rl`` is not installed."""
    if algo not in ALGOS:
        raise ValueError(f"unknown algorithm {algo!r}; choose one of {list(ALGOS)}")
    if algo in SBX_ALGOS:
        try:
            import sbx
        except ImportError as exc:
            raise ValueError(f"{algo} needs the sbx-rl package (pip install 'auv-gym[sbx]'): {exc}") from None
        return getattr(sbx, SBX_ALGOS[algo])
    import stable_baselines3 as sb3

    return {"ppo": sb3.PPO, "sac": sb3.SAC, "td3": sb3.TD3}[algo]


def base_algo(algo: str) -> str:
    """The algorithm ``algo`` runs, whatever its library: ``sbx-sac`` is ``sac``, ``ppo`` is ``ppo``."""
    if algo not in ALGOS:
        raise ValueError(f"unknown algorithm {algo!r}; choose one of {list(ALGOS)}")
    return algo.removeprefix("sbx-")


# --------------------------------------------------------------------------- hyperparameter strings


def parse_literal(text: str, key: str):
    """The value of the Python-literal string ``text`` of hyperparameter ``key``, evaluated without executing code.

    Understands numbers, strings, booleans, None, lists, tuples, dicts, ``dict(name=value, ...)`` and the
    activation classes of :data:`ACTIVATIONS` (returned as the ``torch.nn`` classes). Anything else (names,
    attribute chains, calls other than ``dict``, operators, comprehensions, lambdas) raises ``ValueError``
    naming ``key``, so a shared YAML file cannot run code (``eval`` would).
    """
    if not isinstance(text, str):
        raise ValueError(f"{key}: expected a string, got {type(text).__name__}")
    try:
        tree = ast.parse(text.strip(), mode="eval")
    except (SyntaxError, ValueError, RecursionError, MemoryError) as exc:
        raise ValueError(f"{key}: cannot parse {text!r} ({type(exc).__name__})") from None

    def reject(node, what):
        allowed = "numbers, strings, booleans, None, [...], (...), {...}, dict(k=v, ...), nn."
        allowed += "/nn.".join(ACTIVATIONS)
        raise ValueError(f"{key}: {what} is not allowed in {text!r}; allowed: {allowed}")

    def value(node):
        if isinstance(node, ast.Constant):
            if node.value is None or isinstance(node.value, (bool, int, float, str)):
                return node.value
            reject(node, f"the constant {node.value!r}")
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)):
            operand = value(node.operand)
            if isinstance(operand, (int, float)) and not isinstance(operand, bool):
                return -operand if isinstance(node.op, ast.USub) else operand
            reject(node, "a sign on a non-number")
        if isinstance(node, ast.List):
            return [value(e) for e in node.elts]
        if isinstance(node, ast.Tuple):
            return tuple(value(e) for e in node.elts)
        if isinstance(node, ast.Dict):
            if any(k is None for k in node.keys):
                reject(node, "a ** unpacking")
            return {value(k): value(v) for k, v in zip(node.keys, node.values, strict=True)}
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id == "dict":
            if node.args or any(k.arg is None for k in node.keywords):
                reject(node, "dict() with positional or ** arguments")
            return {k.arg: value(k.value) for k in node.keywords}
        if isinstance(node, ast.Attribute):
            return activation(node)
        if isinstance(node, ast.Call):
            reject(node, f"the call {ast.unparse(node.func)}(...)")
        if isinstance(node, ast.Name):
            reject(node, f"the name {node.id!r}")
        reject(node, f"the expression {ast.unparse(node)!r}")

    def activation(node):
        chain = ast.unparse(node)
        prefix, _, name = chain.rpartition(".")
        if prefix in ("nn", "th.nn", "torch.nn") and name in ACTIVATIONS:
            from torch import nn

            return getattr(nn, name)
        reject(node, f"the attribute {chain!r}")

    try:
        return value(tree.body)
    except (TypeError, RecursionError) as exc:  # an unhashable dict key, or nesting deeper than Python's stack
        raise ValueError(f"{key}: cannot read {text!r} ({type(exc).__name__}: {exc})") from None


# --------------------------------------------------------------------------- rl-zoo3 run folders


def _read_yaml(path: Path) -> dict:
    """A config.yml or args.yml of rl-zoo3: YAML's safe loader plus the one Python tag rl-zoo3 writes (its
    files are dumps of ``collections.OrderedDict``, read here as plain dicts; no other object is built)."""
    import yaml

    class ZooLoader(yaml.SafeLoader):
        pass

    def ordered_dict(loader, node):
        pairs = loader.construct_sequence(node.value[0], deep=True) if node.value else []
        return {k: v for k, v in pairs}

    ZooLoader.add_constructor("tag:yaml.org,2002:python/object/apply:collections.OrderedDict", ordered_dict)
    try:
        data = yaml.load(path.read_text(), Loader=ZooLoader)
    except (OSError, yaml.YAMLError, TypeError, ValueError) as exc:
        raise ValueError(f"cannot read {path}: {type(exc).__name__}: {exc}") from None
    if not isinstance(data, dict):
        raise ValueError(f"{path}: expected a mapping, got {type(data).__name__}")
    return data


def zoo_params_folder(folder: Path) -> Path | None:
    """The parameter folder ``ENV_ID/`` of an rl-zoo3 run folder (the subfolder with ``config.yml`` or
    ``args.yml``), or None if ``folder`` is not one. Raises ``ValueError`` if several subfolders qualify."""
    if not folder.is_dir():
        return None
    has_params = lambda d: d.is_dir() and ((d / "config.yml").is_file() or (d / "args.yml").is_file())
    found = sorted(d for d in folder.iterdir() if has_params(d))
    if len(found) > 1:
        raise ValueError(f"{folder}: several rl-zoo3 parameter folders {[d.name for d in found]}; name the model file")
    return found[0] if found else None


def _normalize_kwargs(entry, source: str) -> dict | None:
    """VecNormalize keyword arguments from a ``normalize`` entry (bool, dict, or a dict-literal string), or None."""
    if isinstance(entry, str):
        entry = parse_literal(entry, f"normalize ({source})")
    if entry is None or entry is False:
        return None
    if entry is True:
        return {}
    if isinstance(entry, dict):
        return dict(entry)
    raise ValueError(f"normalize ({source}): expected a bool or a dict of VecNormalize arguments, got {entry!r}")


def _zoo_run(path: Path, params: Path, algo: str | None) -> tuple[Path, dict, Path | None]:
    """(model file, config dict, vecnormalize path or None) of the rl-zoo3 run with parameter folder ``params``."""
    folder = params.parent
    if path.is_file():
        model_file = path
    else:
        candidates = [folder / f"{params.name}.zip", folder / "best_model.zip"]
        model_file = next((c for c in candidates if c.is_file()), None)
        if model_file is None:
            raise ValueError(f"no model in rl-zoo3 run {folder}: neither {params.name}.zip nor best_model.zip")
    hyperparams = _read_yaml(params / "config.yml") if (params / "config.yml").is_file() else {}
    args = _read_yaml(params / "args.yml") if (params / "args.yml").is_file() else {}
    recorded = args.get("algo") or (folder.parent.name if folder.parent.name in ALGOS else None)
    if algo is not None and recorded is not None and algo != recorded:
        raise ValueError(f"model {model_file} is a {recorded} model, not {algo}")
    algo = algo or recorded
    if algo is None:
        raise ValueError(f"rl-zoo3 run {folder}: no args.yml names its algorithm; name it, e.g. ppo:{folder}")
    if algo not in ALGOS:
        raise ValueError(f"rl-zoo3 run {folder} is a {algo} run; auv-gym loads {list(ALGOS)}")
    # rl-zoo3's EnvironmentName: the gym id without its "module:" prefix, "/" replaced by "-".
    env = str(args.get("env") or params.name).split(":")[-1]
    unsupported = [k for k in _UNSUPPORTED_ZOO_KEYS if hyperparams.get(k)]
    if unsupported:
        raise ValueError(f"rl-zoo3 run {folder} uses {unsupported}; auv-gym evaluates agents on raw observations")
    env_options = dict(hyperparams.get("env_kwargs") or {})
    env_options.update(args.get("env_kwargs") or {})  # the command line's, as rl_zoo3.enjoy does
    env_options.pop("render_mode", None)
    if (params / "config.yml").is_file():
        norm = _normalize_kwargs(hyperparams.get("normalize", False), str(params / "config.yml"))
    else:  # no hyperparameters recorded: normalised exactly when statistics were saved
        norm = {} if (params / "vecnormalize.pkl").is_file() else None
    norm_file = params / "vecnormalize.pkl" if norm is not None and norm.get("norm_obs", True) else None
    config = {
        "source": "rl-zoo3",
        "algo": algo,
        "env": env,
        "env_options": env_options,
        "normalize": norm is not None,
        "seed": args.get("seed"),
        "hyperparams": hyperparams,
        "args": args,
    }
    return model_file, config, norm_file


class TrainedPolicy:
    """A saved SB3 (or SBX) agent with its observation normalisation, with ``predict`` on raw observations.

    Args:
        path: an ``auv-gym train`` run folder or one of its model files (checkpoints included), or an
            ``rl_zoo3.train`` run folder (``logs/ALGO/ENV_ID_N``) or one of its model files (see the module
            docstring). A folder gives its final model (``model.zip``; for rl-zoo3 ``ENV_ID.zip``, else
            ``best_model.zip``).
        algo: the algorithm (one of :data:`ALGOS`) if the run does not record it (an rl-zoo3 run without
            ``args.yml`` outside ``logs/ALGO/``); checked against the recorded one otherwise.

    Attributes:
        model: the SB3 model.
        algo: its algorithm.
        env: the env id it was trained on.
        env_options: the env constructor options it was trained with, e.g. ``action_mode``.
        model_file: the model file loaded.
        source: ``"auv-gym"`` or ``"rl-zoo3"``, the tool that trained it.
        config: the run's record, with those keys.

    Raises ``ValueError`` naming the file for a missing or corrupt model, configuration or normalisation.
    """

    def __init__(self, path: str | os.PathLike, algo: str | None = None):
        path = Path(path)
        if not path.exists():
            raise ValueError(f"no model at {path}")
        folder = checkpoint_run(path) or (path if path.is_dir() else path.parent)
        if algo is not None and algo not in ALGOS:
            raise ValueError(f"algo: unknown algorithm {algo!r}; choose one of {list(ALGOS)}")
        config_file = folder / "config.json"
        params = None if config_file.exists() else zoo_params_folder(folder)
        if params is not None:
            model_file, self.config, norm_file = _zoo_run(path, params, algo)
        else:
            model_file, norm_file = self._auv_gym_run(path, folder, config_file, algo)
        self.model_file, self.algo, self.env = model_file, self.config["algo"], self.config["env"]
        self.source = self.config.get("source", "auv-gym")
        self.env_options = dict(self.config.get("env_options") or {})
        unknown = sorted(set(self.env_options) - set(ENV_OPTION_KEYS))
        if unknown:
            raise ValueError(f"{folder}: unknown env options {unknown}; auv-gym evaluates with {list(ENV_OPTION_KEYS)}")
        try:
            with float32_jax(self.algo):
                self.model = algo_class(self.algo).load(str(model_file), device="cpu")
        except Exception as exc:  # corrupt zip or pickle: one clear message
            raise ValueError(f"cannot load model {model_file}: {type(exc).__name__}: {exc}") from None
        self.obs_rms, self.clip_obs, self.epsilon = None, 10.0, 1e-8
        if norm_file is not None:
            try:
                with open(norm_file, "rb") as f:
                    vecnorm = pickle.load(f)
            except Exception as exc:
                raise ValueError(f"cannot load normalisation {norm_file}: {type(exc).__name__}: {exc}") from None
            if getattr(vecnorm, "norm_obs", True):
                self.obs_rms, self.clip_obs, self.epsilon = vecnorm.obs_rms, vecnorm.clip_obs, vecnorm.epsilon

    def _auv_gym_run(self, path: Path, folder: Path, config_file: Path, algo: str | None) -> tuple[Path, Path | None]:
        model_file = path if path.is_file() else folder / "model.zip"
        if not config_file.exists():
            raise ValueError(
                f"no config.json in {folder}: neither an auv-gym run nor an rl-zoo3 run (ENV_ID/config.yml)"
            )
        if not model_file.exists():
            raise ValueError(f"no model at {model_file}")
        try:
            self.config = json.loads(config_file.read_text())
            recorded = self.config["algo"]
            self.config["env"]
        except (OSError, ValueError, KeyError, TypeError) as exc:
            raise ValueError(f"cannot read {config_file}: {type(exc).__name__}: {exc}") from None
        if algo is not None and algo != recorded:
            raise ValueError(f"model {model_file} is a {recorded} model, not {algo}")
        self.config["source"] = "auv-gym"
        norm = self.config.get("normalize", False)
        if isinstance(norm, str):  # a dict-literal string from the YAML's normalize entry
            norm = _normalize_kwargs(norm, str(config_file))
        if norm is None or norm is False or (isinstance(norm, dict) and not norm.get("norm_obs", True)):
            return model_file, None
        if model_file.parent != folder:  # a checkpoint: SB3's CheckpointCallback saves statistics with each
            step = re.fullmatch(r"(.+)_(\d+)_steps\.zip", model_file.name)
            if step is None:
                raise ValueError(f"{model_file}: not a checkpoint of auv-gym train (PREFIX_N_steps.zip)")
            return model_file, model_file.parent / f"{step[1]}_vecnormalize_{step[2]}_steps.pkl"
        name = "best_vecnormalize.pkl" if model_file.name.startswith("best") else "vecnormalize.pkl"
        return model_file, folder / name

    @property
    def acting_options(self) -> dict:
        """The env options the agent acts with: :attr:`env_options` without the training world
        (``disturbances``, ``severity``), which the evaluation chooses (an agent trained in
        ``ocean-train`` is published in the nominal and the ocean worlds)."""
        return {k: v for k, v in self.env_options.items() if k not in WORLD_OPTION_KEYS}

    def make_env(self, num_envs: int | None = None, **overrides):
        """The env this agent acts in: ``gym.make(self.env, **self.acting_options, **overrides)``, or with
        ``num_envs`` the native vector env (``gym.make_vec``); ``overrides`` add e.g. the evaluation world
        (``disturbances="ocean"``). Raises ``ValueError`` if an override changes what the agent acts on
        (its action mode, residual gains, time step...): see :meth:`check_env`."""
        import gymnasium as gym

        import auv_gym  # noqa: F401  (registers the envs)

        options = {**self.acting_options, **overrides}
        options.setdefault("max_episode_steps", episode_steps(self.env, **options))
        if num_envs is None:
            env = gym.make(self.env, **options)
        else:
            env = gym.make_vec(self.env, num_envs=num_envs, **options)
        try:
            self.check_env(env)
        except ValueError:
            env.close()
            raise
        return env

    def check_env(self, env) -> None:
        """Raise ``ValueError`` listing every difference between ``env`` and the env this agent was trained
        in that would change what its actions do: the env id, the observation and action shapes and, for
        auv-gym's envs (single, vector or SB3 VecEnv, wrapped or not), the action mode, residual scale and
        gains, control and simulation steps, integrator and episode duration. The world (disturbances,
        severity) is not compared: evaluating in another world is legitimate. An env that runs with the
        wrong options raises no error of its own (a residual agent on a direct-mode env scores a fraction of
        its return), hence this check."""
        problems = []
        env_id = _env_id(env)
        if env_id is not None and env_id != self.env:
            problems.append(f"env id {env_id}, trained on {self.env}")
        obs_space = getattr(env, "single_observation_space", None) or getattr(env, "observation_space", None)
        act_space = getattr(env, "single_action_space", None) or getattr(env, "action_space", None)
        for what, space, expected in (("observation", obs_space, self.model.observation_space),
                                      ("action", act_space, self.model.action_space)):  # fmt: skip
            shape = getattr(space, "shape", None)
            if shape is not None and expected is not None and tuple(shape[-len(expected.shape) :]) != expected.shape:
                problems.append(f"{what} shape {tuple(shape)}, the agent's {expected.shape}")
        core = _core_of(env)
        if core is not None and not problems:
            from auv_gym.envs.registry import make_core

            trained = make_core(self.env, **self.acting_options)
            problems += _core_settings(trained, core)
        if problems:
            hint = "make the env with load_agent(...).make_env() or gym.make(agent.env, **agent.acting_options)"
            raise ValueError(f"{self.model_file}: the env differs from the agent's: {'; '.join(problems)} ({hint})")

    def normalize(self, obs: np.ndarray) -> np.ndarray:
        """Observations (N, obs_dim) or (obs_dim,) as the agent saw them in training: VecNormalize's
        ``clip((obs - mean) / sqrt(var + eps), -clip_obs, clip_obs)`` as float32, or unchanged."""
        if self.obs_rms is None:
            return obs
        z = (obs - self.obs_rms.mean) / np.sqrt(self.obs_rms.var + self.epsilon)
        return np.clip(z, -self.clip_obs, self.clip_obs).astype(np.float32)

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        """SB3's ``predict`` on raw observations: (actions (N, action_dim) in [-1, 1], state). Raises
        ``ValueError`` for observations of another env's size."""
        observation = np.asarray(observation)
        expected = self.model.observation_space.shape
        if observation.shape[-len(expected) :] != expected:
            raise ValueError(f"{self.model_file}: observations of shape {observation.shape}, but the agent acts "
                             f"on {expected} (one {self.env} observation) or a batch of them")  # fmt: skip
        with float32_jax(self.algo):
            return self.model.predict(self.normalize(observation), state, episode_start, deterministic)


def load_agent(path: str | os.PathLike, env=None, algo: str | None = None) -> TrainedPolicy:
    """A trained agent ready to act outside the command line: its model, its observation normalisation and
    the env options it was trained with (a :class:`TrainedPolicy`, with :meth:`~TrainedPolicy.predict` on
    raw observations and :meth:`~TrainedPolicy.make_env` for its env).

    Both halves matter: ``PPO.load`` alone gives the network without its normalisation, and ``gym.make``
    alone the default env (direct mode), so a shipped residual agent scores a fraction of its return, with
    no error. ``env``, if given, is checked (:meth:`~TrainedPolicy.check_env`): ``ValueError`` where it
    differs from the agent's. ``path`` and ``algo`` are :class:`TrainedPolicy`'s."""
    agent = TrainedPolicy(path, algo=algo)
    if env is not None:
        agent.check_env(env)
    return agent


WORLD_OPTION_KEYS = WORLD_OPTION_NAMES
"""The env options that set the world an agent flies in, which an evaluation may change."""


def _env_id(env) -> str | None:
    """The registered id of an env (single, vector or SB3 VecEnv, wrapped or not), or None if unknown."""
    from auv_gym.envs.registry import env_id_of

    spec = getattr(env, "spec", None) or getattr(getattr(env, "unwrapped", None), "spec", None)
    if getattr(spec, "id", None):
        return spec.id.split(":")[-1]  # "auv_gym:AUVHeave-v0" names AUVHeave-v0
    while env is not None:  # AUVSB3VecEnv records its id; VecNormalize and SB3's other wrappers hold it in .venv
        name = getattr(env, "env_id", None)
        if isinstance(name, str):
            try:
                return env_id_of(name)
            except ValueError:
                return name
        env = getattr(env, "venv", None)
    return None


def _core_of(env):
    """The :class:`~auv_gym.envs.core.TrackingCore` behind an auv-gym env (through Gymnasium's and SB3's
    wrappers), or None for any other env."""
    for _ in range(100):  # a wrapper chain, never a cycle
        if env is None:
            return None
        core = getattr(env, "core", None)
        if core is not None and hasattr(core, "action_mode"):
            return core
        unwrapped = getattr(env, "unwrapped", None)
        env = unwrapped if unwrapped is not None and unwrapped is not env else getattr(env, "venv", None)
    return None


def _core_settings(trained, core) -> list[str]:
    """Every setting in which ``core`` differs from ``trained``, as ``name=env's value, trained with ...``."""
    settings = [("action_mode", lambda c: c.action_mode), ("control_dt", lambda c: c.control_dt),
                ("sim_dt", lambda c: c.sim_dt), ("integrator", lambda c: c.sim.integrator),
                ("duration", lambda c: c.duration)]  # fmt: skip
    residual = trained.action_mode == "residual" and core.action_mode == "residual"
    if residual:
        settings.append(("residual_scale", lambda c: c.residual_scale))
    out = [
        f"{name}={get(core)!r}, trained with {get(trained)!r}" for name, get in settings if get(trained) != get(core)
    ]
    if residual:
        ours, theirs = trained.residual_gains, core.residual_gains
        names = [f.name for f in dataclasses.fields(ours)]
        if not all(np.array_equal(getattr(ours, n), getattr(theirs, n)) for n in names):
            out.append("residual_gains differ from those recorded in training")
    return out
