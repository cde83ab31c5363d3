"""The second edition's statistics on the first edition's policies (docs/statistics.md): the success over the
final window of the five controllers on the four missions, and the paired statistics of the shipped PPO
agents against ``geometric-tuned`` on heave and survey, all on the published seeds 1000-1019.

    python scripts/statistics_examples.py          # ~5 min on 2 cores; writes docs/results/statistics/examples.json

The controllers and the agents are evaluated afresh (the shipped agents' evaluation.json predate the
final-window metrics); each agent's replayed returns are compared with its published ones, so the paired
numbers are those of the published episodes. The JSON is written atomically once everything has run.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np

from baselines.harness import aggregates as agg
from baselines.harness.specs import evaluate_spec
from baselines.harness.worlds import disturbance_options
from baselines.io import provenance, write_json_atomic

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "docs" / "results" / "statistics" / "examples.json"
SEEDS = list(range(1000, 1020))
ENVS = ("AUVHeave-v0", "AUVSurge-v0", "AUVSurvey-v0", "AUVAttitude-v0")
WORLDS = ("nominal", "ocean")
ENV_OPTIONS = {"AUVAttitude-v0": {"duration": 60}}  # the benchmark's attitude episode (sweeps/benchmark.yml)
CONTROLLERS = ("open-loop", "pid", "geometric", "geometric-tuned", "geometric-integral")
GROUPS = {"ppo": "agents/ppo/direct/{env}/seed{seed}", "ppo-residual": "agents/ppo/residual/{env}/seed{seed}",
          "ppo [ocean-train]": "agents/ppo/direct/{env}/ocean-train/seed{seed}"}  # fmt: skip
AGENT_ENVS = ("AUVHeave-v0", "AUVSurvey-v0")
KEPT = ("return", "success", "success_window", "window_position_error", "window_attitude_error",
        "final_position_error", "final_attitude_error", "rms_attitude_error")  # fmt: skip


def _episodes(spec: str, env: str, world: str) -> dict:
    options = {**ENV_OPTIONS.get(env, {}), **disturbance_options(world)}
    r = evaluate_spec(spec, env, SEEDS, extra_options=options or None)
    assert r["episodes"]["seed"].tolist() == SEEDS
    return {k: r["episodes"][k].tolist() for k in KEPT}


def _group(env: str, world: str, pattern: str) -> dict:
    """A group's five agents replayed: per-episode metrics (runs x seeds) and the largest relative
    difference of a replayed return from the published one."""
    runs, worst = [], 0.0
    for seed in range(5):
        folder = pattern.format(env=env, seed=seed)
        runs.append(_episodes(f"ppo:{folder}", env, world))
        published = np.array(json.loads((ROOT / folder / "evaluation.json").read_text())["worlds"][world]["episodes"]
                             ["return"])  # fmt: skip
        worst = max(worst, float(np.max(np.abs(np.array(runs[-1]["return"]) - published) / np.abs(published))))
    return {k: [r[k] for r in runs] for k in KEPT} | {"replay_max_relative_difference": worst}


def _statistics(episodes: dict, reference: dict) -> dict:
    """Two-stage estimates and the paired P(> geometric-tuned), with the final-window rates."""
    out = agg.two_stage_estimates(episodes["return"], episodes["success_window"])
    point, ci = agg.paired_probability_of_improvement(episodes["return"], reference["return"])
    out.update(p_improvement=point, ci95_p_improvement=ci,
               final_step_success_rate=float(np.mean(episodes["success"])),
               median_window_position_error=float(np.median(episodes["window_position_error"])),
               median_window_attitude_error=float(np.median(episodes["window_attitude_error"])))  # fmt: skip
    return out


def main() -> None:
    """Evaluate, compute, write the JSON, print one line per row."""
    start, rows = time.time(), []
    for env in ENVS:
        for world in WORLDS:
            policies = {name: _episodes(name, env, world) for name in CONTROLLERS}
            if env in AGENT_ENVS:
                policies |= {label: _group(env, world, pattern) for label, pattern in GROUPS.items()}
            for label, episodes in policies.items():
                statistics = _statistics(episodes, policies["geometric-tuned"])
                row = {"env": env, "world": world, "policy": label, **statistics}
                if "replay_max_relative_difference" in episodes:
                    row["replay_max_relative_difference"] = episodes["replay_max_relative_difference"]
                rows.append(row)
                print(f"{env:15s} {world:8s} {label:18s} mean {row['mean_return']:7.1f} {row['ci95_mean_return']} "
                      f"success_window {row['success_window_rate']:.2f} {row['ci95_success_window_rate']} final-step "
                      f"{row['final_step_success_rate']:.2f} P(>tuned) {row['p_improvement']:.2f} "
                      f"{row['ci95_p_improvement']}  ({time.time() - start:.0f} s)", flush=True)  # fmt: skip
    write_json_atomic(OUT, {"seeds": SEEDS, "env_options": ENV_OPTIONS, "bootstrap": agg.SECOND_EDITION_BOOTSTRAP,
                            "criterion": "baselines.harness.evaluation.success_criterion", "rows": rows,
                            "wall_time_s": time.time() - start, "provenance": provenance(SEEDS)})  # fmt: skip


if __name__ == "__main__":
    main()
