"""The second edition's equal-budget RL searches (issue 27, "one tuning machine for everyone").

Every (algorithm, mode) gets its own ``auv-gym tune-rl`` search on every thesis mission, at the
controllers' budget (``auv-gym tune --method optuna``, docs/tuning.md): 32 trials x 3 training seeds
per trial, no trial stopped early, Optuna's TPE guided after its start-up trials. Each training run
is 30 % of the algorithm's benchmark run: PPO 300,000 steps, the first edition's per-trial length
(``scripts/tune_benchmark.py``), so the only change from PPO's first search is its size in trials x
seeds (8 x 1 there); SAC and TD3 on SBX 75,000 and 90,000 steps of their 250,000 and 300,000. The attitude
mission is searched on the 60 s episode its agents train on. Entries are written to
``sweeps/edition2/tuned-rl/ALGO[-MODE].yml``, every search's trials and budget beside them in
``..._ENV_trials.json``; an env without a search of its own (the almost-global tasks, the BlueROV2
Heavy's ids, AUVTrack-v0) takes its mission's entry (AUVTrack-v0: surge's, as in the first edition).
``--rescore`` trains the top :data:`RESCORE_TOP` trials of each finished search again at the benchmark's
run length and writes the entries chosen there to ``ALGO[-MODE]-rescored.yml`` (records
``..._ENV_rescore.json``; :mod:`baselines.harness.rescore_rl`).

    python scripts/tune_edition2.py --only ppo --max-concurrent 2   # the PPO searches not yet done
    python scripts/tune_edition2.py --only sbx-sac                  # SAC on SBX
    python scripts/tune_edition2.py --rescore --max-concurrent 2    # each finished search's top 3 at full length
    python scripts/tune_edition2.py --status          # what is done, with each search's budget
    python scripts/tune_edition2.py --address auto --max-concurrent 32   # on a Ray cluster

A search that finished (its ``_trials.json`` exists) is skipped; one interrupted resumes from its
finished trials (``_trials.partial.json``, docs/tuning.md, "Resumable part-way").

``--world ocean-train`` runs the same plan with every trial trained and scored in the controllers' second
tuning world (``auv-gym tune --disturbances ocean-train``, docs/tuning.md, "The tuning world decides more
than the sampler"), its records and tables in ``tuned-rl/ocean-train/``, so that both sides of the
comparison can be tuned in the training counterpart of the world they are tested in (the ocean).

    python scripts/tune_edition2.py --world ocean-train --only ppo --env AUVHeave-v0 --max-concurrent 2
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import yaml

from auv_gym.envs.registry import ENV_IDS, ENVS

from ..harness.rescore_rl import rescore, rescore_record
from ..harness.training import load_hyperparams
from ..harness.tune_rl import file_stem as stem
from ..harness.tune_rl import partial_record, trials_record, tune_rl
from ..io import write_atomic
from . import REPO_ROOT

OUT_DIR = REPO_ROOT / "sweeps" / "edition2" / "tuned-rl"
TRIALS, SEEDS_PER_TRIAL = 32, 3
"""The equal budget: the controllers' Optuna search's trials x seeds per trial (docs/tuning.md)."""

BENCHMARK_STEPS = {"ppo": 1_000_000, "sbx-sac": 250_000, "sbx-td3": 300_000}
"""Env steps of one of the algorithm's runs in the second edition's sweeps (PPO: equal-tuning.yml;
SAC and TD3 on SBX: baselines/hyperparams/sbx-*.yml, the 10-minute cap of one core)."""

RUN_FRACTION = 0.3
"""A trial's training run is this fraction of the algorithm's benchmark run: the first edition's PPO
search ran 300,000 of 1M (its SAC and TD3 searches 30,000 of 80,000, 0.375). Keeping the fraction, not
the first edition's 30,000 steps, keeps the SBX searches' proxy as close to the benchmark as PPO's."""

RUN_STEPS = {algo: round(RUN_FRACTION * steps) for algo, steps in BENCHMARK_STEPS.items()}
"""Env steps of each training run of a trial: PPO 300,000, SAC 75,000, TD3 90,000."""

