"""Tune the RL hyperparameters of the benchmark (sweeps/benchmark.yml) with ``auv-gym tune-rl``.

One Optuna/ASHA search per (algorithm, mode) of the benchmark, on one tuning mission (AUVSurge-v0, the
middle-length SE(3) mission), trained on seed 0 and scored on the validation seeds 500-509 (disjoint
from the evaluation seeds 1000-1019). The best entry is applied to every SE(3) mission (AUVTrack-v0
included), which share the plant, the action and the reward, as rl-zoo3's per-benchmark defaults are.
The attitude mission is another plant (SO(3) only, three torques, no translation, no drag on the
rotation to speak of): each direct algorithm gets its own search there, of the same size, on the
benchmark's 60 s episode, as the controllers got their own CEM there. Entries are written to
``sweeps/tuned/ALGO[-residual].yml``, which the benchmark spec reads; each search's trials and budget
stay beside it in ``..._ENV_trials.json``.

    python scripts/tune_benchmark.py            # every search not yet done (resumable)
    python scripts/tune_benchmark.py --only sac  # one algorithm

A search that finished (its ``_trials.json`` exists) is skipped; delete that file to redo it.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import yaml

from auv_gym.envs.registry import ENVS

from ..harness.tune_rl import file_stem as stem
from ..harness.tune_rl import trials_record, tune_rl
from ..io import write_atomic
from . import REPO_ROOT

TUNING_ENV = "AUVSurge-v0"
OUT_DIR = REPO_ROOT / "sweeps" / "tuned"

SEARCHES = {
    # (algo, mode): (trials, env steps per trial). Trials are shorter than the benchmark runs (PPO 1M,
    # SAC/TD3 80k steps): ASHA ranks configurations on early validation scores anyway.
    ("ppo", "direct"): (8, 300_000),
    ("ppo", "residual"): (8, 300_000),
    ("sac", "direct"): (6, 30_000),
    ("sac", "residual"): (6, 30_000),
    ("td3", "direct"): (6, 30_000),
}
"""The searches on the tuning mission: trials and env steps per trial of each (algorithm, mode)."""

OWN_SEARCH_ENVS = ("AUVAttitude-v0",)
"""Envs whose direct-mode entries get their own search (the same trials and steps as on the tuning
mission), with the episode the benchmark trains on (its spec's ``env_options``)."""
BENCHMARK_SPEC = OUT_DIR.parent / "benchmark.yml"


def record_path(algo: str, mode: str, env_id: str) -> Path:
    """The trials-and-budget record of one search."""
    return trials_record(OUT_DIR / f"{stem(algo, mode)}.yml", env_id)


def searched_as(env_id: str) -> str:
    """The env whose search an env's entry takes: an almost-global task (issue 22) its mission's thesis env's."""
    from auv_gym.envs.registry import ENV_IDS

    entry = ENVS[env_id]
    return ENV_IDS[entry.mission] if entry.initial_error == "global" else env_id


def apply_to_all_missions(path: Path) -> None:
    """Rewrite ``path`` (tune-rl's YAML) with, for each env id, the best entry of its own search if it
    had one (its ``_trials.json`` record), else the tuning env's: the records, not the YAML, are the
    source, so a deleted or partial YAML comes back whole."""
    text = path.read_text() if path.exists() else ""
    records = {env_id: trials_record(path, env_id) for env_id in ENVS}
    own = sorted(env_id for env_id, record in records.items() if record.exists())
    if TUNING_ENV not in own:
        raise ValueError(f"{records[TUNING_ENV]}: no search on {TUNING_ENV} recorded; run it first")
    best = {env_id: json.loads(records[env_id].read_text())["best"] for env_id in own}
    others = [env_id for env_id in own if env_id != TUNING_ENV]
    header = "".join(line + "\n" for line in text.splitlines() if line.startswith("#") and "Tuned on" not in line)
    header += f"# Tuned on {TUNING_ENV}; the same entry is used for every mission"
    header += f" but {', '.join(others)}, searched on its own" if others else ""
    header += " (scripts/tune_benchmark.py); an almost-global task takes its mission's entry.\n"
    table = {env_id: dict(best.get(searched_as(env_id), best[TUNING_ENV])) for env_id in ENVS}
    write_atomic(path, header + yaml.safe_dump(table, sort_keys=False, width=1000))


def searches():
    """Every search: (algo, mode, env id, trials, steps per trial, env options)."""
    for (algo, mode), (trials, timesteps) in SEARCHES.items():
        yield algo, mode, TUNING_ENV, trials, timesteps, {}
    spec_options = yaml.safe_load(BENCHMARK_SPEC.read_text()).get("env_options", {})
    for env_id in OWN_SEARCH_ENVS:
        options = spec_options.get(env_id, {})
        if set(options) - {"duration"}:  # tune-rl takes the episode length only
            raise ValueError(f"{BENCHMARK_SPEC}: env_options of {env_id} other than duration: {sorted(options)}")
        for (algo, mode), (trials, timesteps) in SEARCHES.items():
            if mode == "direct":
                yield algo, mode, env_id, trials, timesteps, options


def main(argv=None) -> None:
    """Run the searches not yet done, then print each one's budget."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--only", choices=sorted({a for a, _ in SEARCHES}), help="one algorithm's searches")
    parser.add_argument("--max-concurrent", type=int, default=2, help="trials at a time (default 2)")
    args = parser.parse_args(argv)
    OUT_DIR.mkdir(parents=True, exist_ok=True)
    for algo, mode, env_id, trials, timesteps, options in searches():
        if args.only and algo != args.only:
            continue
        out = OUT_DIR / f"{stem(algo, mode)}.yml"
        record = record_path(algo, mode, env_id)
        if record.exists():
            print(f"{stem(algo, mode)} on {env_id}: done ({record.name}), skipped", flush=True)
            continue
        print(f"{stem(algo, mode)}: {trials} trials of {timesteps} steps on {env_id} {options or ''}", flush=True)
        tune_rl(algo, env_id, trials, timesteps=timesteps, out=out, action_mode=mode, reports=3,
                duration=options.get("duration"), max_concurrent=args.max_concurrent,
                echo=lambda line: print(line, flush=True))  # fmt: skip
        apply_to_all_missions(out)
    for algo, mode, env_id, *_ in searches():
        record = record_path(algo, mode, env_id)
        if record.exists():
            print(stem(algo, mode), env_id, json.dumps(json.loads(record.read_text())["budget"]))
