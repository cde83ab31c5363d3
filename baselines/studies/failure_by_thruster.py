"""Which thruster fails: the ``thrusters`` sweep's failure episodes split by the failed thruster's group.

In the ``thruster-failure`` world one thruster, drawn per episode, loses its thrust (docs/thrusters.md,
Section 10). Both vehicles carry four horizontal and four vertical thrusters, and losing one of either
group takes away different axes: a horizontal one surge, sway and yaw authority, a vertical one heave,
roll and pitch. This study reads each evaluation episode's draw (the episode started exactly as the
evaluation started it, :func:`~baselines.harness.evaluation.start_episodes`, not flown) and splits every
policy's published failure episodes (``docs/results/edition2/thrusters/summary.json``) by the group of the
thruster that failed: mean return and final-window success rate per group.

    python scripts/failure_by_thruster.py   # writes docs/results/edition2/thrusters/failure_by_thruster.json
"""

from __future__ import annotations

import argparse
import json

import numpy as np

from ..harness.evaluation import start_episodes
from ..harness.specs import resolve
from ..harness.sweep_spec import load_sweep
from ..harness.worlds import disturbance_options
from ..io import write_json_atomic
from . import REPO_ROOT

SWEEP = "thrusters"
WORLD = "thruster-failure"
RESULTS = REPO_ROOT / "docs" / "results" / "edition2" / SWEEP
OUT = RESULTS / "failure_by_thruster.json"
ACTION_MODES = ("thrusters", "residual-thrusters")
"""The sweep's action modes: the draws must not depend on them (checked), so one draw serves every policy."""


def thruster_groups(core) -> list[str]:
    """Each thruster's group, "vertical" (it pushes along the body's z axis) or "horizontal"."""
    return ["vertical" if abs(d[2]) > 0.9 else "horizontal" for d in core.thrusters.thrusters.directions]


def failures(env_id: str, seeds) -> list[dict]:
    """Per evaluation seed, the failed thruster, its group and the failure's onset (s), as the sweep's
    evaluation drew them: the controllers' options (through the allocator) and each learned mode's give the
    same draws (a ValueError names the mode that does not)."""
    controller = dict(resolve("pid+alloc", env_id, 0.05, None, {}).options)
    drawn = {}
    for name, options in {"controllers": controller, **{m: {"action_mode": m} for m in ACTION_MODES}}.items():
        core = start_episodes(env_id, seeds, {**options, **disturbance_options(WORLD)})
        groups = thruster_groups(core)
        drawn[name] = [{"thruster": r["thruster_failure"]["thruster"], "onset": r["thruster_failure"]["onset"],
                        "group": groups[r["thruster_failure"]["thruster"]]} for r in core.dist.reports]  # fmt: skip
    for name, draws in drawn.items():
        if draws != drawn["controllers"]:
            raise ValueError(f"{env_id}: the failure draws of action mode {name} differ from the controllers'")
    return drawn["controllers"]


def split_by_group(summary: dict, env_id: str, draws: list[dict]) -> list[dict]:
    """Per policy flown on ``env_id`` in the failure world: each thruster group's episodes (all of its runs),
    their mean return and their final-window success rate."""
    group = np.array([d["group"] for d in draws])
    rows = []
    for entry in summary["entries"]:
        if (entry["env"], entry["world"]) != (env_id, WORLD):
            continue
        returns = np.asarray(entry["episode_returns"], float)
        success = np.asarray(entry["episode_success_window"], float)
        split = {}
        for name in ("horizontal", "vertical"):
            picked = group == name
            split[name] = {"episodes": int(picked.sum()), "mean_return": float(returns[:, picked].mean()),
                           "success_window_rate": float(success[:, picked].mean())}  # fmt: skip
        rows.append({"policy": entry["policy"], "runs": len(returns), **split})
    return rows


def table(rows: list[dict], env_id: str) -> str:
    """:func:`split_by_group` as a markdown table."""
    h, v = rows[0]["horizontal"]["episodes"], rows[0]["vertical"]["episodes"]
    lines = [f"| {env_id}, a thruster fails | runs | horizontal ({h} episodes): return (success) | "
             f"vertical ({v} episodes): return (success) |", "|---|---|---|---|"]  # fmt: skip
    for r in rows:
        cells = [
            f"{r[g]['mean_return']:.1f} ({100 * r[g]['success_window_rate']:.0f} %)" for g in ("horizontal", "vertical")
        ]
        lines.append(f"| {r['policy']} | {r['runs']} | {cells[0]} | {cells[1]} |")
    return "\n".join(lines)


def main(argv=None) -> None:
    """Draw every env's failures, split the published episodes, write the JSON and print the tables."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.parse_args(argv)
    summary = json.loads((RESULTS / "summary.json").read_text())
    evaluate = load_sweep(REPO_ROOT / "sweeps" / "edition2" / f"{SWEEP}.yml").jobs[0].config["evaluate"]
    seeds = list(range(evaluate["seed"], evaluate["seed"] + evaluate["episodes"]))
    out = {}
    for env_id in dict.fromkeys(e["env"] for e in summary["entries"]):
        draws = failures(env_id, seeds)
        out[env_id] = {"seeds": seeds, "draws": draws, "policies": split_by_group(summary, env_id, draws)}
        print(table(out[env_id]["policies"], env_id))
    write_json_atomic(OUT, out)
    print(f"wrote {OUT}")
