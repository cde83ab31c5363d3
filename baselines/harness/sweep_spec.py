"""A sweep spec and its completion markers (``auv-gym sweep``; the spec format is in docs/sweeps.md).

A sweep spec (YAML, keys :data:`SPEC_KEYS`) names a grid; :func:`load_sweep` validates all of it before
anything runs (:class:`SpecError`, one line naming the key) and expands it into :class:`Job` s. Each
point of the grid is a job: a training run (train, then evaluate the final model on the ``evaluate``
worlds), or the evaluation of a controller named in ``controllers``. Its folder under the output
directory is named from its configuration (``ALGO/MODE/ENV/WORLD/seedK``, ``controllers/NAME/ENV``).

A finished job's folder holds the completion marker :data:`MARKER`, written last, with the sha256 of the
job's canonical JSON configuration (:func:`config_hash`) and the shipped tuned gains it read
(:func:`job_inputs`). A folder whose marker matches its job is complete (:func:`job_status`), so a
re-run skips it, and re-tuning the gains reruns exactly the jobs that read them.
"""

from __future__ import annotations

import functools
import hashlib
import inspect
import itertools
import json
import os
from dataclasses import dataclass, field
from pathlib import Path

from auv_gym.disturbances import PRESETS
from auv_gym.envs.core import RESIDUAL_MODES
from auv_gym.envs.options import OPTION_NAMES, WORLD_OPTION_NAMES
from auv_gym.envs.registry import env_id_of
from auv_gym.validation import positive_int, positive_number

from ..policies.rl import ALGOS
from .specs import ALLOCATED_SUFFIX, BUILTIN, BUILTIN_TUNED_TABLE

MARKER = "complete.json"
"""The completion marker of a job folder: written last, atomically, with the configuration's hash."""

SPEC_KEYS = {
    "description": "free text, shown on the results page",
    "algos": "list of RL algorithms (ppo, sac, td3, sbx-sac, sbx-td3)",
    "envs": "list of env ids (or mission names)",
    "modes": "list of action modes: direct, residual, certified, thrusters, residual-thrusters (default [direct]; "
    "direct: the env's registered action mode, the wrench, or the BlueROV2 ids' thruster commands)",
    "worlds": "list of training worlds: disturbance presets (default [nominal])",
    "seeds": "list of training seeds, or N for 0..N-1 (default [0])",
    "timesteps": "int, or {algo: int or {env: int}} (default: the hyperparameters' n_timesteps)",
    "n_envs": "parallel envs per run (default: the hyperparameters' n_envs)",
    "hyperparams": "{algo or algo/mode: rl-zoo3 YAML file, or a mapping of overrides of the shipped entry}",
    "env_options": "{env: {option: value}}: extra env options (e.g. duration), for training and evaluation",
    "exclude": "list of {algo, env, mode, world, seed, controller: value or list}: grid points to drop (a rule "
    "matches the points that have all its keys: training runs, or controller evaluations)",
    "controllers": "list of controllers evaluated beside the agents (open-loop, pid, geometric, geometric-tuned, "
    "geometric-integral, nmpc; NAME+alloc: on thrusters through the allocator)",
    "evaluate": "{episodes (20), seed (1000), worlds ([nominal])}: evaluation of every agent",
    "resources": "{cpus (1)}: CPUs per run",
    "retries": "retries of a failing run (default 2)",
    "n_evals": "periodic evaluations during training, the learning curve's points (default 10)",
    "checkpoints": "keep the training checkpoints in the run folders (default false)",
    "tuned_gains": "a tuned-gains JSON (auv_gym/tuned_gains.json's layout, path relative to the spec) that the tuned "
    "controllers and the residual modes' base law read instead of the shipped table (default: the shipped one)",
    "_fail_once": "tests only: true or job-folder patterns: those jobs raise on their first attempt",
    "_crash_once": "tests only: true or patterns: those jobs kill their worker once (needs a shared file system)",
}
"""Every key a sweep spec may hold, with what it means."""

MODES = ("direct", "residual", "certified", "thrusters", "residual-thrusters")
"""A training run's action modes: ``direct`` leaves the env's registered action mode (the wrench; the BlueROV2
ids' thruster commands), the others set ``action_mode`` to their name."""
EVALUATE_KEYS = {"episodes": 20, "seed": 1000, "worlds": ["nominal"]}
RESOURCE_KEYS = {"cpus": 1}
GRID_KEYS = {"algo": "algos", "env": "envs", "mode": "modes", "world": "worlds", "seed": "seeds",
             "controller": "controllers"}  # fmt: skip
