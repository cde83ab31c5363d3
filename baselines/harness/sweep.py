"""Sweeps on Ray: a grid of training runs that runs on a laptop or a cluster, resumes, survives
failures, and ends in a results page (``auv-gym sweep``; the spec format is in docs/sweeps.md).

A sweep spec (YAML, keys :data:`SPEC_KEYS`) names a grid; each point of it is a *job*: a training
run (train with :func:`baselines.harness.training.train`, then evaluate the final model on the
``evaluate`` worlds), or the evaluation of a controller named in ``controllers``. Every job is one Ray
task. Its folder under the output directory is named from its configuration
(``ALGO/MODE/ENV/WORLD/seedK``, ``controllers/NAME/ENV``). The task trains in a scratch folder on its
worker and returns the files; the driver installs them (one rename) and then writes the completion
marker :data:`MARKER`, holding the sha256 of the job's canonical JSON configuration. A folder with a
marker whose hash matches its job is complete, so a re-run skips it, and the nodes of a cluster need
no shared file system.

Failures: an exception inside a job is retried ``retries`` times by the driver; a worker that dies is
retried ``retries`` times by Ray (``max_retries``); a job that still fails is reported and the others
go on. Ctrl-C cancels the pending tasks, shuts Ray down and leaves every finished job intact.

When the jobs end, :func:`aggregate` turns every completed job's evaluation into ``summary.json``
(entries in the format of docs/results/summary.json: IQM and 95 % stratified-bootstrap CIs over
training seeds, by ``rliable``), ``results.md`` (one table per env and evaluation world) and learning
curves under ``figures/``.
"""

from __future__ import annotations

import fnmatch
import functools
import hashlib
import inspect
import itertools
import json
import os
import shutil
import socket
import sys
import tempfile
import time
from collections import deque
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path

import numpy as np

from auv_gym.disturbances import PRESETS
from auv_gym.envs.registry import env_id_of, mission_for
from auv_gym.validation import positive_int, positive_number

from ..io import provenance, save_figure_atomic, write_atomic, write_json_atomic
from ..policies.rl import ALGOS
from .aggregates import aggregates_tables, mission_aggregates, plot_aggregates
from .specs import BUILTIN, BUILTIN_TUNED_TABLE

MARKER = "complete.json"
"""The completion marker of a job folder: written last, atomically, with the configuration's hash."""

SPEC_KEYS = {
    "description": "free text, shown on the results page",
    "algos": "list of RL algorithms (ppo, sac, td3)",
    "envs": "list of env ids (or mission names)",
    "modes": "list of action modes: direct, residual (default [direct])",
    "worlds": "list of training worlds: disturbance presets (default [nominal])",
    "seeds": "list of training seeds, or N for 0..N-1 (default [0])",
    "timesteps": "int, or {algo: int or {env: int}} (default: the hyperparameters' n_timesteps)",
    "n_envs": "parallel envs per run (default: the hyperparameters' n_envs)",
    "hyperparams": "{algo or algo/mode: rl-zoo3 YAML file, or a mapping of overrides of the shipped entry}",
    "env_options": "{env: {option: value}}: extra env options (e.g. duration), for training and evaluation",
    "exclude": "list of {algo, env, mode, world, seed, controller: value or list}: grid points to drop (a rule "
    "matches the points that have all its keys: training runs, or controller evaluations)",
    "controllers": "list of controllers evaluated beside the agents (open-loop, pid, geometric, geometric-tuned, "
    "geometric-integral)",
    "evaluate": "{episodes (20), seed (1000), worlds ([nominal])}: evaluation of every agent",
    "resources": "{cpus (1)}: CPUs per run",
    "retries": "retries of a failing run (default 2)",
    "n_evals": "periodic evaluations during training, the learning curve's points (default 10)",
    "checkpoints": "keep the training checkpoints in the run folders (default false)",
    "_fail_once": "tests only: true or job-folder patterns: those jobs raise on their first attempt",
    "_crash_once": "tests only: true or patterns: those jobs kill their worker once (needs a shared file system)",
}
"""Every key a sweep spec may hold, with what it means."""

MODES = ("direct", "residual")
EVALUATE_KEYS = {"episodes": 20, "seed": 1000, "worlds": ["nominal"]}
RESOURCE_KEYS = {"cpus": 1}
GRID_KEYS = {"algo": "algos", "env": "envs", "mode": "modes", "world": "worlds", "seed": "seeds",
             "controller": "controllers"}  # fmt: skip
# Keys of an rl-zoo3 entry that are not constructor arguments of the SB3 class (training.py reads them).
_ZOO_KEYS = {"n_envs", "n_timesteps", "policy", "normalize", "noise_type", "noise_std", "policy_kwargs"}
_ENV_OPTION_KEYS = ("residual_scale", "residual_gains", "control_dt", "sim_dt", "integrator", "duration")
BOOTSTRAP_REPS = 2000
"""Bootstrap resamples of every confidence interval (rliable's stratified bootstrap, percentile)."""
RAY_TEMP_DIR = "/tmp/ray"


class SpecError(ValueError):
    """A sweep spec that cannot run; the message is one line naming the key."""


def config_hash(config: dict) -> str:
    """sha256 of the canonical JSON of ``config`` (sorted keys, no spaces)."""
    return hashlib.sha256(json.dumps(config, sort_keys=True, separators=(",", ":")).encode()).hexdigest()


@dataclass(eq=False)
class Job:
    """One point of the grid: ``kind`` (``"train"`` or ``"controller"``), its folder ``path`` (relative
    to the output directory) and its ``config`` (everything of the spec that determines its result;
    hashed). What it reads from the package besides, the tuned gains, is :func:`job_inputs`."""

    kind: str
    path: str
    config: dict

    @property
    def hash(self) -> str:
        return config_hash(self.config)


@functools.cache
def _mission_of(env_id: str):
    """The mission whose gains ``env_id``'s built-in controllers use (AUVTrack-v0: its first reference's)."""
    from auv_gym.envs.registry import make_core

    return make_core(env_id).mission


