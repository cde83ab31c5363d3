"""What equal tuning changes: PPO tuned by its own equal-budget search against the first edition's PPO.

The ``equal-tuning`` sweep (``sweeps/edition2/equal-tuning.yml``) trains PPO with the hyperparameters of
the mission's own search at the controllers' budget (32 trials x 3 seeds, :mod:`.tune_edition2`). The
first edition's PPO agents on the same mission (``agents/ppo/direct/ENV/seed*``, tuned by 8 trials x 1
seed on AUVSurge-v0) are flown here on the sweep's evaluation (the same seeds, worlds and function as
its jobs, so the same episodes), and the two groups compared on paired episodes: mean return and success
with 95 % two-stage bootstrap CIs, and P(equal-tuned > first edition) (docs/statistics.md).

    python scripts/publish_edition2.py equal-tuning   # first: the sweep's published summary
    python scripts/equal_tuning.py                    # then: the comparison (docs/results/edition2/equal-tuning/)

The first edition's agents' episodes are cached in ``first_edition_ENV.json`` there (each agent flown once); the
comparison is recomputed from it and the summary on every call.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from ..harness.aggregates import paired_probability_of_improvement, two_stage_estimates
from ..harness.sweep import _evaluate_worlds
from ..harness.sweep_spec import load_sweep
from ..io import write_json_atomic
from . import REPO_ROOT

SWEEP = "equal-tuning"
SPEC = REPO_ROOT / "sweeps" / "edition2" / f"{SWEEP}.yml"
RESULTS = REPO_ROOT / "docs" / "results" / "edition2" / SWEEP
FIRST_EDITION_AGENTS = "agents/ppo/direct/{env}/seed{seed}"
FIRST_EDITION_SEEDS = range(5)


def first_edition_episodes(env_id: str, evaluate: dict, cache: Path, echo=print) -> dict:
    """Per world, the first edition's PPO agents' per-episode returns and success flags (runs, E): read
    from ``cache`` where it holds this evaluation, else flown and written there."""
    if cache.exists():
        record = json.loads(cache.read_text())
        if record["env"] == env_id and record["evaluate"] == evaluate:
            return record["worlds"]
    worlds = {world: {"return": [], "success_window": []} for world in evaluate["worlds"]}
    agents = [FIRST_EDITION_AGENTS.format(env=env_id, seed=seed) for seed in FIRST_EDITION_SEEDS]
    for agent in agents:
        echo(f"  evaluating {agent} on {evaluate['episodes']} seeds from {evaluate['seed']}, {evaluate['worlds']}")
        for world, result in _evaluate_worlds(f"ppo:{REPO_ROOT / agent}", env_id, evaluate, {}).items():
            for key in worlds[world]:
                worlds[world][key].append(result["episodes"][key])
    write_json_atomic(cache, {"env": env_id, "evaluate": evaluate, "agents": agents, "worlds": worlds})
    return worlds


def compare(summary: dict, first: dict, env_id: str) -> list[dict]:
    """Per evaluation world: each group's mean return and success rate with their CIs, and P(equal-tuned >
    first edition), from the equal-tuned PPO's entry of ``summary`` and the first edition's episodes."""
    rows = []
    for world, old in first.items():
        (entry,) = [e for e in summary["entries"] if (e["env"], e["world"], e["policy"]) == (env_id, world, "ppo")]
        new_r, old_r = np.asarray(entry["episode_returns"]), np.asarray(old["return"])
        p, p_ci = paired_probability_of_improvement(new_r, old_r)
        # The summary's own estimates for the sweep's group; the same function's for the first edition's.
        groups = {"equal-tuned": entry["two_stage"],
                  "first-edition": two_stage_estimates(old_r, np.asarray(old["success_window"], float))}  # fmt: skip
        rows.append({"world": world, "groups": groups, "p_improvement": p, "ci95_p_improvement": p_ci})
    return rows


def table(rows: list[dict], env_id: str) -> str:
    """The comparison as a markdown table."""
    header = f"| {env_id}, world | PPO tuning | runs | mean return [95% CI] | success [95% CI] | P(equal > first) |"
    lines = [header, "|---|---|---|---|---|---|"]
    for row in rows:
        for i, (name, g) in enumerate(row["groups"].items()):
            p = f"{row['p_improvement']:.2f} [{row['ci95_p_improvement'][0]:.2f}, {row['ci95_p_improvement'][1]:.2f}]"
            lines.append(
                f"| {row['world'] if i == 0 else ''} | {name} | {g['runs']} | {g['mean_return']:.1f} "
                f"[{g['ci95_mean_return'][0]:.1f}, {g['ci95_mean_return'][1]:.1f}] | "
                f"{100 * g['success_window_rate']:.0f}% [{100 * g['ci95_success_window_rate'][0]:.0f}, "
                f"{100 * g['ci95_success_window_rate'][1]:.0f}] | {p if i == 0 else ''} |"
            )
    return "\n".join(lines)


def main(argv=None) -> None:
    """Fly the first edition's agents on the sweep's episodes (once), compare, write and print the table."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.parse_args(argv)
    sweep = load_sweep(SPEC)
    summary_path = RESULTS / "summary.json"
    if not summary_path.exists():
        raise SystemExit(f"{summary_path}: not published yet; run python scripts/publish_edition2.py {SWEEP}")
    summary = json.loads(summary_path.read_text())
    evaluate = dict(sweep.jobs[0].config["evaluate"])
    out = {}
    for env_id in sorted({job.config["env"] for job in sweep.jobs}):
        first = first_edition_episodes(env_id, evaluate, RESULTS / f"first_edition_{env_id}.json")
        out[env_id] = compare(summary, first, env_id)
        print(table(out[env_id], env_id))
    write_json_atomic(RESULTS / "comparison.json", out)
