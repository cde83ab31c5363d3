"""The generalisation study of AUVTrack-v0 behind docs/results.md: every policy on references it was
trained on, on fresh train-split references, and on the fixed test set.

Usage:

    python scripts/track_generalisation.py tune      [--out docs/results/track]
    python scripts/track_generalisation.py evaluate  [--runs runs/track/ppo_s0,...] [--out docs/results/track]

``tune``: the geometric and PID gains tuned on the AUVTrack train split by the procedure of
``baselines.harness.tuning`` (cross-entropy method, 16 iterations of 16 candidates, the same gain
encodings), maximising the mean return of train-split episodes of seeds 0-7 (mixed difficulty); writes
``track_tuned_gains.json``, which ``evaluate`` then uses.

Evaluation sets (deterministic policies, ``baselines.harness.evaluation.run_episodes``):

- ``train (seen)``: seeds 0-15 on the train split: the first episode of each of the 16 training envs of
  a run trained with ``--seed 0`` (``AUVSB3VecEnv.seed(0)`` seeds env i with i): references the agent met;
- ``train (fresh)``: seeds 1000-1099 on the train split: new draws of the training distribution;
- ``test``: test episodes 0-99 of the difficulty (the fixed test set: no training seed reaches it).

The mixed difficulty (the training one) gets all three; segments and smooth their test sets. Writes
``track_results.json`` (per-episode metrics, provenance) and ``track_table.md`` into ``--out``: mean
return ± std (mean reward per step, which removes the spread of episode lengths, 400-1200 steps), and
the generalisation gaps of the mean reward per step ± their standard error.
"""

import argparse
import json
import time
from pathlib import Path

import numpy as np

from auv_gym.control import GeometricGains, load_gains
from auv_gym.envs.registry import make_core

from ..harness.evaluation import aggregate, run_episodes
from ..harness.tuning import (
    cross_entropy,
    geometric_to_vector,
    pid_to_vector,
    vector_to_geometric,
    vector_to_pid,
)
from ..io import provenance, write_atomic, write_json_atomic
from ..policies import GeometricController, OpenLoopController, PIDController, PIDGains

SETS = {
    "train (seen)": ("train", list(range(16))),
    "train (fresh)": ("train", list(range(1000, 1100))),
    "test": ("test", list(range(100))),
}


KEPT = ("seed", "steps", "return", "rms_position_error", "rms_attitude_error", "final_position_error",
        "final_attitude_error", "success", "terminated")  # fmt: skip
"""The per-episode metrics written to the JSON (6 significant digits)."""

TUNE_SEEDS = tuple(range(8))
"""The train-split seeds the gains are tuned on (the first episodes of training envs 0-7 too)."""


def tune(out: Path) -> dict:
    """Tune the geometric law and the PID on the train split; returns and writes the result."""
    core = make_core("AUVTrack-v0")
    thesis = GeometricGains.thesis("surge")
    searches = {
        "geometric": (geometric_to_vector(thesis, thesis), lambda z: vector_to_geometric(z, thesis),
                      lambda gains: GeometricController.for_env(core, gains=gains)),
        "pid": (pid_to_vector(PIDGains()), vector_to_pid, lambda gains: PIDController.for_env(core, gains=gains)),
    }  # fmt: skip
    result = {}
    for name, (z0, decode, make) in searches.items():
        start = time.time()

        def objective(z, decode=decode, make=make):
            try:
                episodes = run_episodes(make(decode(z)), "AUVTrack-v0", TUNE_SEEDS, {"difficulty": "mixed"},
                                        split="train")  # fmt: skip
            except ValueError:  # a gain vector outside the valid set: worst score
                return -np.inf
            return float(episodes["return"].mean())

        print(f"tuning {name} on the AUVTrack-v0 train split (seeds {list(TUNE_SEEDS)})", flush=True)
        z, best, history = cross_entropy(objective, z0, population=16, iterations=16,
                                         progress=lambda line: print(line, flush=True))  # fmt: skip
        gains = decode(z)
        result[name] = {
            "gains": gains.to_dict() if name == "geometric" else {k: float(v) for k, v in vars(gains).items()},
            "train_mean_return": best, "start_mean_return": history[0], "history": history,
            "train_seeds": list(TUNE_SEEDS), "seconds": time.time() - start,
        }  # fmt: skip
    out.mkdir(parents=True, exist_ok=True)
    write_json_atomic(out / "track_tuned_gains.json", {**result, "provenance": provenance(list(TUNE_SEEDS))})
    return result