def job_inputs(config: dict) -> dict:
    """The shipped tuned gains (``auv_gym/tuned_gains.json``) a job's result depends on, as they are now:
    a tuned controller's own entry for the env's mission (None: none ships), a residual agent's base law
    (the tuned geometric gains, or the thesis' where none ship, unless the spec's env options name the
    gains), else none. A job whose marker recorded other inputs is stale, so re-tuning the gains reruns
    exactly the jobs that use them (a spec's hash cannot see them: they are the package's, not the spec's)."""
    from auv_gym.control import GeometricGains, tuned_entry

    mission = _mission_of(config["env"])
    if config["kind"] == "controller":
        table = BUILTIN_TUNED_TABLE.get(config["policy"])
        if table is None:
            return {}
        entry = tuned_entry(table, mission)
        return {"tuned_gains": {table: entry["gains"] if entry else None}}
    if not _reads_package_base_law(config):
        return {}
    entry = tuned_entry("geometric", mission)
    return {"residual_gains": entry["gains"] if entry else GeometricGains.thesis(mission.gains).to_dict()}


def _reads_package_base_law(config: dict) -> bool:
    """Whether a training job's agent adds to the package's geometric law (residual mode, gains not
    named by the spec)."""
    return config["mode"] == "residual" and config["env_options"].get("residual_gains") is None


def _trained_inputs(folder: Path, config: dict) -> dict:
    """The inputs a finished training run read, from its own ``config.json``: training records a
    residual agent's base law there (``env_options.residual_gains``), exactly as the agent used it."""
    if not _reads_package_base_law(config):
        return {}
    return {"residual_gains": json.loads((folder / "config.json").read_text())["env_options"]["residual_gains"]}


def _recorded_inputs(out: Path, job: Job, record: dict) -> dict | None:
    """The inputs a finished job read: its marker's; for a marker from before markers recorded them, a
    training run's from its ``config.json`` and a controller's none if it reads no tuned gains, else
    None (unknown: it reruns, in seconds)."""
    if "inputs" in record:
        return record["inputs"]
    if job.kind == "train":
        return _trained_inputs(out / job.path, job.config)
    return {} if not job_inputs(job.config) else None


@dataclass
class Sweep:
    """A validated spec: its jobs and how to run them."""

    spec_path: str
    description: str
    jobs: list[Job]
    cpus: float
    retries: int
    keep_checkpoints: bool = False
    inject: dict = field(default_factory=dict)  # test-only failure injection (not part of any hash)


# --------------------------------------------------------------------------- spec validation


def _list(spec: dict, key: str, default=None) -> list:
    value = spec.get(key, default)
    if not isinstance(value, list) or not value:
        raise SpecError(f"{key} must be a non-empty list, got {value!r}")
    if len(set(map(str, value))) != len(value):
        raise SpecError(f"{key} has repeated entries: {value!r}")
    return value


def _seeds(value) -> list[int]:
    if isinstance(value, int) and not isinstance(value, bool):
        return list(range(positive_int(value, "seeds")))
    if not isinstance(value, list) or not value:
        raise SpecError(f"seeds must be a non-empty list of integers >= 0 or a count N, got {value!r}")
    for s in value:
        if isinstance(s, bool) or not isinstance(s, int) or s < 0:
            raise SpecError(f"seeds must hold integers >= 0, got {s!r}")
    if len(set(value)) != len(value):
        raise SpecError(f"seeds has repeated entries: {value!r}")
    return list(value)


def _world(value, key: str) -> str:
    if value not in PRESETS:
        raise SpecError(f"{key}: unknown world {value!r}; choose from {sorted(PRESETS)}")
    return value


def _env(value, key: str) -> str:
    try:
        return env_id_of(value)
    except ValueError as exc:
        raise SpecError(f"{key}: {exc}") from None


def _mapping(spec: dict, key: str, allowed: dict) -> dict:
    value = spec.get(key, {})
    if not isinstance(value, dict):
        raise SpecError(f"{key} must be a mapping with keys {sorted(allowed)}, got {value!r}")
    unknown = sorted(set(value) - set(allowed))
    if unknown:
        raise SpecError(f"unknown key {key}.{unknown[0]}; allowed {sorted(allowed)}")
    return {**allowed, **value}


def _hyperparams(spec: dict, algos: list[str], modes: list[str], envs: list[str], base_dir: Path) -> dict:
    """{(algo, mode, env): the resolved rl-zoo3 entry}: from the shipped files, or a file, or overrides of
    the shipped entry, given under ``ALGO`` or (for one mode, taking precedence) ``ALGO/MODE``."""
    from ..policies.rl import algo_class
    from .training import load_hyperparams

    table = spec.get("hyperparams", {})
    if not isinstance(table, dict):
        raise SpecError(f"hyperparams must be a mapping {{algo: file or overrides}}, got {table!r}")
    allowed_keys = algos + [f"{a}/{m}" for a in algos for m in modes]
    for key in table:
        if key not in allowed_keys:
            raise SpecError(f"unknown key hyperparams.{key}; allowed {allowed_keys}")
    out = {}
    for algo, mode in itertools.product(algos, modes):
        key = f"{algo}/{mode}" if f"{algo}/{mode}" in table else algo
        source = table.get(key)
        path, overrides = None, {}
        if isinstance(source, str):
            path = Path(source) if Path(source).is_absolute() else base_dir / source
            if not path.is_file():
                raise SpecError(f"hyperparams.{key}: no file {path}")
        elif isinstance(source, dict):
            allowed = (set(inspect.signature(algo_class(algo).__init__).parameters) - {"self", "env"}) | _ZOO_KEYS
            unknown = sorted(set(source) - allowed)
            if unknown:
                raise SpecError(f"unknown key hyperparams.{key}.{unknown[0]}; not an rl-zoo3 or {algo} argument")
            overrides = source
        elif source is not None:
            raise SpecError(f"hyperparams.{key} must be a file name or a mapping of overrides, got {source!r}")
        for env in envs:
            try:
                out[algo, mode, env] = {**load_hyperparams(algo, env, path), **overrides}
            except ValueError as exc:
                raise SpecError(f"hyperparams.{key}: {exc}") from None
            except Exception as exc:  # YAML syntax and the like: still one line naming the key
                raise SpecError(f"hyperparams.{key}: cannot read {path}: {' '.join(str(exc).split())}") from None
    return out


