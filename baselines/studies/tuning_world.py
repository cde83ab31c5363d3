"""The tuning world: the same equal-budget search of the controllers' gains, scored in the nominal world or in
``ocean-train``, flown in both evaluation worlds.

Why: every gain search of the second edition scores the nominal world (docs/tuning.md), whose thrusters
act at once and whose water is still. The ocean then breaks some of its gains (on attitude the integral
laws lose their loop's stability to the thrusters' lag, :mod:`baselines.studies.lag_margin`). This study
asks what the choice of tuning world decides: the 32 x 3 Optuna search of each law on each mission, run
once in each world (``sweeps/edition2/tuned_gains.json``, nominal; ``tuned_gains_ocean_train.json``,
``auv-gym tune --method optuna --controllers geometric,geometric-integral,pid --disturbances ocean-train``),
and both flown on the second edition's 50 evaluation seeds (1000-1049) in the nominal and ocean worlds.
Per world: mean return (window success) of each, and the paired P(scored in ocean-train > scored
nominal) with its 95 % bootstrap CI over the episodes (docs/statistics.md).

Outputs (under ``out``, atomically): ``tuning_world.json`` (per-episode returns, the searches' costs,
provenance) and ``tuning_world.md`` (docs/results/tuning_world/).

    python scripts/tuning_world.py
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from auv_gym.control import using_tuned_table
from auv_gym.envs.options import DEFAULTS

from ..harness.aggregates import paired_probability_of_improvement
from ..harness.specs import BUILTIN_TUNED_TABLE, evaluate_spec
from ..io import provenance, write_atomic, write_json_atomic
from . import REPO_ROOT

MISSIONS = {"heave": ("AUVHeave-v0", None), "surge": ("AUVSurge-v0", None), "survey": ("AUVSurvey-v0", None),
            "attitude": ("AUVAttitude-v0", 60.0)}  # fmt: skip
"""Each tuned mission's env and episode duration (s; None: the mission's own), as the sweeps run them."""

LAWS = ("geometric-tuned", "geometric-integral", "pid")
"""The tuned laws (``baselines.harness.specs`` names)."""

NOMINAL_TABLE = "sweeps/edition2/tuned_gains.json"
"""The second edition's gains (32 x 3 Optuna, scored in the nominal world), the sweeps' ``tuned_gains``."""

OCEAN_TRAIN_TABLE = "sweeps/edition2/tuned_gains_ocean_train.json"
"""The same search scored in ``ocean-train``."""

TABLES = {"nominal": NOMINAL_TABLE, "ocean-train": OCEAN_TRAIN_TABLE}
"""The two searches' tables (paths in the checkout), by the world they scored."""

WORLDS = ("nominal", "ocean")
"""The evaluation worlds."""

SEEDS = tuple(range(1000, 1050))
"""The second edition's 50 evaluation seeds."""

CONTROL_DT = DEFAULTS["control_dt"]
"""The envs' control interval (s), their default, passed to both the env and the laws' integrals."""


def load_table(path: str) -> dict:
    """A gains table by its path in the checkout."""
    return json.loads((REPO_ROOT / path).read_text())


def fly(law: str, table: dict, env: str, disturbances, seeds=SEEDS, duration: float | None = None) -> dict:
    """``law`` on ``table``'s gains over ``seeds`` of ``env`` in the world ``disturbances`` (a preset name, a
    dict of parts on top of ``"ocean"`` or a ``Disturbances``): mean return, window success and the
    per-episode returns."""
    options = {"control_dt": CONTROL_DT, "disturbances": disturbances}
    if duration is not None:
        options["duration"] = duration
    with using_tuned_table(table):
        episodes = evaluate_spec(law, env, seeds, extra_options=options)["episodes"]
    return {"mean_return": float(np.mean(episodes["return"])),
            "success_window": float(np.mean(episodes["success_window"])),
            "returns": episodes["return"].tolist()}  # fmt: skip


def search_cost(entry: dict) -> dict:
    """What one search spent (its entry's episodes, env steps, seconds, load average) and where it scored."""
    return {key: entry.get(key) for key in ("world", "episodes", "env_steps", "seconds", "load_average")}