# Keys of an rl-zoo3 entry that are not constructor arguments of the SB3 class (training.py reads them).
_ZOO_KEYS = {"n_envs", "n_timesteps", "policy", "normalize", "noise_type", "noise_std", "policy_kwargs"}
# The env options a spec's env_options may set: all but those the grid's mode and world axes set.
_ENV_OPTION_KEYS = tuple(k for k in OPTION_NAMES if k not in ("action_mode", *WORLD_OPTION_NAMES))


class SpecError(ValueError):
    """A sweep spec that cannot run; the message is one line naming the key."""


def config_hash(config: dict) -> str:
    """sha256 of the canonical JSON of ``config`` (sorted keys, no spaces)."""
    return hashlib.sha256(json.dumps(config, sort_keys=True, separators=(",", ":")).encode()).hexdigest()


@dataclass(eq=False)
class Job:
    """One point of the grid: ``kind`` (``"train"`` or ``"controller"``), its folder ``path`` (relative
    to the output directory) and its ``config`` (everything of the spec that determines its result;
    hashed). What it reads besides, the tuned gains, is :func:`job_inputs`: the shipped table's, or
    ``tuned_gains``, the table its spec names (not hashed, as the shipped table is not: the gains it read
    are recorded, so other gains make the job stale)."""

    kind: str
    path: str
    config: dict
    tuned_gains: dict | None = None

    @property
    def hash(self) -> str:
        return config_hash(self.config)


@functools.cache
def _mission_of(env_id: str, vehicle: str | None = None):
    """The mission whose gains ``env_id``'s built-in controllers use (AUVTrack-v0: its first reference's), as
    ``vehicle`` (a job's ``vehicle`` env option; None: the env's own) flies it: its parameters tell
    :func:`auv_gym.control.tuned_entry` which vehicle's entries the controllers read."""
    from auv_gym.envs.registry import make_core

    return make_core(env_id, **({} if vehicle is None else {"vehicle": vehicle})).mission


def evaluation_seeds_of(evaluate: dict) -> list[int]:
    """The evaluation seeds of a job's ``evaluate`` block: ``seed .. seed + episodes - 1``."""
    return list(range(evaluate["seed"], evaluate["seed"] + evaluate["episodes"]))


def job_inputs(config: dict, tuned_gains: dict | None = None) -> dict:
    """The tuned gains a job's result depends on, as they are now (the shipped ``auv_gym/tuned_gains.json``,
    or the spec's ``tuned_gains`` table): a tuned controller's own entry for the env's mission (None: none
    ships), a residual agent's base law (the tuned geometric gains, or the thesis' where none ship, unless
    the spec's env options name the gains), else none. A job whose marker recorded other inputs is stale,
    so re-tuning the gains reruns exactly the jobs that use them (a spec's hash cannot see them)."""
    from auv_gym.control import using_tuned_table

    with using_tuned_table(tuned_gains):
        return _inputs(config)


def _inputs(config: dict) -> dict:
    from auv_gym.control import GeometricGains, tuned_entry

    mission = _mission_of(config["env"], (config.get("env_options") or {}).get("vehicle"))
    if config["kind"] == "controller":
        name = config["policy"].removesuffix(ALLOCATED_SUFFIX)
        if name == "nmpc-tuned":
            return {"nmpc_settings": _nmpc_entry(mission)}
        table = BUILTIN_TUNED_TABLE.get(name)
        if table is None:
            return {}
        entry = tuned_entry(table, mission)
        return {"tuned_gains": {table: entry["gains"] if entry else None}}
    if not _reads_package_base_law(config):
        return {}
    entry = tuned_entry("geometric", mission)  # the core's base law: the flying vehicle's own tuned gains
    return {"residual_gains": entry["gains"] if entry else GeometricGains.thesis(mission.gains).to_dict()}


def _nmpc_entry(mission):
    """The tuned NMPC settings of ``mission`` as ``nmpc-tuned`` reads them (None: none ship), read from
    baselines/policies/nmpc_tuned.json itself (no CasADi needed to see them)."""
    from auv_gym.control import vehicle_of

    from ..policies.nmpc import TUNED_SETTINGS_FILE

    table = json.loads(TUNED_SETTINGS_FILE.read_text()) if TUNED_SETTINGS_FILE.exists() else {}
    entry = table.get("nmpc", {}).get(mission.name)
    return None if entry is None or vehicle_of(mission) != "odin" else entry["settings"]