def policies(core, runs, tuned):
    """Label -> policy: the baselines on the env's layout, then each trained run."""
    out = {
        "open-loop": OpenLoopController.for_env(core),
        "pid (default gains)": PIDController.for_env(core),
        "geometric (thesis surge gains)": GeometricController.for_env(core),
        "geometric (surge-tuned gains)": GeometricController.for_env(core, gains=load_gains("surge", "tuned")),
    }
    if tuned:
        out["pid (tuned on the train split)"] = PIDController.for_env(core, gains=PIDGains(**tuned["pid"]["gains"]))
        out["geometric (tuned on the train split)"] = GeometricController.for_env(
            core, gains=GeometricGains(**tuned["geometric"]["gains"]))  # fmt: skip
    if runs:
        from ..policies.rl import TrainedPolicy

        for run in runs:  # a run folder, or one of its models; labelled as `auv-gym evaluate --policy` takes it
            policy = TrainedPolicy(run)
            out[f"{policy.config['algo']}:{run}"] = policy
    return out


def _gaps(result: dict) -> list[str]:
    """The mixed difficulty's train - test gaps of the mean reward per step, ± their standard error."""
    test = result["mixed / test"]
    cells = []
    for name in ("train (seen)", "train (fresh)"):
        train = result[f"mixed / {name}"]
        n_train, n_test = len(train["episodes"]["return"]), len(test["episodes"]["return"])
        gap = train["reward_per_step"]["mean"] - test["reward_per_step"]["mean"]
        se = np.hypot(
            train["reward_per_step"]["std"] / np.sqrt(n_train), test["reward_per_step"]["std"] / np.sqrt(n_test)
        )
        cells.append(f"{gap:+.3f} ± {se:.3f}")
    return cells


def main(argv=None) -> None:
    """The study's command line (``python scripts/track_generalisation.py --help``)."""
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("stage", choices=["tune", "evaluate"])
    parser.add_argument("--runs", default="", help="comma-separated training run folders (AUVTrack-v0)")
    parser.add_argument("--out", default="docs/results/track")
    args = parser.parse_args(argv)
    out = Path(args.out)
    if args.stage == "tune":
        tune(out)
        return
    tuned_file = out / "track_tuned_gains.json"
    tuned = json.loads(tuned_file.read_text()) if tuned_file.exists() else None
    runs = [r for r in args.runs.split(",") if r]
    plan = [("mixed", name) for name in SETS] + [("segments", "test"), ("smooth", "test")]
    results, rows = {}, []
    for label, policy in policies(make_core("AUVTrack-v0"), runs, tuned).items():
        cells = []
        for difficulty, set_name in plan:
            split, seeds = SETS[set_name]
            start = time.time()
            episodes = run_episodes(policy, "AUVTrack-v0", seeds, {"difficulty": difficulty}, split=split)
            summary = aggregate(episodes)
            key = f"{difficulty} / {set_name}"
            results.setdefault(label, {})[key] = {
                "summary": summary, "episodes": {k: [float(f"{x:.6g}") for x in episodes[k]] for k in KEPT},
                "wall_s": time.time() - start,
            }  # fmt: skip
            per_step = episodes["return"] / np.maximum(episodes["steps"], 1)
            results[label][key]["reward_per_step"] = {"mean": float(per_step.mean()), "std": float(per_step.std())}
            r = summary["return"]
            cells.append(f"{r['mean']:.1f} ± {r['std']:.1f} ({per_step.mean():.3f})")
            rms, success = summary["rms_position_error"]["mean"], summary["success_rate"]
            print(f"{label:38s} {key:24s} return {r['mean']:7.1f} ± {r['std']:5.1f}  per step {per_step.mean():.3f} "
                  f"± {per_step.std():.3f}  RMS pos {rms:.3f} m  success {success:.0%}  "
                  f"terminated {summary['terminated_rate']:.0%}", flush=True)  # fmt: skip
        rows.append(f"| {label} | " + " | ".join(cells) + " | " + " | ".join(_gaps(results[label])) + " |")
    header = ("| policy | " + " | ".join(f"{d} / {s}" for d, s in plan)
              + " | gap per step: seen - test | gap per step: fresh - test |")  # fmt: skip
    table = "\n".join([header, "|" + "---|" * (len(plan) + 3)] + rows) + "\n"
    out.mkdir(parents=True, exist_ok=True)
    write_atomic(out / "track_table.md", table)
    payload = {"sets": {k: {"split": v[0], "seeds": v[1]} for k, v in SETS.items()}, "results": results,
               "provenance": provenance()}  # fmt: skip
    write_atomic(out / "track_results.json", json.dumps(payload, separators=(",", ":")) + "\n")
    print(table)
