"""Policy specifications: the names by which ``evaluate``, ``compare`` and sweeps refer to policies.

Policy specifications (``--policies`` of ``auv-gym compare``; ``LABEL=SPEC`` sets the label):

- ``open-loop``: feed-forward inverse dynamics; ``pid``: the tuned PID baseline;
- ``geometric``: the thesis' geometric law with the thesis' gains; ``geometric-tuned``: with the
  package's tuned gains (``auv_gym/tuned_gains.json``); ``geometric-integral``: the thesis' law plus
  integral action with anti-windup, with its tuned gains (``baselines/policies/geometric_integral.py``);
- ``nmpc``: nonlinear MPC on the nominal model with CasADi (real-time iteration, SQP with OSQP; IPOPT
  for cold starts; ``baselines/policies/nmpc.py``, docs/nmpc.md; the ``nmpc`` extra), the thesis missions only;
  ``nmpc-tuned``: with the settings tuned per mission (``baselines/policies/nmpc_tuned.json``);
  ``nmpc-thrusters``: the NMPC on thrusters, its thrusts the decision variables within their limits (the env
  in ``action_mode="thrusters"``; ``nmpc+alloc`` is the wrench NMPC through the allocator);
- ``NAME+alloc`` (``geometric+alloc``, ``pid+alloc`` ...): that controller on thrusters, the env in
  ``action_mode="thrusters"``, its wrench turned into thruster commands by the allocator
  (:class:`~baselines.policies.allocated.ThrusterAllocation`, pseudo-inverse with scaling); on an env
  registered in thruster mode (the BlueROV2 ids) a plain ``NAME`` does the same;
- ``ppo:PATH`` (or ``sac:``, ``td3:``, or a bare PATH): trained run folder(s) or model file(s), of
  ``auv-gym train`` or of ``python -m rl_zoo3.train`` (``logs/ppo/AUVHeave-v0_1``; see
  :mod:`baselines.policies.rl`); a glob (``runs/heave/ppo_s*``) pools the episodes of several training
  seeds, which must share their algorithm, env and env options. Runs trained in residual mode are
  evaluated in residual mode (their ``config.json``, or rl-zoo3's ``env_kwargs``, says so).

Labels: a trained policy is labelled ``ALGO:FOLDER`` (its run folder's name; a model file other than
the run's final one adds its name, ``ppo:s0/best_model``, a checkpoint ``ppo:s0/rl_model_40000_steps``),
a glob ``ALGO:PARENT/PATTERN`` (``ppo:heave/ppo_s*``), so two runs of one algorithm stay apart in a
table. A folder whose name says nothing of the agent (``seed0`` of the shipped layout, ``seed*``, or an
algorithm's name) is labelled by its record instead: ``ALGO[-MODE]/ENV[/TRAIN_WORLD]/SEED``
(``ppo-residual/AUVSurvey-v0/seed0``, ``sac/AUVHeave-v0/ocean-train/seed*``, the quickstart's
``ppo/AUVHeave-v0/seed0``). ``LABEL=SPEC`` names it (``fast=ppo:runs/a``).

Every specification of a command is resolved (:func:`resolve_specs`) before any episode runs, so a
typo in the last one fails at once.
"""

from __future__ import annotations

import glob
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from auv_gym.control import load_gains
from auv_gym.envs.registry import env_id_of, make_core

from ..io import provenance
from ..policies.allocated import ThrusterAllocation
from ..policies.geometric import GeometricController
from ..policies.geometric_integral import GeometricIntegralController
from ..policies.open_loop import OpenLoopController
from ..policies.pid import PIDController
from .evaluation import DEFAULT_EVAL_SEEDS, aggregate, metric_definitions, run_episodes

BUILTIN = ("open-loop", "pid", "geometric", "geometric-tuned", "geometric-integral", "nmpc", "nmpc-tuned")
"""The controllers named by a word; anything else is a trained run."""

CONTROLLER_OPTIONS = ("action_mode", "vehicle")
"""The env options a built-in controller is built with, from :func:`resolve`'s ``options``: its action
layout (wrench or thruster commands) and the vehicle whose model it uses."""

THRUSTER_NMPC = "nmpc-thrusters"
"""The NMPC whose decision variables are the thrusts (docs/nmpc.md), the env in ``action_mode="thrusters"``."""

ALLOCATED_SUFFIX = "+alloc"
"""``NAME+alloc``: the built-in controller NAME on thrusters, through the allocator."""

