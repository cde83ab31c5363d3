"""Hyperparameter search for the RL agents on Ray Tune (``auv-gym tune-rl``): Optuna's TPE sampler
proposes configurations, ASHA stops the poor ones early, and the best is written in rl-zoo3's YAML
format, keyed by env id, ready for ``auv-gym train --hyperparams`` and a sweep's ``hyperparams``.

Seeds (the partition of docs/sweeps.md): a trial trains with the training seed ``train_seed`` (the SB3
VecEnv's envs get ``train_seed .. train_seed + n_envs - 1``) and is scored on the validation seeds
:data:`VALIDATION_SEEDS` (500-509), disjoint from the evaluation seeds 1000-1019 that results publish
and from the CEM's training seeds 0-7. The score is the mean return over the validation episodes of
the deterministic policy, in the training world; it is reported ``reports`` times during training
(an SB3 callback calls ``ray.tune.report``), which is what ASHA compares. ASHA's first cut comes only
after every configuration the space holds has made its first gradient step (:func:`first_update`).

With ``seeds_per_trial`` = k > 1 (the second edition's equal budget, docs/tuning.md), a trial trains k
runs one after the other, with training seeds ``train_seed + 100 j`` (j < k; 100 apart, so that their
envs' seeds never overlap), scores each at its end, and reports the mean over its runs so far after
each; no trial is stopped early, so the search costs exactly trials x k training runs, as the
controllers' (:mod:`baselines.harness.tuning`). Optuna's TPE starts from random samples for its first
:func:`startup_trials` trials, fewer than the trials, so the search is guided from then on.
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
import time
from pathlib import Path

import numpy as np

from auv_gym.disturbances import PRESETS
from auv_gym.envs.registry import env_id_of
from auv_gym.validation import positive_int, positive_number

from ..io import write_atomic, write_json_atomic
from ..policies.rl import ALGOS, base_algo, parse_literal
from .evaluation import run_episodes
from .sweep_spec import MODES
from .worlds import NOMINAL_NAMES, disturbance_options

VALIDATION_SEEDS = tuple(range(500, 510))
"""The seeds trials are scored on (10): disjoint from training (0-7, 10000+) and evaluation (1000-1019)."""

NET_ARCH = {
    "ppo": {"small": {"pi": [64, 64], "vf": [64, 64]}, "medium": {"pi": [128, 128], "vf": [128, 128]},
            "large": {"pi": [256, 256], "vf": [256, 256]}},
    "sac": {"small": [64, 64], "medium": [128, 128], "large": [256, 256]},
}  # fmt: skip
NET_ARCH["td3"] = NET_ARCH["sac"]
"""The network sizes the search chooses from, per algorithm (PPO: separate policy and value nets)."""


def search_space(algo: str) -> dict:
    """The Ray Tune search space of ``algo``: SB3 constructor arguments, plus ``net_arch`` (PPO: a size
    name of :data:`NET_ARCH`) and ``log_std_init`` (PPO), which go into ``policy_kwargs``."""
    from ray import tune

    if algo not in ALGOS:
        raise ValueError(f"unknown algorithm {algo!r}; choose one of {list(ALGOS)}")
    # The compute per env step is part of the benchmark's budget (each run <= 10 minutes on one core), not
    # searched: PPO picks between the small and medium nets; SAC and TD3 keep their files' network size and
    # update-to-data ratio (n_envs, train_freq, gradient_steps; docs/results.md states them).
    common = {"gamma": tune.choice([0.98, 0.99, 0.995, 0.999])}
    algo = base_algo(algo)  # SBX's SAC and TD3 (sbx-sac, sbx-td3) search SB3's spaces
    if algo == "ppo":
        return {
            **common,
            "net_arch": tune.choice(["small", "medium"]),
            "learning_rate": tune.loguniform(1e-5, 1e-3),
            "n_steps": tune.choice([64, 128, 256, 512]),
            "batch_size": tune.choice([128, 256, 512]),
            "gae_lambda": tune.choice([0.9, 0.95, 0.98]),
            "n_epochs": tune.choice([5, 10, 20]),
            "clip_range": tune.choice([0.1, 0.2, 0.3]),
            "ent_coef": tune.loguniform(1e-8, 1e-2),
            "log_std_init": tune.uniform(-3.0, 0.0),
        }
    off_policy = {
        **common,
        "learning_rate": tune.loguniform(1e-4, 3e-3),
        "batch_size": tune.choice([128, 256, 512]),
        "tau": tune.choice([0.005, 0.01, 0.02]),
        "learning_starts": tune.choice([1000, 5000, 10000]),
    }
    if algo == "sac":
        # the entropy coefficient's start: rewards lie in [0, 1] per step, so SB3's default start of 1 lets
        # the entropy bonus outweigh the task for most of a short run (measured: returns fall as it learns)
        # No log_std_init: without gSDE SAC never reads it (its log std is an output of the actor's network;
        # SB3 and SBX alike), so the first edition's search over it was a dimension without effect.
        ent = tune.choice(["auto_0.001", "auto_0.01", "auto_0.1"])
        return {**off_policy, "ent_coef": ent}
    return {**off_policy, "noise_std": tune.uniform(0.05, 0.5)}


SEED_STRIDE = 100
"""The training seeds of one trial's runs are ``train_seed + SEED_STRIDE * j``."""