MODES = {"ppo": ("direct", "residual"), "sbx-sac": ("direct",), "sbx-td3": ("direct",)}
"""The (algorithm, modes) searched, in the order run. SAC and TD3 on SBX (the offpolicy sweep's backend)
in direct mode, the one that sweep trains."""

EPISODE_OPTIONS = {"AUVAttitude-v0": {"duration": 60.0}}
"""The episode each mission's agents train on (sweeps/benchmark.yml's env_options)."""

RESCORE_TOP = 3
"""Trials of each finished search re-scored at the benchmark's run length (``--rescore``): 3 x 3 runs, a
third of the search's 96 runs in env steps for PPO (9M against 28.8M)."""

WORLDS = ("nominal", "ocean-train")
"""The tuning worlds, as the controllers': the benchmark's training world, and the ocean's parts, milder
(:data:`auv_gym.disturbances.PRESETS`), in which ``sweeps/edition2/tuned_gains_ocean_train.json`` was searched."""

TRACK_SOURCE = "AUVSurge-v0"
"""AUVTrack-v0 has no mission of its own: it takes the surge search's entry, as in the first edition."""


def out_dir(world: str = "nominal") -> Path:
    """Where one tuning world's records and tables go: :data:`OUT_DIR`, or a folder of its own inside it."""
    if world not in WORLDS:
        raise ValueError(f"--world: unknown tuning world {world!r}; choose from {list(WORLDS)}")
    return OUT_DIR if world == "nominal" else OUT_DIR / world


def searches():
    """Every search of the plan, in the order run: (algo, mode, env id, env options)."""
    for algo, modes in MODES.items():
        for mode in modes:
            for env_id in ENV_IDS.values():
                yield algo, mode, env_id, dict(EPISODE_OPTIONS.get(env_id, {}))


def record_path(algo: str, mode: str, env_id: str, world: str = "nominal") -> Path:
    """The trials-and-budget record of one search."""
    return trials_record(out_dir(world) / f"{stem(algo, mode)}.yml", env_id)


def source_env(env_id: str) -> str:
    """The env whose search gives ``env_id`` its entry: its mission's thesis env (itself for those)."""
    mission = ENVS[env_id].mission
    return TRACK_SOURCE if mission is None else ENV_IDS[mission]


def write_table(algo: str, mode: str, rescored: bool = False, world: str = "nominal") -> Path:
    """Rewrite ``ALGO[-MODE].yml`` from the search records: each env the best of its mission's search,
    envs whose mission has no finished search left out (a sweep naming one fails, naming the env). With
    ``rescored``, ``ALGO[-MODE]-rescored.yml`` from the finished rescores (each the best at the full length)."""
    best = {}
    for env_id in ENVS:
        record = record_path(algo, mode, source_env(env_id), world)
        record = rescore_record(record) if rescored else record
        data = json.loads(record.read_text()) if record.exists() else {}
        if "best" in data:
            best[env_id] = data["best"]
    path = out_dir(world) / f"{stem(algo, mode)}{'-rescored' if rescored else ''}.yml"
    if rescored:
        chosen = f"is the best of its search's top {RESCORE_TOP} re-scored at the benchmark's run length"
        where = "the runs in the _ENV_rescore.json"
    else:
        chosen, where = "is its mission's search's best", "every trial and the budget in the _ENV_trials.json"
    header = (
        f"# {algo} ({mode}) hyperparameters of the second edition's equal-budget searches, rl-zoo3 format:\n"
        f"# {TRIALS} trials x {SEEDS_PER_TRIAL} training seeds per mission (scripts/tune_edition2.py); each entry\n"
        f"# {chosen}; {where} beside it.\n"
    )
    if world != "nominal":
        header += f"# Every trial was trained and scored in the {world} world (--world).\n"
    write_atomic(path, header + yaml.safe_dump(best, sort_keys=False, width=1000))
    return path