BUILTIN_TUNED_TABLE = {"geometric-tuned": "geometric", "pid": "pid", "geometric-integral": "geometric-integral"}
"""The table of ``auv_gym/tuned_gains.json`` each built-in controller (:func:`_builtin`) takes its
gains from (keyed as :func:`auv_gym.control.tuned_entry` says); the others read no tuned gains. Sweeps
record what a job read by it (tests/test_harness.py checks it against the controllers made)."""


_ALGO_PREFIX = re.compile(r"[A-Za-z][\w-]+")
"""What stands before ``:`` in ``ALGO:PATH`` (``a2c``, ``ppo_lstm``): a word, never a drive letter (``C:``)."""


@dataclass
class ResolvedSpec:
    """A policy specification resolved on one env: its label, its policies (one per model pooled) and
    the env options its models were trained with (action mode, residual gains)."""

    spec: str
    label: str
    policies: list
    options: dict = field(default_factory=dict)

    @property
    def trained(self) -> bool:
        """Whether it names trained agents (not a built-in controller)."""
        from ..policies.rl import TrainedPolicy

        return isinstance(self.policies[0], TrainedPolicy)


def resolve(spec: str, env: str, control_dt: float = 0.05, duration: float | None = None,
            options: dict | None = None) -> ResolvedSpec:  # fmt: skip
    """Resolve one specification on ``env`` (``control_dt``: the env's control interval, which the
    PID's integrals need; ``duration``: the env's ``duration`` option, which the NMPC's reference clock
    needs; ``options``: the env options, of which a built-in controller takes :data:`CONTROLLER_OPTIONS`).
    Raises ``ValueError`` naming the spec if it names no policy."""
    from ..policies.rl import ALGOS, TrainedPolicy

    if not isinstance(spec, str) or not spec.strip():
        raise ValueError(f"policy spec must be a non-empty string, got {spec!r}")
    label, body = _split_label(spec)
    env_id = env_id_of(env)
    built = {k: v for k, v in (options or {}).items() if k in CONTROLLER_OPTIONS}
    if body in BUILTIN:
        return ResolvedSpec(spec, label or body, [_builtin(body, env_id, control_dt, duration, built)])
    if body == THRUSTER_NMPC:
        thrusters = {"action_mode": "thrusters"}
        return ResolvedSpec(spec, label or body, [_thruster_nmpc(env_id, control_dt, duration, {**built, **thrusters})],
                            thrusters)  # fmt: skip
    if body.endswith(ALLOCATED_SUFFIX) and body[: -len(ALLOCATED_SUFFIX)] in BUILTIN:
        thrusters = {"action_mode": "thrusters"}
        controller = _builtin(body[: -len(ALLOCATED_SUFFIX)], env_id, control_dt, duration, {**built, **thrusters})
        return ResolvedSpec(spec, label or body, [controller], thrusters)
    prefix, sep, path = body.partition(":")
    if sep and prefix not in ALGOS and _ALGO_PREFIX.fullmatch(prefix) and not Path(body).exists():
        raise ValueError(f"policy {spec!r}: unsupported algorithm {prefix!r}; auv-gym trains and loads "
                         f"{', '.join(ALGOS)} (or name a built-in controller: {', '.join(BUILTIN)})")  # fmt: skip
    if not sep or prefix not in ALGOS:
        prefix, path = "", body
    pattern = glob.has_magic(path)
    paths = sorted(glob.glob(path)) if pattern else [path]
    if not paths or not Path(paths[0]).exists():
        where = f"no model matches {path!r}" if pattern else f"no model at {path!r}"
        raise ValueError(f"unknown policy {spec!r}: not one of {list(BUILTIN)} and {where}")
    try:
        policies = [TrainedPolicy(p, algo=prefix or None) for p in paths]
    except ValueError as exc:
        raise ValueError(f"policy {spec!r}: {exc}") from None
    first = policies[0]
    for p, where in zip(policies, paths, strict=True):
        if p.env != env_id:
            raise ValueError(f"policy {spec!r}: model {where} was trained on {p.env}, not {env_id}")
        if (p.algo, p.env_options) != (first.algo, first.env_options):
            raise ValueError(f"policy {spec!r}: pooled models differ ({paths[0]}: {first.algo} {first.env_options}, "
                             f"{where}: {p.algo} {p.env_options}); give them separately")  # fmt: skip
    return ResolvedSpec(spec, label or _default_label(first, path, pattern), policies, first.env_options)


