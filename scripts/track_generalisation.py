"""The generalisation study of AUVTrack-v0 behind docs/results.md: every policy on references it was
trained on, on fresh train-split references, and on the fixed test set.

Usage:
  python scripts/track_generalisation.py [--runs runs/track/ppo_s0,...] [--out docs/results/track]

Evaluation sets (deterministic policies, ``baselines.harness.evaluation.run_episodes``):

- ``train (seen)``: seeds 0-15 on the train split: the first episode of each of the 16 training envs of
  a run trained with ``--seed 0`` (``AUVSB3VecEnv.seed(0)`` seeds env i with i): references the agent met;
- ``train (fresh)``: seeds 1000-1099 on the train split: new draws of the training distribution;
- ``test``: test episodes 0-99 of the difficulty (the fixed test set: no training seed reaches it).

The mixed difficulty (the training one) gets all three; segments and smooth their test sets. Writes
``track_results.json`` (per-episode metrics, provenance) and ``track_table.md`` into ``--out``: mean
return ± std (mean reward per step, which removes the spread of episode lengths, 400-1200 steps).
"""

import argparse
import time
from pathlib import Path

import numpy as np

from auv_gym.control import load_gains
from auv_gym.envs.registry import make_core
from auv_gym.io import provenance, write_atomic, write_json_atomic
from baselines.harness.evaluation import aggregate, run_episodes
from baselines.policies import GeometricController, OpenLoopController, PIDController

SETS = {
    "train (seen)": ("train", list(range(16))),
    "train (fresh)": ("train", list(range(1000, 1100))),
    "test": ("test", list(range(100))),
}


def policies(core, runs):
    """Label -> policy: the baselines on the env's layout, then each trained run."""
    out = {
        "open-loop": OpenLoopController.for_env(core),
        "pid": PIDController.for_env(core),
        "geometric (thesis surge gains)": GeometricController.for_env(core),
        "geometric (tuned surge gains)": GeometricController.for_env(core, gains=load_gains("surge", "tuned")),
    }
    if runs:
        from baselines.policies.rl import TrainedPolicy

        for run in runs:
            out[f"{TrainedPolicy(run).config['algo']}:{Path(run).name}"] = TrainedPolicy(run)
    return out


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--runs", default="", help="comma-separated training run folders (AUVTrack-v0)")
    parser.add_argument("--out", default="docs/results/track")
    args = parser.parse_args()
    runs = [r for r in args.runs.split(",") if r]
    plan = [("mixed", name) for name in SETS] + [("segments", "test"), ("smooth", "test")]
    results, rows = {}, []
    for label, policy in policies(make_core("AUVTrack-v0"), runs).items():
        cells = []
        for difficulty, set_name in plan:
            split, seeds = SETS[set_name]
            start = time.time()
            episodes = run_episodes(policy, "AUVTrack-v0", seeds, {"difficulty": difficulty}, split=split)
            summary = aggregate(episodes)
            key = f"{difficulty} / {set_name}"
            results.setdefault(label, {})[key] = {
                "summary": summary, "episodes": {k: np.asarray(v).tolist() for k, v in episodes.items()},
                "wall_s": time.time() - start,
            }  # fmt: skip
            r = summary["return"]
            per_step = float(np.mean(episodes["return"] / np.maximum(episodes["steps"], 1)))
            results[label][key]["reward_per_step"] = per_step
            cells.append(f"{r['mean']:.1f} ± {r['std']:.1f} ({per_step:.3f})")
            rms, success = summary["rms_position_error"]["mean"], summary["success_rate"]
            print(f"{label:32s} {key:26s} return {r['mean']:7.1f} ± {r['std']:5.1f}  RMS pos {rms:.3f} m  "
                  f"success {success:.0%}  terminated {summary['terminated_rate']:.0%}", flush=True)  # fmt: skip
        mixed = {name: results[label][f"mixed / {name}"] for name in SETS}
        gaps = [mixed[name]["summary"]["return"]["mean"] - mixed["test"]["summary"]["return"]["mean"]
                for name in ("train (seen)", "train (fresh)")]  # fmt: skip
        step_gap = mixed["train (fresh)"]["reward_per_step"] - mixed["test"]["reward_per_step"]
        rows.append(f"| {label} | " + " | ".join(cells) + f" | {gaps[0]:+.1f} | {gaps[1]:+.1f} ({step_gap:+.3f}) |")
    header = ("| policy | " + " | ".join(f"{d} / {s}" for d, s in plan)
              + " | gap: seen - test | gap: fresh - test |")  # fmt: skip
    table = "\n".join([header, "|" + "---|" * (len(plan) + 3)] + rows) + "\n"
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    write_atomic(out / "track_table.md", table)
    write_json_atomic(out / "track_results.json", {"sets": {k: {"split": v[0], "seeds": v[1]} for k, v in SETS.items()},
                                                   "results": results, "provenance": provenance()})  # fmt: skip
    print(table)


if __name__ == "__main__":
    main()