def startup_trials(trials: int) -> int:
    """TPE's random start-up trials: a quarter of the trials, at least 1, at most Optuna's default of 10
    (with fewer trials than its default every sample of a search would be random)."""
    return max(1, min(10, trials // 4))


def first_update(algo: str, n_envs: int) -> int:
    """The env steps after which every configuration of ``algo``'s search space has made its first
    gradient step: PPO after its longest rollout (n_steps x n_envs), SAC and TD3 after their latest
    ``learning_starts`` plus one ``train_freq`` of the vectorised env."""
    space = search_space(algo)
    if base_algo(algo) == "ppo":
        return max(space["n_steps"].categories) * n_envs
    return max(space["learning_starts"].categories) + n_envs


def grace_reports(algo: str, n_envs: int, timesteps: int, reports: int) -> int:
    """ASHA's grace period in reports: the first report taken after :func:`first_update` (and at least a
    quarter of the reports, as before), at most ``reports`` (then ASHA cannot stop a trial at all)."""
    every = timesteps // reports
    after_update = -(-(first_update(algo, n_envs) + 1) // every)  # ceil
    return min(reports, max(1, reports // 4, after_update))


def trial_scheduler(algo: str, n_envs: int, timesteps: int, reports: int, seeds_per_trial: int):
    """Ray Tune's scheduler of a search: ASHA (reduction factor 3, no cut before
    :func:`grace_reports`) for one seed per trial; FIFO, which stops no trial, for several."""
    from ray.tune.schedulers import ASHAScheduler, FIFOScheduler

    if seeds_per_trial > 1:
        return FIFOScheduler()
    grace = grace_reports(algo, n_envs, timesteps, reports)
    return ASHAScheduler(metric="val_return", mode="max", time_attr="training_iteration", max_t=reports,
                         grace_period=grace, reduction_factor=3)  # fmt: skip


def _native(value):
    """A sampled value as a plain Python scalar (YAML and JSON safe)."""
    return value.item() if isinstance(value, np.generic) else value


def to_entry(algo: str, base: dict, sample: dict) -> dict:
    """The rl-zoo3 entry of a sampled configuration: ``base`` (the starting entry) with the sample's
    keys replaced; ``net_arch`` and ``log_std_init`` go into the ``policy_kwargs`` string."""
    entry = dict(base)
    sample = {k: _native(v) for k, v in sample.items()}
    kwargs = base.get("policy_kwargs") or {}
    if isinstance(kwargs, str):
        kwargs = parse_literal(kwargs, "policy_kwargs")  # a literal, never code, as training.py reads it
    kwargs = dict(kwargs)
    if "net_arch" in sample:
        kwargs["net_arch"] = NET_ARCH[algo][sample.pop("net_arch")]
    if "log_std_init" in sample:
        kwargs["log_std_init"] = float(sample.pop("log_std_init"))
    entry.update(sample)
    if kwargs:
        entry["policy_kwargs"] = _python(kwargs)
    return entry


def _python(value) -> str:
    """``value`` as Python source, dicts written ``dict(k=v)`` as in rl-zoo3's ``policy_kwargs``."""
    if isinstance(value, dict):
        return "dict(" + ", ".join(f"{k}={_python(v)}" for k, v in value.items()) + ")"
    if isinstance(value, type):  # an activation class parse_literal read from nn.X
        return f"nn.{value.__name__}"
    return repr(value)


def _validation_callback(env_id: str, seeds, env_options: dict, every: int, reports: int, report):
    """An SB3 callback that scores the current policy on ``seeds`` every ``every`` env steps and
    passes ``{"val_return", "val_rms_position_error", "timesteps"}`` to ``report``, ``reports`` times."""
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.vec_env import VecNormalize

    class LivePolicy:
        """The model being trained, on raw observations (normalised as in training)."""

        def __init__(self, model, venv):
            self.model, self.norm = model, venv if isinstance(venv, VecNormalize) else None

        def predict(self, observation, state=None, episode_start=None, deterministic=True):
            obs = self.norm.normalize_obs(observation) if self.norm is not None else observation
            return self.model.predict(np.asarray(obs, dtype=np.float32), state, episode_start, deterministic)

    class ValidationReport(BaseCallback):
        def __init__(self):
            super().__init__()
            self.done = 0

        def _score(self) -> None:
            r = run_episodes(LivePolicy(self.model, self.training_env), env_id, seeds, env_options)
            self.done += 1
            report({"val_return": float(r["return"].mean()),
                    "val_rms_position_error": float(r["rms_position_error"].mean()),
                    "timesteps": int(self.num_timesteps)})  # fmt: skip

        def _on_step(self) -> bool:
            if self.done < reports and self.num_timesteps >= (self.done + 1) * every:
                self._score()
            return True

        def _on_training_end(self) -> None:
            while self.done < reports:  # training may stop a little short of the last multiple of ``every``
                self._score()

    return ValidationReport()


def trial(config: dict, *, algo: str, env_id: str, timesteps: int, n_envs: int, env_options: dict, base: dict,
          train_seed: int, val_seeds, reports: int, cpus: float, seeds_per_trial: int = 1) -> None:  # fmt: skip
    """One Ray Tune trial: train ``algo`` with the sampled ``config`` and report validation returns (with
    ``seeds_per_trial`` > 1: one report per run, the mean of its runs' final scores so far)."""
    import yaml
    from ray import tune

    from .ray_runtime import limit_threads
    from .training import train

    limit_threads(cpus)
    with tempfile.TemporaryDirectory(prefix="auv-gym-trial-") as tmp:
        hp_file = Path(tmp) / "hyperparams.yml"
        hp_file.write_text(yaml.safe_dump({env_id: to_entry(algo, base, config)}, sort_keys=False))
        if seeds_per_trial > 1:
            _seeded_runs(algo, env_id, timesteps, n_envs, env_options, hp_file, train_seed, val_seeds,
                         seeds_per_trial, Path(tmp), tune.report)  # fmt: skip
            return
        callback = _validation_callback(env_id, list(val_seeds), env_options, timesteps // reports, reports,
                                        tune.report)  # fmt: skip
        train(algo, env_id, timesteps, train_seed, n_envs, Path(tmp) / "run", env_options, str(hp_file),
              progress_bar=False, eval_episodes=1, n_evals=1, callbacks=[callback])  # fmt: skip


def _seeded_runs(algo, env_id, timesteps, n_envs, env_options, hp_file, train_seed, val_seeds, runs, tmp, report):
    """Train ``runs`` runs of one configuration in turn, each scored on ``val_seeds`` at its end; after each,
    ``report`` the mean over the runs so far (and the env steps of all of them)."""
    from .training import train

    scores, errors, steps = [], [], 0
    for j in range(runs):
        last = {}
        callback = _validation_callback(env_id, list(val_seeds), env_options, timesteps, 1, last.update)
        train(algo, env_id, timesteps, train_seed + SEED_STRIDE * j, n_envs, tmp / f"run{j}", env_options,
              str(hp_file), progress_bar=False, eval_episodes=1, n_evals=1, callbacks=[callback])  # fmt: skip
        scores.append(last["val_return"])
        errors.append(last["val_rms_position_error"])
        steps += last["timesteps"]
        report({"val_return": float(np.mean(scores)), "val_rms_position_error": float(np.mean(errors)),
                "timesteps": steps, "seed_returns": list(scores)})  # fmt: skip


def file_stem(algo: str, action_mode: str) -> str:
    """The stem of the rl-zoo3 file a search of ``algo`` in ``action_mode`` writes by default:
    ``ppo``, ``ppo-residual``..."""
    return algo if action_mode == "direct" else f"{algo}-{action_mode}"


def trials_record(out: os.PathLike, env_id: str) -> Path:
    """Where a search that writes the rl-zoo3 file ``out`` records its trials and budget on ``env_id``."""
    out = Path(out)
    return out.with_name(f"{out.stem}_{env_id}_trials.json")


def partial_record(out: os.PathLike, env_id: str) -> Path:
    """Where a running search keeps its finished trials (``..._trials.partial.json``, removed when it
    completes): a rerun of the same search resumes from them."""
    return trials_record(out, env_id).with_suffix(".partial.json")


def resumed_trials(partial: Path, search: dict) -> tuple[list, float]:
    """The finished trials and the wall time spent so far of an interrupted run of ``search`` (its
    settings, as :func:`tune_rl` records them), or ``([], 0.0)`` where none was interrupted. A partial
    record of other settings is refused: it belongs to another search."""
    if not partial.exists():
        return [], 0.0
    record = json.loads(partial.read_text())
    if record["search"] != search:
        changed = sorted(k for k in search if record["search"].get(k) != search[k])
        raise ValueError(f"{partial}: an interrupted search with other settings ({', '.join(changed)}); rerun it "
                         f"with those settings to resume it, or delete the file to start this one")  # fmt: skip
    return record["trials"], float(record["wall_time_s"])


def tune_rl(algo: str, env: str, trials: int, *, address=None, timesteps: int = 50_000, out=None,
            action_mode: str = "direct", disturbances: str | None = None, duration: float | None = None,
            hyperparams=None, train_seed: int = 0,
            val_seeds=VALIDATION_SEEDS, reports: int = 5, max_concurrent: int | None = None, cpus: float = 1.0,
            num_cpus: int | None = None, seed: int = 0, seeds_per_trial: int = 1, echo=print) -> dict:  # fmt: skip
    """Search ``algo``'s hyperparameters on ``env`` with ``trials`` trials of ``timesteps`` env steps.

    Args:
        algo (str): the algorithm (:data:`~baselines.policies.rl.ALGOS`).
        env (str): the env id.
        trials: configurations sampled (Optuna TPE, seeded by ``seed``).
        address (str | None): None (a local Ray of ``num_cpus`` CPUs), ``"auto"`` or ``"ray://HOST:10001"``.
        timesteps: env steps of a trial that ASHA never stops.
        out (str | os.PathLike | None): the rl-zoo3 YAML to write (default
            ``runs/tune-rl/ALGO[-residual].yml``); an existing file keeps its other envs' entries. Beside
            it, ``STEM_ENV_trials.json``: every trial and the budget.
        action_mode (str): the training mode (validation runs in the same mode).
        disturbances (str | None): the training world (validation runs in the same world).
        duration (float | None): the episode length in seconds (an env option; default: the env's), for
            training and validation alike: tune on the episode the benchmark trains on (the attitude
            mission's 60 s in ``sweeps/benchmark.yml``).
        hyperparams (str | os.PathLike | None): the rl-zoo3 file whose entry the search starts from
            (default: the shipped one).
        train_seed (int): the seed trials train with.
        val_seeds (Sequence[int]): the seeds trials are scored on.
        reports: validation scores per trial (ASHA's time unit); with ``seeds_per_trial`` > 1 one per run.
        max_concurrent (int | None): trials at a time (default: as CPUs allow).
        cpus (float): CPUs per trial.
        seeds_per_trial (int): training runs per configuration (seeds ``train_seed + 100 j``), its score
            the mean of theirs; above 1 no trial is stopped early (every trial costs the same).

    Returns:
        ``{"best": entry, "best_val_return", "trials": [...], "budget": {...}, "out": path}``.
    """
    import yaml

    from .ray_runtime import check_address, init_ray
    from .training import load_hyperparams
    from .tuning import episode_steps

    if algo not in ALGOS:
        raise ValueError(f"--algo: unknown algorithm {algo!r}; choose one of {list(ALGOS)}")
    env_id = env_id_of(env)
    trials = positive_int(trials, "--trials")
    timesteps = positive_int(timesteps, "--timesteps")
    reports = positive_int(reports, "--reports")
    cpus = positive_number(cpus, "--cpus")
    seeds_per_trial = positive_int(seeds_per_trial, "--seeds-per-trial")
    if seeds_per_trial > 1:
        reports = seeds_per_trial
    if max_concurrent is not None:
        max_concurrent = positive_int(max_concurrent, "--max-concurrent")
    if action_mode not in MODES:
        raise ValueError(f"--action-mode must be one of {list(MODES)}, got {action_mode!r}")
    if disturbances is not None and disturbances not in (*PRESETS, *NOMINAL_NAMES):
        raise ValueError(f"--disturbances: unknown world {disturbances!r}; choose from {sorted(PRESETS)}")
    overlap = sorted(set(val_seeds) & set(range(1000, 1020)))
    if overlap:
        raise ValueError(f"validation seeds must be disjoint from the evaluation seeds 1000-1019, got {overlap}")
    base = load_hyperparams(algo, env_id, hyperparams)
    n_envs = int(base.get("n_envs", 8))
    if timesteps < reports * n_envs:
        raise ValueError(f"--timesteps must be >= reports x n_envs = {reports * n_envs}, got {timesteps}")
    out = Path(out or f"runs/tune-rl/{file_stem(algo, action_mode)}.yml")
    env_options = {} if action_mode == "direct" else {"action_mode": action_mode}
    env_options.update(disturbance_options(disturbances))
    if duration is not None:
        env_options["duration"] = positive_number(duration, "--duration", "s")
    try:
        episode = episode_steps(env_id, env_options)  # an env the trials cannot make fails here, before Ray
    except ValueError as exc:
        raise ValueError(f"--duration: {exc}") from None
    if address is None and num_cpus is not None:
        num_cpus = positive_int(num_cpus, "--num-cpus")
    check_address(address)

    # Resumable: each finished trial is kept in the partial record as it ends; a rerun of the same search
    # tells the sampler those trials' results (no retraining) and runs the rest.
    search = json.loads(json.dumps({
        "algo": algo, "env": env_id, "env_options": env_options, "base": base, "trials": trials,
        "timesteps": timesteps, "reports": reports, "seeds_per_trial": seeds_per_trial, "train_seed": train_seed,
        "validation_seeds": list(val_seeds), "sampler_seed": seed,
    }))  # fmt: skip
    partial = partial_record(out, env_id)
    results, spent = resumed_trials(partial, search)
    if results:
        echo(f"resuming from {partial}: {len(results)} of {trials} trials done")
    start = time.time()

    def keep(row: dict) -> None:
        results.append(row)
        write_json_atomic(partial, {"search": search, "wall_time_s": spent + time.time() - start, "trials": results})

    if len(results) < trials:
        started = init_ray(address, num_cpus)
        storage = tempfile.mkdtemp(prefix="auv-gym-tune-", dir="/tmp")
        try:
            _search(algo, env_id, trials, timesteps, n_envs, env_options, base, train_seed, val_seeds, reports,
                    max_concurrent, cpus, seed, storage, seeds_per_trial,
                    done=list(results), on_trial_end=keep)  # fmt: skip
        finally:
            shutil.rmtree(storage, ignore_errors=True)
            if started:
                import ray

                ray.shutdown()
    if len(results) < trials:  # Ray Tune stops on Ctrl-C and returns what finished
        raise KeyboardInterrupt(f"{len(results)} of {trials} trials finished, kept in {partial}")

    finished = [t for t in results if t["error"] is None and t["val_return"] is not None]
    if not finished:
        errors = {t["error"] for t in results if t["error"]}
        raise RuntimeError(f"every trial failed; first error: {sorted(errors)[0] if errors else 'no score reported'}")
    wall = spent + time.time() - start
    complete = [t for t in finished if t["reports"] == reports] or finished  # ASHA-stopped ones scored less far
    best = max(complete, key=lambda t: t["val_return"])
    entry = to_entry(algo, base, best["config"])
    env_steps = int(sum(t["timesteps"] or 0 for t in results))
    budget = {
        "trials": trials,
        "seeds_per_trial": seeds_per_trial,
        "training_runs": int(sum(t["reports"] for t in results)) if seeds_per_trial > 1 else trials,
        "env_steps": env_steps,
        "train_episodes_approx": env_steps // episode,
        "validation_episodes": int(sum(t["reports"] for t in results)) * len(val_seeds),
        "timesteps_per_run": timesteps,
        "reports_per_trial": reports,
        "episode_steps": episode,
        "tpe_startup_trials": startup_trials(trials),
        "wall_time_s": wall,
        "asha_grace_reports": None if seeds_per_trial > 1 else grace_reports(algo, n_envs, timesteps, reports),
    }

    table = {}
    if out.exists():
        table = yaml.safe_load(out.read_text()) or {}
        if not isinstance(table, dict):
            raise ValueError(f"--out {out}: not an rl-zoo3 hyperparameter file (a mapping of env ids)")
    table[env_id] = entry
    header = (
        f"# {algo} hyperparameters tuned by auv-gym tune-rl (Optuna TPE sampler + ASHA on Ray Tune), rl-zoo3 format.\n"
        f"# Each entry: the best of its search, scored on validation seeds {min(val_seeds)}-{max(val_seeds)}; every\n"
        f"# trial and the budget in {out.stem}_ENV_trials.json.\n"
    )
    write_atomic(out, header + yaml.safe_dump(table, sort_keys=False, width=1000))
    record = {"algo": algo, "env": env_id, "env_options": env_options, "train_seed": train_seed,
              "validation_seeds": list(val_seeds), "sampler_seed": seed, "best": entry,
              "best_val_return": best["val_return"], "budget": budget, "trials": results}  # fmt: skip
    write_json_atomic(trials_record(out, env_id), record)
    partial.unlink(missing_ok=True)
    echo(f"best of {trials} trials: validation return {best['val_return']:.1f} ({best['reports']} reports); "
         f"{env_steps} env steps in all; wrote {out}")  # fmt: skip
    return {"best": entry, "best_val_return": best["val_return"], "trials": results, "budget": budget, "out": str(out)}


def _search(algo, env_id, trials, timesteps, n_envs, env_options, base, train_seed, val_seeds, reports,
            max_concurrent, cpus, seed, storage, seeds_per_trial=1, *, done=(), on_trial_end) -> None:  # fmt: skip
    """Run the Tuner for the ``trials - len(done)`` trials not ``done`` (:func:`_trial_row`'s rows of an
    interrupted run, told to the sampler as evaluated); ``on_trial_end(row)`` is called in the driver
    as each trial finishes or fails."""
    import optuna
    from ray import tune
    from ray.tune.search.optuna import OptunaSearch

    sampler = optuna.samplers.TPESampler(seed=seed, n_startup_trials=startup_trials(trials))
    scored = [t for t in done if t["error"] is None and t["val_return"] is not None]
    searcher = OptunaSearch(metric="val_return", mode="max", sampler=sampler,
                            points_to_evaluate=[t["config"] for t in scored] or None,
                            evaluated_rewards=[t["val_return"] for t in scored] or None)  # fmt: skip
    scheduler = trial_scheduler(algo, n_envs, timesteps, reports, seeds_per_trial)
    fixed = {
        "algo": algo,
        "env_id": env_id,
        "timesteps": timesteps,
        "n_envs": n_envs,
        "env_options": env_options,
        "base": base,
        "train_seed": train_seed,
        "val_seeds": tuple(val_seeds),
        "reports": reports,
        "cpus": cpus,
        "seeds_per_trial": seeds_per_trial,
    }
    trainable = tune.with_resources(tune.with_parameters(trial, **fixed), {"cpu": cpus})

    class KeepEachTrial(tune.Callback):
        def on_trial_complete(self, iteration, trials, trial, **info):
            on_trial_end(_trial_row(trial.config, trial.last_result, None))

        def on_trial_error(self, iteration, trials, trial, **info):
            on_trial_end(_trial_row(trial.config, trial.last_result, trial.get_error()))

    tuner = tune.Tuner(
        trainable,
        param_space=search_space(algo),
        tune_config=tune.TuneConfig(
            search_alg=searcher,
            scheduler=scheduler,
            num_samples=trials - len(done),
            max_concurrent_trials=max_concurrent,
        ),
        run_config=tune.RunConfig(
            name=f"{algo}-{env_id}",
            storage_path=storage,
            verbose=1,
            failure_config=tune.FailureConfig(max_failures=1),
            callbacks=[KeepEachTrial()],
        ),
    )
    tuner.fit()


def _trial_row(config, metrics, error) -> dict:
    """A trial as the record keeps it: its sampled config, last scores and error (the last 300 characters)."""
    m = metrics or {}
    return {
        "config": {k: _native(v) for k, v in (config or {}).items()},
        "val_return": m.get("val_return"), "val_rms_position_error": m.get("val_rms_position_error"),
        "reports": int(m.get("training_iteration", 0) or 0), "timesteps": m.get("timesteps"),
        "seed_returns": m.get("seed_returns"),  # seeds_per_trial > 1: each run's final score
        "error": None if error is None else " ".join(str(error).split())[-300:],
    }  # fmt: skip