def _timesteps(spec: dict, algo: str, env: str, hp: dict) -> int:
    value = spec.get("timesteps")
    key = "timesteps"
    if isinstance(value, dict):
        value, key = value.get(algo), f"timesteps.{algo}"
        if isinstance(value, dict):
            value, key = value.get(env), f"timesteps.{algo}.{env}"
    if value is None:
        value, key = hp.get("n_timesteps"), f"n_timesteps of the {algo} hyperparameters of {env}"
    if isinstance(value, float) and value.is_integer():  # YAML's 1e6 is a float
        value = int(value)
    try:
        return positive_int(value, key)
    except ValueError as exc:
        raise SpecError(str(exc)) from None


def _check_timesteps_keys(spec: dict, algos: list[str], envs: list[str]) -> None:
    value = spec.get("timesteps")
    if value is None or not isinstance(value, dict):
        return
    for algo, sub in value.items():
        if algo not in algos:
            raise SpecError(f"timesteps.{algo}: not one of the sweep's algos {algos}")
        if isinstance(sub, dict):
            for env in sub:
                if _env(env, f"timesteps.{algo}") not in envs:
                    raise SpecError(f"timesteps.{algo}.{env}: not one of the sweep's envs {envs}")


def _excluded(exclude: list[dict], point: dict) -> bool:
    for rule in exclude:
        if all(k in point and point[k] in (v if isinstance(v, list) else [v]) for k, v in rule.items()):
            return True
    return False


def _exclude_rules(spec: dict) -> list[dict]:
    rules = spec.get("exclude", [])
    if not isinstance(rules, list):
        raise SpecError(f"exclude must be a list of mappings, got {rules!r}")
    out = []
    for i, rule in enumerate(rules):
        if not isinstance(rule, dict) or not rule:
            raise SpecError(f"exclude[{i}] must be a non-empty mapping with keys {sorted(GRID_KEYS)}, got {rule!r}")
        unknown = sorted(set(rule) - set(GRID_KEYS))
        if unknown:
            raise SpecError(f"unknown key exclude[{i}].{unknown[0]}; allowed {sorted(GRID_KEYS)}")
        rule = dict(rule)
        if "env" in rule:
            envs = rule["env"] if isinstance(rule["env"], list) else [rule["env"]]
            rule["env"] = [_env(e, f"exclude[{i}].env") for e in envs]
        out.append(rule)
    return out


def build_sweep(spec: dict, spec_path: str = "<spec>", base_dir: str | os.PathLike = ".") -> Sweep:
    """Validate a parsed spec completely and expand its grid; :class:`SpecError` (one line, naming
    the key) on anything wrong. Relative hyperparameter files are read from ``base_dir``."""
    if not isinstance(spec, dict):
        raise SpecError(f"a sweep spec is a YAML mapping with keys {sorted(SPEC_KEYS)}, got {type(spec).__name__}")
    unknown = sorted(set(spec) - set(SPEC_KEYS))
    if unknown:
        raise SpecError(f"unknown key {unknown[0]!r}; allowed {sorted(k for k in SPEC_KEYS if k[0] != '_')}")
    controllers = _list(spec, "controllers") if "controllers" in spec else []
    for c in controllers:
        if c not in BUILTIN:
            raise SpecError(f"controllers: unknown controller {c!r}; choose from {list(BUILTIN)}")
    algos = _list(spec, "algos") if "algos" in spec or not controllers else []
    for a in algos:
        if a not in ALGOS:
            raise SpecError(f"algos: unknown algorithm {a!r}; choose from {list(ALGOS)}")
    envs = [_env(e, "envs") for e in _list(spec, "envs")]
    if len(set(envs)) != len(envs):
        raise SpecError(f"envs names an env twice: {spec['envs']!r}")
    modes = _list(spec, "modes", ["direct"])
    for m in modes:
        if m not in MODES:
            raise SpecError(f"modes: unknown mode {m!r}; choose from {list(MODES)}")
    worlds = [_world(w, "worlds") for w in _list(spec, "worlds", ["nominal"])]
    seeds = _seeds(spec.get("seeds", [0]))
    evaluate = _mapping(spec, "evaluate", EVALUATE_KEYS)
    episodes = positive_int(evaluate["episodes"], "evaluate.episodes")
    first = evaluate["seed"]
    if isinstance(first, bool) or not isinstance(first, int) or first < 0:
        raise SpecError(f"evaluate.seed must be an integer >= 0, got {first!r}")
    if not isinstance(evaluate["worlds"], list) or not evaluate["worlds"]:
        raise SpecError(f"evaluate.worlds must be a non-empty list, got {evaluate['worlds']!r}")
    eval_worlds = [_world(w, "evaluate.worlds") for w in evaluate["worlds"]]
    evaluation = {"episodes": episodes, "seed": first, "worlds": eval_worlds}
    resources = _mapping(spec, "resources", RESOURCE_KEYS)
    cpus = positive_number(resources["cpus"], "resources.cpus")
    retries = spec.get("retries", 2)
    if isinstance(retries, bool) or not isinstance(retries, int) or retries < 0:
        raise SpecError(f"retries must be an integer >= 0, got {retries!r}")
    n_evals = positive_int(spec.get("n_evals", 10), "n_evals")
    n_envs = spec.get("n_envs")
    n_envs = None if n_envs is None else positive_int(n_envs, "n_envs")
    checkpoints = spec.get("checkpoints", False)
    if not isinstance(checkpoints, bool):
        raise SpecError(f"checkpoints must be true or false, got {checkpoints!r}")
    env_options = spec.get("env_options", {})
    if not isinstance(env_options, dict):
        raise SpecError(f"env_options must be a mapping {{env: {{option: value}}}}, got {env_options!r}")
    env_options = {_env(e, "env_options"): o for e, o in env_options.items()}
    for env, options in env_options.items():
        if env not in envs:
            raise SpecError(f"env_options.{env}: not one of the sweep's envs {envs}")
        if not isinstance(options, dict):
            raise SpecError(f"env_options.{env} must be a mapping of env options, got {options!r}")
        bad = sorted(set(options) - set(_ENV_OPTION_KEYS))
        if bad:
            raise SpecError(f"unknown key env_options.{env}.{bad[0]}; allowed {list(_ENV_OPTION_KEYS)}")
    _check_timesteps_keys(spec, algos, envs)
    hyperparams = _hyperparams(spec, algos, modes, envs, Path(base_dir)) if algos else {}
    exclude = _exclude_rules(spec)

    # Controllers first (seconds each; the aggregates normalise by them), then training world outermost:
    # a sweep cut short has whole worlds done, not a few seeds of each.
    jobs = []
    for name, env in itertools.product(controllers, envs):
        if _excluded(exclude, {"controller": name, "env": env}):
            continue
        config = {"kind": "controller", "policy": name, "env": env, "env_options": env_options.get(env, {}),
                  "evaluate": evaluation}  # fmt: skip
        jobs.append(Job("controller", f"controllers/{name}/{env}", config))
    for world, algo, mode, env, seed in itertools.product(worlds, algos, modes, envs, seeds):
        point = {"algo": algo, "env": env, "mode": mode, "world": world, "seed": seed}
        if _excluded(exclude, point):
            continue
        hp = hyperparams[algo, mode, env]
        config = {
            "kind": "train", **point,
            "timesteps": _timesteps(spec, algo, env, hp),
            "n_envs": n_envs if n_envs is not None else int(hp.get("n_envs", 8)),
            "hyperparams": hp,
            "env_options": env_options.get(env, {}),
            "n_evals": n_evals,
            "evaluate": evaluation,
        }  # fmt: skip
        jobs.append(Job("train", f"{algo}/{mode}/{env}/{world}/seed{seed}", config))
    if not jobs:
        raise SpecError("the grid is empty: exclude removes every run and no controllers are named")
    inject = {}
    for key in ("_fail_once", "_crash_once"):
        value = spec.get(key, False)
        if value is True or (isinstance(value, list) and all(isinstance(v, str) for v in value)):
            inject[key[1:]] = ["*"] if value is True else value
        elif value is not False:
            raise SpecError(f"{key} must be true, false or a list of job-folder patterns, got {value!r}")
    return Sweep(spec_path, str(spec.get("description", "")), jobs, cpus, retries, checkpoints, inject)


