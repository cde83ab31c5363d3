"""Tune the RL hyperparameters of the benchmark (sweeps/benchmark.yml) with ``auv-gym tune-rl``.

One Optuna/ASHA search per (algorithm, mode) of the benchmark, on one tuning mission (AUVSurge-v0, the
middle-length SE(3) mission), trained on seed 0 and scored on the validation seeds 500-509 (disjoint
from the evaluation seeds 1000-1019). The best entry is then applied to every mission (AUVTrack-v0
included), as rl-zoo3's per-benchmark defaults are, and written to ``sweeps/tuned/ALGO[-residual].yml``,
which the benchmark spec reads; each search's trials and budget stay beside it in ``..._AUVSurge-v0_trials.json``.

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
from auv_gym.io import write_atomic
from baselines.harness.tune_rl import tune_rl

TUNING_ENV = "AUVSurge-v0"
OUT_DIR = Path(__file__).resolve().parent.parent / "sweeps" / "tuned"

SEARCHES = {
    # (algo, mode): (trials, env steps per trial). Trials are shorter than the benchmark runs (PPO 1M,
    # SAC/TD3 80k steps): ASHA ranks configurations on early validation scores anyway.
    ("ppo", "direct"): (8, 300_000),
    ("ppo", "residual"): (8, 300_000),
    ("sac", "direct"): (6, 30_000),
    ("sac", "residual"): (6, 30_000),
    ("td3", "direct"): (6, 30_000),
}
"""The searches: trials and env steps per trial of each (algorithm, mode)."""


def stem(algo: str, mode: str) -> str:
    """The file stem of a search: ``ppo``, ``ppo-residual``..."""
    return algo + ("-residual" if mode == "residual" else "")


def apply_to_all_missions(path: Path) -> None:
    """Rewrite ``path`` (tune-rl's YAML holding the tuning env's entry) with that entry for every env id."""
    text = path.read_text()
    entry = yaml.safe_load(text)[TUNING_ENV]
    header = "".join(line + "\n" for line in text.splitlines() if line.startswith("#") and "Tuned on" not in line)
    header += f"# Tuned on {TUNING_ENV}; the same entry is used for every mission (scripts/tune_benchmark.py).\n"
    table = {env_id: dict(entry) for env_id in ENVS}
    write_atomic(path, header + yaml.safe_dump(table, sort_keys=False, width=1000))


def main(argv=None) -> None:
    """Run the searches not yet done, then print each one's budget."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--only", choices=sorted({a for a, _ in SEARCHES}), help="one algorithm's searches")
    parser.add_argument("--max-concurrent", type=int, default=2, help="trials at a time (default 2)")
    args = parser.parse_args(argv)
    OUT_DIR.mkdir(parents=True, exist_ok=True)
    for (algo, mode), (trials, timesteps) in SEARCHES.items():
        if args.only and algo != args.only:
            continue
        out = OUT_DIR / f"{stem(algo, mode)}.yml"
        record = out.with_name(f"{out.stem}_{TUNING_ENV}_trials.json")
        if record.exists():
            print(f"{stem(algo, mode)}: done ({record.name}), skipped", flush=True)
            continue
        print(f"{stem(algo, mode)}: {trials} trials of {timesteps} steps on {TUNING_ENV}", flush=True)
        tune_rl(algo, TUNING_ENV, trials, timesteps=timesteps, out=out, action_mode=mode, reports=3,
                max_concurrent=args.max_concurrent, echo=lambda line: print(line, flush=True))  # fmt: skip
        apply_to_all_missions(out)
    for algo, mode in SEARCHES:
        record = OUT_DIR / f"{stem(algo, mode)}_{TUNING_ENV}_trials.json"
        if record.exists():
            print(stem(algo, mode), json.dumps(json.loads(record.read_text())["budget"]))


if __name__ == "__main__":
    main()