def _builtin(name: str, env_id: str, control_dt: float, duration: float | None = None, options: dict | None = None):
    """The built-in controller ``name`` for ``env_id``, made by ``for_env`` on the env's own core (its
    mission, actuator limits and observation layout; AUVTrack-v0's adds a preview, and its mission is its
    first reference's), built with the env ``options`` (and the NMPC with ``duration``); on a core in
    thruster mode, through the allocator."""
    options = dict(options or {})
    if name in ("nmpc", "nmpc-tuned") and duration is not None:
        options["duration"] = duration
    core = make_core(env_id, control_dt=control_dt, **options)
    controller = wrench_builtin(name, core)
    return controller if core.thrusters is None else ThrusterAllocation(controller, core.vehicle.thrusters)


def _thruster_nmpc(env_id: str, control_dt: float, duration: float | None, options: dict):
    """The NMPC on the thrusters of ``env_id`` in thruster mode (``nmpc-thrusters``: its default settings)."""
    from ..policies.nmpc import NMPCController  # CasADi is an optional dependency

    if duration is not None:
        options = {**options, "duration": duration}
    return NMPCController.for_env(make_core(env_id, control_dt=control_dt, **options), thrusters=True)


def wrench_builtin(name: str, core):
    """The built-in wrench controller ``name`` for ``core``, its tuned gains the core's vehicle's
    (:func:`auv_gym.control.tuned_entry`: ODIN's as published, the BlueROV2's its own)."""
    if name in ("nmpc", "nmpc-tuned"):
        from ..policies.nmpc import NMPCController, tuned_settings  # CasADi is an optional dependency

        if name == "nmpc":
            return NMPCController.for_env(core)
        return NMPCController.for_env(core, settings=tuned_settings(core.mission, core.vehicle.name))
    if name == "open-loop":
        return OpenLoopController.for_env(core)
    if name == "pid":
        return PIDController.for_env(core)
    if name == "geometric":
        return GeometricController.for_env(core)
    if name == "geometric-tuned":
        return GeometricController.for_env(core, gains=load_gains(core.mission.gains, "tuned", core.vehicle.name))
    return GeometricIntegralController.for_env(core, gains=GeometricIntegralController.tuned_gains(core.mission))


def _split_label(spec: str) -> tuple[str, str]:
    """(label, body) of ``LABEL=SPEC``; ("", spec) when the text before the first ``=`` is no label (it
    holds a ``/`` or ``:``: the ``=`` belongs to a path, ``ppo:runs/lr=3e-4``)."""
    label, sep, body = spec.partition("=")
    if not sep or "/" in label or ":" in label or "\\" in label:
        return "", spec
    if not label.strip() or not body.strip():
        raise ValueError(f"policy spec {spec!r}: LABEL=SPEC needs both a label and a spec")
    return label.strip(), body.strip()


_GENERIC_RUN_NAME = re.compile(r"seed[\d*?\[\]!-]*|ppo|sac|td3")
"""Run folder names that say nothing of the agent: the shipped and swept layout's ``seed<k>`` (and globs of
it), and a folder named after its algorithm (the quickstart's ``ppo``)."""


def _agent_label(policy, name: str) -> str:
    """``ALGO[-MODE]/ENV[/WORLD]/SEED``, from the run's record: what tells a run folder with a generic
    ``name`` apart (``ppo-residual/AUVSurvey-v0/seed0``, ``ppo/AUVHeave-v0/seed0`` for the quickstart's
    ``ppo``); ``name`` itself where it is a seed or a glob of seeds."""
    options = policy.env_options
    mode = options.get("action_mode", "direct")
    mode = "" if mode == "direct" else f"-{mode}"
    world = options.get("disturbances")
    world = f"/{world}" if isinstance(world, str) and world not in ("none", "nominal") else ""
    seed = name if name.startswith("seed") else f"seed{policy.config.get('seed')}"
    return f"{policy.algo}{mode}/{policy.env}{world}/{seed}"


def _default_label(policy, path: str, pattern: bool) -> str:
    """``ALGO:FOLDER`` of a run (``ALGO:FOLDER/MODEL`` for a model file other than its final one), or
    ``ALGO:PARENT/PATTERN`` of a glob (the pattern, not its first match, names the pool); a run folder or
    pattern with a generic name (``seed0``, ``seed*``, ``ppo``) is named by what its record says instead
    (:func:`_agent_label`)."""
    p = Path(path.rstrip("/\\"))
    if pattern:
        if _GENERIC_RUN_NAME.fullmatch(p.name):
            return _agent_label(policy, p.name)
        return f"{policy.algo}:{p.parent.name}/{p.name}" if p.parent.name else f"{policy.algo}:{p.name}"
    if p.is_file():
        final = p.name in ("model.zip", f"{policy.env}.zip")  # auv-gym's final model, rl-zoo3's
        from ..policies.rl import checkpoint_run

        run = checkpoint_run(p) or p.parent  # a checkpoint is named by its run
        name = _agent_label(policy, run.name) if _GENERIC_RUN_NAME.fullmatch(run.name) else f"{policy.algo}:{run.name}"
        return name if final else f"{name}/{p.stem}"
    return _agent_label(policy, p.name) if _GENERIC_RUN_NAME.fullmatch(p.name) else f"{policy.algo}:{p.name}"