def load_sweep(path: str | os.PathLike) -> Sweep:
    """Read and validate the spec file at ``path`` (relative hyperparameter files: beside it)."""
    import yaml

    path = Path(path)
    if not path.is_file():
        raise SpecError(f"no sweep spec at {path}")
    try:
        spec = yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        raise SpecError(f"{path} is not valid YAML: {' '.join(str(exc).split())}") from None
    try:
        return build_sweep(spec, str(path), path.parent)
    except SpecError as exc:
        raise SpecError(f"sweep spec {path}: {exc}") from None
    except ValueError as exc:  # a shared validator's message already names the key
        raise SpecError(f"sweep spec {path}: {exc}") from None


def job_status(out: Path, job: Job) -> str:
    """``"done"`` (a marker with this job's hash and inputs), ``"stale"`` (a marker of another
    configuration or other tuned gains, or an unreadable one: the job reruns) or ``"todo"``."""
    marker = out / job.path / MARKER
    if not marker.exists():
        return "todo"
    try:
        record = json.loads(marker.read_text())
        if record.get("config_hash") != job.hash:
            return "stale"
        return "done" if _recorded_inputs(out, job, record) == job_inputs(job.config) else "stale"
    except (OSError, ValueError, AttributeError, KeyError):
        return "stale"


# --------------------------------------------------------------------------- the Ray task


def _limit_threads(cpus: float) -> None:
    """One run's torch and numba threads to its CPU share (Ray reserves, it does not pin)."""
    import numba
    import torch

    n = max(1, int(cpus))
    torch.set_num_threads(n)
    numba.set_num_threads(min(n, numba.config.NUMBA_NUM_THREADS))


def _evaluate_worlds(spec: str, env: str, evaluate: dict, env_options: dict) -> dict:
    from .specs import evaluate_spec

    seeds = list(range(evaluate["seed"], evaluate["seed"] + evaluate["episodes"]))
    out = {}
    for world in evaluate["worlds"]:
        extra = {**env_options, **({"disturbances": world} if world != "nominal" else {})}
        r = evaluate_spec(spec, env, seeds, extra_options=extra or None)
        out[world] = {
            "seeds": seeds,
            "summary": r["summary"],
            "episodes": {k: v.tolist() for k, v in r["episodes"].items()},
        }
    return out


def execute_job(config: dict, attempt: int = 0, cpus: float = 1.0, keep_checkpoints: bool = False,
                inject: dict | None = None, command: str | None = None) -> dict:  # fmt: skip
    """Run one job (the body of its Ray task) in a scratch folder and return ``{"files": {relative path:
    bytes}, "wall_time_s": float, "inputs": the tuned gains it read (see job_inputs)}``; ``attempt``
    counts the driver's retries (0 first), ``inject`` the test-only failures of the spec, ``command``
    the sweep command a trained agent's provenance records (the worker's own argv says nothing)."""
    import yaml

    inject = inject or {}
    if inject.get("fail_once") and attempt == 0:
        raise RuntimeError("injected failure (_fail_once) on the first attempt")
    if inject.get("crash_once"):
        flag = Path(inject["crash_once"])
        if not flag.exists():
            flag.write_text("crashed once\n")
            os._exit(1)  # a worker death, as an OOM kill or a lost node would be
    _limit_threads(cpus)
    start, inputs = time.time(), job_inputs(config)  # a controller's gains as it reads them
    stage = Path(tempfile.mkdtemp(prefix="auv-gym-job-"))
    try:
        env, env_options = config["env"], dict(config["env_options"])
        if config["kind"] == "train":
            from .training import train

            hp_file = stage / "hyperparams.yml"
            write_atomic(hp_file, yaml.safe_dump({env: config["hyperparams"]}, sort_keys=False))
            options = dict(env_options)
            if config["mode"] == "residual":
                options["action_mode"] = "residual"
            if config["world"] != "nominal":
                options["disturbances"] = config["world"]
            train(config["algo"], env, config["timesteps"], config["seed"], config["n_envs"], stage, options,
                  str(hp_file), progress_bar=False, n_evals=config["n_evals"], command=command)  # fmt: skip
            inputs = _trained_inputs(stage, config)  # the base law as training recorded it
            if not keep_checkpoints:
                shutil.rmtree(stage / "checkpoints", ignore_errors=True)
            spec = f"{config['algo']}:{stage}"
        else:
            spec = config["policy"]
        evaluation = _evaluate_worlds(spec, env, config["evaluate"], env_options)
        write_json_atomic(stage / "evaluation.json", {"config_hash": config_hash(config), "worlds": evaluation})
        files = {p.relative_to(stage).as_posix(): p.read_bytes() for p in sorted(stage.rglob("*")) if p.is_file()}
    finally:
        shutil.rmtree(stage, ignore_errors=True)
    return {"files": files, "wall_time_s": time.time() - start, "inputs": inputs}