def tuning_world_study(tables=TABLES, seeds=SEEDS, log=print) -> dict:
    """Every law on every mission, tuned in each world (``tables``: name -> path in the checkout, the last
    compared with the first), flown in each evaluation world."""
    tables = {name: load_table(path) for name, path in tables.items()}
    results = {}
    for mission, (env, duration) in MISSIONS.items():
        for law in LAWS:
            entries = {name: table[BUILTIN_TUNED_TABLE[law]][mission] for name, table in tables.items()}
            row = {"mission": mission, "env": env, "law": law, "searches": {}, "flights": {}, "p_improvement": {}}
            for name, entry in entries.items():
                row["searches"][name] = search_cost(entry)
                row["flights"][name] = {w: fly(law, tables[name], env, w, seeds, duration) for w in WORLDS}
            for world in WORLDS:
                scored = [np.asarray(row["flights"][name][world]["returns"]) for name in tables]
                p, ci = paired_probability_of_improvement(scored[-1], scored[0])
                row["p_improvement"][world] = {"p": p, "ci95": ci}
            log(f"{mission:>9} {law:>18}: " + "; ".join(
                f"{name} " + ", ".join(f"{w} {row['flights'][name][w]['mean_return']:.1f}" for w in WORLDS)
                for name in tables))  # fmt: skip
            results[f"{mission}/{law}"] = row
    return results


def world_table(results: dict) -> str:
    """The Markdown table: per mission and law, each search's flights (mean return, window success) in each
    evaluation world and the paired P(last table > first) there."""
    names = list(next(iter(results.values()))["flights"])
    cells = [f"scored {name}: {world}" for world in WORLDS for name in names]
    cells += [f"P({names[-1]} > {names[0]}): {world}" for world in WORLDS]
    lines = ["| mission | law | " + " | ".join(cells) + " |", "|" + "---|" * (2 + len(cells))]
    for row in results.values():
        flights = [row["flights"][name][world] for world in WORLDS for name in names]
        text = [f"{f['mean_return']:.1f} ({f['success_window']:.0%})" for f in flights]
        p = [row["p_improvement"][w] for w in WORLDS]
        text += [f"{q['p']:.2f} [{q['ci95'][0]:.2f}, {q['ci95'][1]:.2f}]" for q in p]
        lines.append(f"| {row['mission']} | {row['law']} | " + " | ".join(text) + " |")
    return "\n".join(lines) + "\n"


def cost_table(results: dict) -> str:
    """The Markdown table of what each search cost (episodes, env steps, wall seconds at its load)."""
    lines = [
        "| mission | law | scored in | episodes | env steps | wall (s) | load (1 min) at start, end |",
        "|---|---|---|---|---|---|---|",
    ]
    for row in results.values():
        for name, cost in row["searches"].items():
            load = cost["load_average"]
            load = "-" if load is None else ", ".join(f"{x:.1f}" for x in np.atleast_1d(load))
            lines.append(f"| {row['mission']} | {row['law']} | {name} | {cost['episodes']} | {cost['env_steps']:,} | "
                         f"{cost['seconds']:.0f} | {load} |")  # fmt: skip
    return "\n".join(lines) + "\n"


def write_tuning_world(results: dict, out: str | Path, seeds=SEEDS, tables=TABLES) -> None:
    """``tuning_world.json`` and ``tuning_world.md`` under ``out`` (``tables``: the study's, recorded)."""
    out = Path(out)
    record = {"tables": tables, "worlds": list(WORLDS), "results": results, "provenance": provenance(list(seeds))}
    write_json_atomic(out / "tuning_world.json", record)
    note = ("# The tuning world: gains scored nominal or in ocean-train\n\n"
            "Generated by `python scripts/tuning_world.py` (baselines/studies/tuning_world.py). Each cell: mean "
            f"return (window success) over the {len(seeds)} episodes of seeds {seeds[0]}-{seeds[-1]}; P: the paired "
            "probability that the gains scored in ocean-train return more than those scored nominal on an "
            "episode, with its 95 % bootstrap CI (docs/statistics.md). Attitude: its first 60 s.\n\n")  # fmt: skip
    write_atomic(
        out / "tuning_world.md", note + world_table(results) + "\nWhat each search cost:\n\n" + cost_table(results)
    )


def study_main(argv, description: str, out: str, study, write) -> int:
    """A study's command line: ``--out`` (default ``out``) and ``--episodes`` (the first that many of
    :data:`SEEDS`); runs ``study(seeds=...)`` and ``write(results, out, seeds)``. The exit code: 2, with the
    error printed, for a count below 1."""
    parser = argparse.ArgumentParser(description=description, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", default=out)
    parser.add_argument("--episodes", type=int, default=len(SEEDS), help=f"episodes per world (default {len(SEEDS)})")
    args = parser.parse_args(argv)
    if args.episodes < 1:
        print(f"{parser.prog}: error: --episodes must be >= 1, got {args.episodes}", file=sys.stderr)
        return 2
    seeds = list(range(SEEDS[0], SEEDS[0] + args.episodes))
    write(study(seeds=seeds), args.out, seeds)
    print(f"JSON and table in {args.out}")
    return 0


def main(argv=None) -> int:
    """The command line (``python scripts/tuning_world.py --help``); the exit code."""
    return study_main(argv, __doc__, "docs/results/tuning_world", tuning_world_study, write_tuning_world)