def status_lines(world: str = "nominal") -> list[str]:
    """One line per search: done with its budget and best validation return (and its rescore), or still to run."""
    lines = []
    for algo, mode, env_id, _ in searches():
        record = record_path(algo, mode, env_id, world)
        if not record.exists():
            partial = partial_record(out_dir(world) / f"{stem(algo, mode)}.yml", env_id)
            kept = len(json.loads(partial.read_text())["trials"]) if partial.exists() else 0
            state = f"interrupted, {kept} of {TRIALS} trials kept (a rerun resumes)" if kept else "to run"
            lines.append(f"{stem(algo, mode)} on {env_id}: {state}")
            continue
        data = json.loads(record.read_text())
        b = data["budget"]
        lines.append(
            f"{stem(algo, mode)} on {env_id}: done, best validation return {data['best_val_return']:.1f}; "
            f"{b['training_runs']} runs, {b['env_steps']:,} env steps, {b['wall_time_s'] / 60:.0f} min wall"
            + _rescore_status(rescore_record(record))
        )
    return lines


def _rescore_status(path: Path) -> str:
    """The rescore's part of a status line: not run, part-way, or which trial it chose and its score."""
    if not path.exists():
        return "; not rescored"
    data = json.loads(path.read_text())
    if "best" not in data:
        return f"; rescore interrupted, {len(data['runs'])} runs kept"
    return (f"; rescored at {data['settings']['timesteps']:,} steps: trial ranked {data['chosen_rank']} chosen, "
            f"{data['best_score']:.1f}, {data['budget']['wall_time_s'] / 60:.0f} min wall")  # fmt: skip


def main(argv=None) -> None:
    """Run the searches not yet done (optionally one algorithm's, one mode's or one env's), or with ``--rescore``
    re-score the finished ones at the benchmark's run length; then print the status."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--only", choices=sorted(MODES), help="one algorithm's searches")
    parser.add_argument("--mode", choices=sorted({m for modes in MODES.values() for m in modes}), help="one mode's")
    parser.add_argument("--env", choices=sorted(ENV_IDS.values()), help="one mission's")
    parser.add_argument("--max-concurrent", type=int, default=1, help="trials (or rescore runs) at a time (default 1)")
    parser.add_argument("--address", help="join a Ray cluster (auto, or ray://HOST:10001); default a local Ray")
    parser.add_argument("--rescore", action="store_true",
                        help=f"re-score the top {RESCORE_TOP} trials of each finished search at the benchmark's run "
                             "length (on this machine), instead of searching")  # fmt: skip
    parser.add_argument("--world", choices=WORLDS, default="nominal",
                        help="the world every trial trains and is scored in (default nominal; records and tables of "
                             "another world go to tuned-rl/WORLD/)")  # fmt: skip
    parser.add_argument("--status", action="store_true", help="print what is done and stop")
    args = parser.parse_args(argv)
    folder = out_dir(args.world)
    if not args.status:
        folder.mkdir(parents=True, exist_ok=True)
    echo = lambda line: print(line, flush=True)  # noqa: E731
    for algo, mode, env_id, options in [] if args.status else searches():
        wanted = all(want in (None, got) for want, got in ((args.only, algo), (args.mode, mode), (args.env, env_id)))
        record = record_path(algo, mode, env_id, args.world)
        if not wanted or record.exists() != args.rescore:
            continue
        if args.rescore:
            rescore(record, load_hyperparams(algo, env_id), top=RESCORE_TOP, timesteps=BENCHMARK_STEPS[algo],
                    workers=args.max_concurrent, echo=echo)  # fmt: skip
            write_table(algo, mode, rescored=True, world=args.world)
            continue
        print(f"{stem(algo, mode)} on {env_id}: {TRIALS} trials x {SEEDS_PER_TRIAL} seeds of {RUN_STEPS[algo]:,} "
              f"steps in the {args.world} world {options or ''}", flush=True)  # fmt: skip
        tune_rl(algo, env_id, TRIALS, timesteps=RUN_STEPS[algo], out=folder / f"{stem(algo, mode)}.yml",
                action_mode=mode, duration=options.get("duration"), seeds_per_trial=SEEDS_PER_TRIAL,
                disturbances=None if args.world == "nominal" else args.world,
                max_concurrent=args.max_concurrent, address=args.address,
                num_cpus=None if args.address else args.max_concurrent, echo=echo)  # fmt: skip
        write_table(algo, mode, world=args.world)
    print(f"Searches tuned in the {args.world} world ({folder}):")
    print("\n".join(status_lines(args.world)))