def _job_command(sweep: Sweep, out: Path, job: Job) -> str:
    """The command that ran ``job``, as its agent's provenance records it."""
    return f"auv-gym sweep {sweep.spec_path} --out {out} (job {job.path})"


def install(out: Path, job: Job, result: dict, attempts: int) -> None:
    """Write a finished job's files into its folder (staged, then renamed into place), then its marker."""
    final = out / job.path
    stage = final.parent / f".{final.name}.partial"
    shutil.rmtree(stage, ignore_errors=True)
    for rel, data in result["files"].items():
        target = stage / rel
        target.parent.mkdir(parents=True, exist_ok=True)
        target.write_bytes(data)
    if final.exists():
        shutil.rmtree(final)
    os.replace(stage, final)
    marker = {"config_hash": job.hash, "config": job.config, "attempts": attempts, "wall_time_s": result["wall_time_s"],
              "finished_utc": datetime.now(timezone.utc).isoformat(timespec="seconds")}  # fmt: skip
    if "inputs" in result:  # (a worker of an older version returns none: the status then reads config.json)
        marker["inputs"] = result["inputs"]
    write_json_atomic(final / MARKER, marker)


# --------------------------------------------------------------------------- the driver


def check_address(address: str | None) -> None:
    """``ValueError`` (one line, naming ``--address``) unless ``address`` is None, ``auto``, or a
    ``HOST:PORT`` / ``ray://HOST:PORT`` that accepts a TCP connection within 5 s."""
    if address is None or address == "auto":
        return
    hostport = address[len("ray://") :] if address.startswith("ray://") else address
    host, sep, port = hostport.rpartition(":")
    if not sep or not host or not port.isdigit():
        raise ValueError(f"--address must be auto, HOST:PORT or ray://HOST:PORT, got {address!r}")
    try:
        socket.create_connection((host, int(port)), timeout=5).close()
    except OSError as exc:
        raise ValueError(f"--address {address}: unreachable ({exc.strerror or exc})") from None


def _ray_env() -> None:
    os.environ.setdefault("RAY_DISABLE_USAGE_STATS", "1")
    os.environ.setdefault("RAY_DEDUP_LOGS", "1")


def init_ray(address: str | None, num_cpus: int | None) -> bool:
    """Start a local Ray (``address`` None: in-process, no dashboard, ``num_cpus`` CPUs, temp files
    under /tmp/ray) or join the cluster at ``address``; reuse a Ray already initialised in this
    process. Returns whether this call started it (and so must shut it down)."""
    import logging

    import ray

    if ray.is_initialized():
        return False
    _ray_env()
    try:
        if address is None:
            ray.init(address="local", num_cpus=num_cpus, include_dashboard=False, _temp_dir=RAY_TEMP_DIR,
                     log_to_driver=False, logging_level=logging.WARNING)  # fmt: skip
        else:
            ray.init(address=address, log_to_driver=False, logging_level=logging.WARNING)
    except (ConnectionError, RuntimeError) as exc:
        raise ValueError(f"--address {address}: cannot join a Ray cluster ({' '.join(str(exc).split())})") from None
    return True


def _error_line(exc: BaseException) -> str:
    """The last line of a task's error (its exception), for a one-line report."""
    cause = getattr(exc, "cause", None) or exc
    text = f"{type(cause).__name__}: {cause}" if not isinstance(cause, str) else cause
    lines = [line for line in str(text).splitlines() if line.strip()]
    return lines[-1].strip() if lines else type(exc).__name__


def _print_grid(sweep: Sweep, statuses: dict, echo) -> None:
    echo(f"{'#':>4}  {'status':6}  {'timesteps':>9}  folder")
    for i, job in enumerate(sweep.jobs):
        steps = job.config.get("timesteps", "-")
        echo(f"{i:>4}  {statuses[job.path]:6}  {steps:>9}  {job.path}")
    counts = {s: sum(v == s for v in statuses.values()) for s in ("done", "stale", "todo")}
    echo(f"{len(sweep.jobs)} jobs: {counts['done']} done, {counts['stale']} stale (rerun), {counts['todo']} to run")


def run_sweep(spec_path, out, *, address=None, max_concurrent=None, dry_run=False, num_cpus=None, progress=True,
              echo=print) -> dict:  # fmt: skip
    """Run (or resume) the sweep of ``spec_path`` into ``out``, then aggregate it.

    Args:
        spec_path (str | os.PathLike): the YAML spec (:data:`SPEC_KEYS`).
        out (str | os.PathLike): output directory: job folders, ``summary.json``, ``results.md``, ``figures/``.
        address (str | None): None (a local Ray, started in-process), ``"auto"`` or ``"ray://HOST:10001"``.
        max_concurrent (int | None): at most this many jobs in flight (default: as many as Ray's CPUs allow).
        dry_run (bool): print the grid and each job's status, start nothing.
        num_cpus (int | None): CPUs of the local Ray (default: this machine's); ignored with ``address``.
        progress (bool): show the live bar.
        echo (Callable[[str], None]): where lines go.

    Returns:
        ``{"jobs", "done", "skipped", "failed": [[path, error], ...], "interrupted", "wall_time_s"}``.
    """
    start = time.time()
    sweep = load_sweep(spec_path)  # validates the whole spec before anything starts
    if max_concurrent is not None:
        max_concurrent = positive_int(max_concurrent, "--max-concurrent")
    if address is None:
        num_cpus = positive_int(num_cpus, "--num-cpus") if num_cpus is not None else os.cpu_count() or 1
        if sweep.cpus > num_cpus:
            raise SpecError(f"sweep spec {spec_path}: resources.cpus = {sweep.cpus:g} exceeds the {num_cpus} CPUs of "
                            f"the local Ray (--num-cpus)")  # fmt: skip
    elif not isinstance(address, str):
        raise ValueError(f"--address must be a string, got {address!r}")
    out = Path(out)
    statuses = {job.path: job_status(out, job) for job in sweep.jobs}
    if dry_run:
        _print_grid(sweep, statuses, echo)
        return {"jobs": len(sweep.jobs), "done": 0, "skipped": 0, "failed": [], "interrupted": False,
                "wall_time_s": time.time() - start}  # fmt: skip
    todo = [job for job in sweep.jobs if statuses[job.path] != "done"]
    report = {"jobs": len(sweep.jobs), "done": 0, "skipped": len(sweep.jobs) - len(todo), "failed": [],
              "interrupted": False}  # fmt: skip
    if todo:
        check_address(address)
        started = init_ray(address, num_cpus)
        try:
            out.mkdir(parents=True, exist_ok=True)
            # Cancel on Ctrl-C unless this call started a local Ray (its shutdown ends the workers).
            local = started and address is None
            _drive(sweep, todo, out, max_concurrent, report, progress, echo, cancel_on_interrupt=not local)
        finally:
            if started:
                import ray

                ray.shutdown()
    if report["interrupted"]:
        report["wall_time_s"] = time.time() - start
        echo(f"interrupted after {report['wall_time_s']:.0f} s: {report['done']} jobs finished and kept; run the "
             f"same command again to resume")  # fmt: skip
        return report
    aggregate(sweep, out, report)
    report["wall_time_s"] = time.time() - start
    echo(
        f"sweep {spec_path}: {len(sweep.jobs)} jobs: {report['done']} run, {report['skipped']} skipped (done "
        f"before), {len(report['failed'])} failed, in {report['wall_time_s']:.0f} s; results in {out / 'results.md'}"
    )
    for path, error in report["failed"]:
        echo(f"  failed: {path}: {error}")
    return report