def _reads_package_base_law(config: dict) -> bool:
    """Whether a training job's agent adds to the package's geometric law (residual mode, gains not
    named by the spec): residual, certified and residual-thrusters modes."""
    return config["mode"] in RESIDUAL_MODES and config["env_options"].get("residual_gains") is None


def trained_inputs(folder: Path, config: dict) -> dict:
    """The inputs a finished training run read, from its own ``config.json``: training records a
    residual agent's base law there (``env_options.residual_gains``), exactly as the agent used it."""
    if not _reads_package_base_law(config):
        return {}
    return {"residual_gains": json.loads((folder / "config.json").read_text())["env_options"]["residual_gains"]}


def _tuned_gains_file(spec: dict, base_dir: Path, controllers: list[str], envs: list[str], modes: list[str],
                      env_options: dict) -> dict | None:  # fmt: skip
    """The spec's ``tuned_gains`` table (None: the shipped one), checked: a JSON mapping that holds an entry
    for every tuned controller on every env it flies, and the geometric law's where a residual mode adds to
    it (a spec that names its gains never falls back to other gains unseen)."""
    from auv_gym.control import TUNED_TABLES, tuned_entry, using_tuned_table

    if "tuned_gains" not in spec:
        return None
    name = spec["tuned_gains"]
    if not isinstance(name, str) or not name:
        raise SpecError(f"tuned_gains must be the path of a tuned-gains JSON file, got {name!r}")
    path = (base_dir / name) if not Path(name).is_absolute() else Path(name)
    try:
        table = json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        raise SpecError(f"tuned_gains: cannot read {path} as JSON ({exc})") from None
    if not isinstance(table, dict):
        raise SpecError(f"tuned_gains: {path} must hold a mapping (auv_gym/tuned_gains.json's layout)")
    needed = {BUILTIN_TUNED_TABLE[c.removesuffix(ALLOCATED_SUFFIX)] for c in controllers
              if c.removesuffix(ALLOCATED_SUFFIX) in BUILTIN_TUNED_TABLE}  # fmt: skip
    if set(modes) & set(RESIDUAL_MODES):
        needed.add("geometric")
    with using_tuned_table(table):
        for env, table_name in itertools.product(envs, sorted(needed)):
            mission = _mission_of(env, env_options.get(env, {}).get("vehicle"))
            if table_name in TUNED_TABLES and tuned_entry(table_name, mission) is None:
                raise SpecError(f"tuned_gains: {path} has no {table_name!r} entry for {env} (mission "
                                f"{mission.name!r}); every tuned law needs one")  # fmt: skip
    return table


def _recorded_inputs(out: Path, job: Job, record: dict) -> dict | None:
    """The inputs a finished job read: its marker's; for a marker from before markers recorded them, a
    training run's from its ``config.json`` and a controller's none if it reads no tuned gains, else
    None (unknown: it reruns, in seconds)."""
    if "inputs" in record:
        return record["inputs"]
    if job.kind == "train":
        return trained_inputs(out / job.path, job.config)
    return {} if not job_inputs(job.config, job.tuned_gains) else None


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
        if c.removesuffix(ALLOCATED_SUFFIX) not in BUILTIN:
            raise SpecError(f"controllers: unknown controller {c!r}; choose from {list(BUILTIN)}, each also as "
                            f"NAME{ALLOCATED_SUFFIX}")  # fmt: skip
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
    tuned_gains = _tuned_gains_file(spec, Path(base_dir), controllers, envs, modes, env_options)

    # Controllers first (seconds each; the aggregates normalise by them), then training world outermost:
    # a sweep cut short has whole worlds done, not a few seeds of each.
    jobs = []
    for name, env in itertools.product(controllers, envs):
        if _excluded(exclude, {"controller": name, "env": env}):
            continue
        config = {"kind": "controller", "policy": name, "env": env, "env_options": env_options.get(env, {}),
                  "evaluate": evaluation}  # fmt: skip
        jobs.append(Job("controller", f"controllers/{name}/{env}", config, tuned_gains))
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
        jobs.append(Job("train", f"{algo}/{mode}/{env}/{world}/seed{seed}", config, tuned_gains))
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
        return "done" if _recorded_inputs(out, job, record) == job_inputs(job.config, job.tuned_gains) else "stale"
    except (OSError, ValueError, AttributeError, KeyError):
        return "stale"