def resolve_specs(specs, env: str, extra_options: dict | None = None) -> list[ResolvedSpec]:
    """Resolve every specification (all checked before anything is evaluated); labels must be unique."""
    control_dt = (extra_options or {}).get("control_dt", 0.05)
    duration = (extra_options or {}).get("duration")
    return _unique_labels([resolve(s, env, control_dt, duration, extra_options) for s in specs], env)


def resolve_on_envs(templates, envs) -> dict[str, list[ResolvedSpec]]:
    """Every template resolved on every env, all before anything runs: ``{env: [ResolvedSpec, ...]}``.
    ``{env}`` in a template stands for the env id (``ppo=ppo:agents/ppo/direct/{env}/seed*``: each
    mission's own agents, pooled); such a template whose path matches no model on some env is left out
    there (residual agents have no attitude-mission folder). One that matches on no env, any other
    error, and a label repeated on an env raise ``ValueError``."""
    resolved = {env: [] for env in envs}
    for template in templates:
        missing = []
        for env in envs:
            try:
                resolved[env].append(resolve(template.replace("{env}", env), env))
            except ValueError as exc:
                if "{env}" not in template or "no model" not in str(exc):
                    raise
                missing.append(str(exc))
        if len(missing) == len(envs):
            raise ValueError(f"policy {template!r} matches no agents on any env: {missing[0]}")
    return {env: _unique_labels(specs, env) for env, specs in resolved.items()}


def _unique_labels(resolved: list[ResolvedSpec], env: str) -> list[ResolvedSpec]:
    """``resolved``, if no two of its specifications share a label (``ValueError`` otherwise)."""
    labels = [r.label for r in resolved]
    duplicates = sorted({x for x in labels if labels.count(x) > 1})
    if duplicates:
        raise ValueError(f"policy labels must be unique, {duplicates} repeat on {env}; name them with LABEL=SPEC")
    return resolved


def evaluate_spec(spec, env: str, seeds=DEFAULT_EVAL_SEEDS, record=False, extra_options=None, split=None) -> dict:
    """Evaluate a specification (a string or a :class:`ResolvedSpec`) on the seeds: pooled per-episode
    metrics and their aggregates. ``split`` (AUVTrack-v0): ``"train"`` or ``"test"``, as
    :func:`~baselines.harness.evaluation.run_episodes` takes it (on ``"test"`` the seeds are test episodes)."""
    if isinstance(spec, str):
        extra = extra_options or {}
        spec = resolve(spec, env, extra.get("control_dt", 0.05), extra.get("duration"), extra)
    # Evaluation conditions (the disturbances and their severity) override those a model was trained under.
    options = {k: v for k, v in spec.options.items() if k not in ("disturbances", "severity")}
    runs = [run_episodes(p, env_id_of(env), seeds, {**options, **(extra_options or {})}, record=record, split=split)
            for p in spec.policies]  # fmt: skip
    pooled = {k: np.concatenate([r[k] for r in runs]) for k in runs[0] if k != "series"}
    out = {"label": spec.label, "spec": spec.spec, "models": len(spec.policies), "episodes": pooled,
           "summary": aggregate(pooled)}  # fmt: skip
    if "nmpc_fallbacks" in pooled:  # the NMPC's fallback steps, as a fraction of its control steps
        out["summary"]["nmpc_fallback_fraction"] = float(pooled["nmpc_fallbacks"].sum() / pooled["steps"].sum())
    if record:
        out["series"] = {k: np.concatenate([r["series"][k] for r in runs], axis=1) for k in runs[0]["series"]}
    return out


def evaluation_record(result: dict, env: str, spec: str, seeds, split=None) -> dict:
    """The JSON record of an :func:`evaluate_spec` ``result`` of ``spec`` on ``env`` and ``seeds``
    (``auv-gym evaluate --json``): the per-episode metrics, their summary and definitions, the provenance."""
    seeds = list(seeds)
    return {"env": env, "split": split, "policy": spec, "label": result["label"], "seeds": seeds,
            "metrics": metric_definitions(), "summary": result["summary"],
            "episodes": {k: v.tolist() for k, v in result["episodes"].items()},
            "provenance": provenance(seeds)}  # fmt: skip