def _drive(sweep: Sweep, todo: list[Job], out: Path, max_concurrent, report: dict, progress: bool, echo,
           cancel_on_interrupt: bool) -> None:  # fmt: skip
    """Submit the jobs to Ray, at most ``max_concurrent`` at a time, retry, install, show progress."""
    import ray
    from ray.exceptions import RayError, RayTaskError
    from tqdm import tqdm

    remote = ray.remote(execute_job)
    capacity = max(1, int(ray.cluster_resources().get("CPU", 1) // sweep.cpus))
    limit = min(max_concurrent or len(todo), len(todo))
    queue = deque((job, 0) for job in todo)
    pending: dict = {}
    bar = tqdm(total=len(todo), unit="run", desc="sweep", disable=not progress, dynamic_ncols=True, file=sys.stderr)
    say = bar.write if progress else echo

    def submit(job: Job, attempt: int) -> None:
        matches = lambda key: any(fnmatch.fnmatch(job.path, p) for p in sweep.inject.get(key, []))  # noqa: E731
        inject = {"fail_once": matches("fail_once")}
        if matches("crash_once"):  # the flag file tells the retry that the first attempt crashed
            inject["crash_once"] = str((out / f".crash_once-{job.hash[:16]}").resolve())
        cpus = sweep.cpus if job.kind == "train" else min(sweep.cpus, 1.0)
        ref = remote.options(num_cpus=cpus, max_retries=sweep.retries, retry_exceptions=False).remote(
            job.config, attempt, cpus, sweep.keep_checkpoints, inject, _job_command(sweep, out, job)
        )
        pending[ref] = (job, attempt)

    def show() -> None:
        running = min(len(pending), capacity)
        bar.set_postfix_str(f"running {running}, queued {len(queue) + len(pending) - running}, "
                            f"failed {len(report['failed'])}")  # fmt: skip

    try:
        while queue or pending:
            while queue and len(pending) < limit:
                submit(*queue.popleft())
            show()
            ready, _ = ray.wait(list(pending), num_returns=1, timeout=1.0)
            for ref in ready:
                job, attempt = pending.pop(ref)
                try:
                    result = ray.get(ref)
                    install(out, job, result, attempt + 1)
                except RayTaskError as exc:  # the job raised: the driver retries it
                    if attempt < sweep.retries:
                        say(f"retrying {job.path} (attempt {attempt + 2}/{sweep.retries + 1}): {_error_line(exc)}")
                        queue.appendleft((job, attempt + 1))
                        continue
                    report["failed"].append([job.path, _error_line(exc)])
                except (RayError, OSError) as exc:  # its worker died (Ray retried it) or it could not be written
                    report["failed"].append([job.path, _error_line(exc)])
                else:
                    report["done"] += 1
                    say(f"done {job.path} in {result['wall_time_s']:.0f} s")
                bar.update(1)
                show()
    except KeyboardInterrupt:
        report["interrupted"] = True
        # Nothing a cancelled job did reaches ``out`` (the driver installs results), so cancelling only
        # frees the workers. A local Ray's shutdown ends them; a cluster's are asked to stop. Never
        # force=True: a force-kill racing the task's own completion trips a Ray CHECK and aborts the driver.
        if cancel_on_interrupt:
            for ref in pending:
                ray.cancel(ref, force=False)
        pending.clear()
    finally:
        bar.close()


# --------------------------------------------------------------------------- aggregation


def _iqm(scores: np.ndarray) -> float:
    """Interquartile mean of all of ``scores``: scipy's ``trim_mean(scores, 0.25, axis=None)``, which is
    rliable's ``aggregate_iqm``, without scipy's per-call wrapper (it dominates 2000 bootstrap resamples)."""
    v = np.sort(scores, axis=None)
    cut = int(0.25 * v.size)
    return float(v[cut : v.size - cut].mean())


def iqm_ci(scores, *, over: str = "runs") -> tuple[float, list[float]]:
    """Point estimate and 95 % percentile stratified-bootstrap CI (rliable's ``StratifiedBootstrap``,
    :data:`BOOTSTRAP_REPS` resamples, fixed seed) of ``scores`` (n,): the IQM of n runs
    (``over="runs"``), or the mean of n episodes of a single run (``over="episodes"``)."""
    from rliable import library as rly
    from rliable import metrics

    scores = np.asarray(scores, dtype=float).reshape(-1, 1)  # (runs, tasks=1), rliable's layout
    point = float(metrics.aggregate_iqm(scores) if over == "runs" else metrics.aggregate_mean(scores))
    stat = (lambda s: np.array([_iqm(s)])) if over == "runs" else (lambda s: np.array([s.mean()]))
    # rliable resamples with the global NumPy RNG (np.random.choice): seed it for reproducible CIs, then restore it.
    state = np.random.get_state()  # noqa: NPY002
    np.random.seed(0)  # noqa: NPY002
    try:
        ci = rly.StratifiedBootstrap(scores).conf_int(stat, reps=BOOTSTRAP_REPS, size=0.95, method="percentile")
    finally:
        np.random.set_state(state)  # noqa: NPY002
    return point, [float(ci[0, 0]), float(ci[1, 0])]


SUMMARY_METRICS = ("return", "rms_position_error", "rms_attitude_error")
"""The metrics of which a summary entry holds per-seed values, IQM and CI."""


def policy_label(algo: str, mode: str, train_world: str) -> str:
    """The label of a group of agents: ``ppo``, ``ppo-residual``, ``sac [ocean-train]``..."""
    label = algo + ("-residual" if mode == "residual" else "")
    return label if train_world == "nominal" else f"{label} [{train_world}]"


def _group_key(job: Job) -> tuple:
    c = job.config
    if job.kind == "controller":
        return (c["env"], c["policy"], None, None)
    return (c["env"], policy_label(c["algo"], c["mode"], c["world"]), c["algo"], c["mode"], c["world"])


def _entries(sweep: Sweep, out: Path) -> tuple[list[dict], list[dict], list[dict]]:
    """Summary entries (one per env, evaluation world, policy) and learning curves of the groups whose
    jobs are all done (a group of agents is all its training seeds: an IQM over a few of them would be
    another statistic), and ``{env, policy, done, of}`` for the groups still incomplete."""
    groups: dict = {}
    sizes: dict = {}
    for job in sweep.jobs:
        sizes[_group_key(job)] = sizes.get(_group_key(job), 0) + 1
        if job_status(out, job) != "done":
            continue
        folder = out / job.path
        evaluation = json.loads((folder / "evaluation.json").read_text())["worlds"]
        groups.setdefault(_group_key(job), []).append((job, folder, evaluation))
    incomplete = [{"env": key[0], "policy": key[1], "done": len(groups.get(key, [])), "of": size}
                  for key, size in sizes.items() if 0 < len(groups.get(key, [])) < size]  # fmt: skip
    groups = {key: members for key, members in groups.items() if len(members) == sizes[key]}
    entries, curves = [], []
    for key, members in groups.items():
        members.sort(key=lambda m: m[0].config.get("seed", 0))
        env, label = key[0], key[1]
        first = members[0][0].config
        for world in first["evaluate"]["worlds"]:
            evals = [m[2][world] for m in members]
            entry = {
                "env": env, "world": world, "policy": label, "algo": first.get("algo"),
                "mode": first.get("mode"), "train_world": first.get("world"), "eval_seeds": evals[0]["seeds"],
                "train_seeds": [m[0].config["seed"] for m in members] if first["kind"] == "train" else None,
                "agents": [m[0].path for m in members] if first["kind"] == "train" else None,
                "timesteps": first.get("timesteps"),
                "ci_over": "training seeds" if first["kind"] == "train" else "evaluation episodes",
            }  # fmt: skip
            for metric in SUMMARY_METRICS:
                per_seed = [float(np.mean(e["episodes"][metric])) for e in evals]
                if first["kind"] == "train":
                    point, ci = iqm_ci(per_seed, over="runs")
                else:
                    point, ci = iqm_ci(evals[0]["episodes"][metric], over="episodes")
                name = "return" if metric == "return" else metric
                entry[f"per_seed_{name}"], entry[f"iqm_{name}"], entry[f"ci95_{name}"] = per_seed, point, ci
            entry["mean_return"] = float(np.mean(entry["per_seed_return"]))
            entry["success_rate"] = float(np.mean([np.mean(e["episodes"]["success"]) for e in evals]))
            entries.append(entry)
        if first["kind"] == "train":
            curve = _curve(members)
            if curve is not None:
                curves.append({"env": env, "policy": label, "algo": first["algo"], "mode": first["mode"],
                               "train_world": first["world"], **curve})  # fmt: skip
    return entries, curves, incomplete


def _curve(members) -> dict | None:
    """IQM and CI across seeds of the periodic training-time evaluations (``evaluations.npz``)."""
    runs = []
    for _, folder, _ in members:
        f = folder / "evaluations.npz"
        if f.exists():
            with np.load(f) as data:
                runs.append((data["timesteps"], data["results"].mean(axis=1)))
    if not runs:
        return None
    n = min(len(t) for t, _ in runs)
    timesteps = runs[0][0][:n]
    scores = np.array([r[:n] for _, r in runs])  # (seeds, points)
    points = [iqm_ci(scores[:, i]) for i in range(n)]
    return {"timesteps": timesteps.astype(int).tolist(), "iqm_return": [p[0] for p in points],
            "ci95_return": [p[1] for p in points], "seeds": len(runs)}  # fmt: skip


def _fmt(point: float, ci: list[float], digits: int) -> str:
    return f"{point:.{digits}f} [{ci[0]:.{digits}f}, {ci[1]:.{digits}f}]"


def results_tables(entries: list[dict]) -> str:
    """Markdown tables, one per (env, evaluation world), from summary entries."""
    blocks = []
    keys = sorted({(e["env"], e["world"]) for e in entries})
    for env, world in keys:
        rows = [e for e in entries if e["env"] == env and e["world"] == world]
        attitude_only = mission_for(env) == "attitude"
        head = (
            "| policy | train world | seeds | IQM return [95% CI] | mean return | "
            + ("" if attitude_only else "IQM RMS pos. (m) [95% CI] | ")
            + "IQM RMS att. (rad) [95% CI] | success |"
        )
        sep = "|---" * (head.count("|") - 1) + "|"
        lines = [f"### {env}, evaluation world `{world}`", "", head, sep]
        for e in rows:
            seeds = len(e["train_seeds"]) if e["train_seeds"] else "-"
            pos = "" if attitude_only else f"{_fmt(e['iqm_rms_position_error'], e['ci95_rms_position_error'], 3)} | "
            lines.append(
                f"| {e['policy']} | {e['train_world'] or '-'} | {seeds} | {_fmt(e['iqm_return'], e['ci95_return'], 1)} "
                f"| {e['mean_return']:.1f} | {pos}{_fmt(e['iqm_rms_attitude_error'], e['ci95_rms_attitude_error'], 3)} "
                f"| {100 * e['success_rate']:.0f}% |"
            )
        blocks.append("\n".join(lines))
    return "\n\n".join(blocks) + "\n"


REFERENCE_LINES = ("geometric-tuned", "open-loop")
"""Controllers drawn as horizontal lines on the learning curves of the worlds they were evaluated in."""


def _plot_curves(curves: list[dict], out: Path, entries: list[dict] = ()) -> list[str]:
    """One learning-curve figure per env and training world (IQM across seeds, 95 % CI band; the curves
    are evaluated in the training world, so worlds do not share axes); names relative to ``out``. The step
    axis is logarithmic: PPO's million steps and SAC's and TD3's 80,000 side by side show the sample
    efficiency as well as the end point. Where ``entries`` hold a :data:`REFERENCE_LINES` controller
    evaluated in the figure's world, its mean return is a dashed line (on the evaluation seeds, not the
    curves' own seeds: a level to read the curves against)."""
    try:
        import matplotlib
    except ImportError:
        return []
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = []
    figures = sorted({(c["env"], c["train_world"]) for c in curves}, key=lambda k: (k[0], k[1] != "nominal", k[1]))
    for env, world in figures:
        fig, ax = plt.subplots(figsize=(6, 3.6))
        for c in (c for c in curves if (c["env"], c["train_world"]) == (env, world)):
            t = np.array(c["timesteps"])
            ci = np.array(c["ci95_return"])
            (line,) = ax.plot(t, c["iqm_return"], label=f"{c['policy']} ({c['seeds']} seeds)")
            ax.fill_between(t, ci[:, 0], ci[:, 1], color=line.get_color(), alpha=0.2)
        for i, name in enumerate(REFERENCE_LINES):
            for e in entries:
                if (e["env"], e["world"], e["policy"], e["algo"]) == (env, world, name, None):
                    ax.axhline(e["mean_return"], color="0.3", ls=("--", ":")[i], lw=1, label=f"{name} (evaluation)")
        ax.set_xscale("log")
        ax.set_xlabel("env steps")
        ax.set_ylabel("evaluation return (IQM)")
        ax.set_title(f"{env}, {world} world (training and evaluation): IQM across seeds, 95% CI", fontsize=8)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
        fig.tight_layout()
        suffix = "" if world == "nominal" else f"_{world}"
        name = f"figures/{env}{suffix}_learning_curves.png"
        save_figure_atomic(fig, out / name, dpi=110)
        plt.close(fig)
        names.append(name)
    return names


def aggregate(sweep: Sweep, out: Path, report: dict | None = None, force: bool = False) -> dict:
    """Write ``summary.json``, ``results.md`` and the learning curves of the sweep's done jobs into
    ``out``; returns the summary. Unless ``force``, nothing is rewritten when the summary already
    describes the same done jobs (their hashes), failures and spec."""
    out = Path(out)
    failed = (report or {}).get("failed", [])
    done_jobs = [j for j in sweep.jobs if job_status(out, j) == "done"]
    done = sorted((j.path, j.hash) for j in done_jobs)
    state = config_hash({"spec": sweep.spec_path, "done": done, "failed": failed, "reps": BOOTSTRAP_REPS})
    if not force and (out / "results.md").exists():
        try:
            previous = json.loads((out / "summary.json").read_text())
            if previous.get("state") == state:
                return previous
        except (OSError, ValueError):
            pass
    entries, curves, incomplete = _entries(sweep, out)
    aggregates = mission_aggregates(entries, BOOTSTRAP_REPS)
    figures = (_plot_curves(curves, out, entries) if curves else []) + (plot_aggregates(aggregates, out)
                                                              if aggregates["rows"] else [])  # fmt: skip
    job_times = [json.loads((out / j.path / MARKER).read_text())["wall_time_s"] for j in done_jobs]
    summary = {
        "state": state, "spec": sweep.spec_path, "description": sweep.description, "jobs": len(sweep.jobs),
        "done": len(done), "failed": failed, "job_times_s": job_times,
        "bootstrap": {"reps": BOOTSTRAP_REPS, "method": "percentile", "confidence": 0.95, "library": "rliable"},
        "incomplete": incomplete, "entries": entries, "aggregates": aggregates, "curves": curves, "figures": figures,
        "provenance": provenance(),
    }  # fmt: skip
    write_json_atomic(out / "summary.json", summary)
    wall = sum(job_times)
    evaluate = sweep.jobs[0].config["evaluate"]
    text = [
        f"# Sweep results{': ' + sweep.description if sweep.description else ''}", "",
        f"Generated by `auv-gym sweep {sweep.spec_path} --out {out}` on {summary['provenance']['created_utc']} "
        f"({summary['provenance']['machine']}): {summary['done']} of {len(sweep.jobs)} jobs done"
        f"{f', {len(failed)} failed' if failed else ''}; {wall / 3600:.2f} h of job time in all.", "",
        f"Every agent is evaluated on seeds {evaluate['seed']}-{evaluate['seed'] + evaluate['episodes'] - 1} "
        f"(deterministic policy). Agents: the IQM across training seeds of each agent's mean over those episodes, "
        f"with a 95% stratified-bootstrap CI over training seeds; controllers (one deterministic run): the mean over "
        f"episodes, with a bootstrap CI over episodes (rliable, {BOOTSTRAP_REPS} resamples, percentile). "
        f"Machine-readable: `summary.json`.", "",
        results_tables(entries) if entries else "No job finished yet.\n",
    ]  # fmt: skip
    if aggregates["rows"]:
        text += ["## Aggregates over missions", "", aggregates_tables(aggregates)]
        text += [f"![{f}]({f})" for f in figures if "aggregates_" in f] + [""]
    if curves:
        text += ["## Learning curves", "", "Periodic evaluation during training (the training world, seeds "
                 "SEED+10000...), IQM across training seeds with 95% CI.", ""]  # fmt: skip
        text += [f"![{f}]({f})" for f in figures if "_learning_curves" in f] + [""]
    if incomplete:
        text += ["## Groups still running (left out above)", ""]
        text += [f"- {g['policy']} on {g['env']}: {g['done']} of {g['of']} runs done" for g in incomplete] + [""]
    if failed:
        text += ["## Failed jobs", ""] + [f"- `{p}`: {e}" for p, e in failed] + [""]
    write_atomic(out / "results.md", "\n".join(text))
    return summary
