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
from ..harness.sweep_spec import evaluation_seeds_of, load_sweep
from ..harness.worlds import disturbance_options
from ..io import write_json_atomic
from . import REPO_ROOT

SWEEP = "thrusters"
WORLD = "thruster-failure"
RESULTS = REPO_ROOT / "docs" / "results" / "edition2" / SWEEP
OUT = RESULTS / "failure_by_thruster.json"


def thruster_groups(core) -> list[str]:
    """Each thruster's group: "vertical" (it pushes along the body's z axis) or "horizontal" (in the body's
    x-y plane); a ValueError for a tilted one, which belongs to neither."""
    groups = []
    for i, direction in enumerate(core.thrusters.thrusters.directions):
        z = abs(direction[2]) / np.linalg.norm(direction)
        if 1e-6 < z < 1.0 - 1e-6:
            raise ValueError(f"thruster {i} is tilted (direction {direction}): neither horizontal nor vertical")
        groups.append("vertical" if z > 0.5 else "horizontal")
    return groups


def failures(env_id: str, seeds, modes, env_options=None) -> list[dict]:
    """Per evaluation seed, the failed thruster, its group and the failure's onset (s), as the sweep's
    evaluation drew them (with the sweep's ``env_options``): the controllers' options (through the
    allocator) and each learned action mode's of ``modes`` give the same draws (a ValueError names the mode
    that does not), so one draw serves every policy. Options alike are drawn once (the controllers' are
    the ``thrusters`` mode's)."""
    controller = dict(resolve("pid+alloc", env_id, 0.05, None, {}).options)
    drawn, seen = {}, []
    for name, options in {"controllers": controller, **{m: {"action_mode": m} for m in modes}}.items():
        if options in seen:
            continue
        seen.append(options)
        options = {**(env_options or {}), **options, **disturbance_options(WORLD)}
        core = start_episodes(env_id, seeds, options)
        groups = thruster_groups(core)
        drawn[name] = [{"thruster": r["thruster_failure"]["thruster"], "onset": r["thruster_failure"]["onset"],
                        "group": groups[r["thruster_failure"]["thruster"]]} for r in core.dist.reports]  # fmt: skip
    for name, draws in drawn.items():
        if draws != drawn["controllers"]:
            raise ValueError(f"{env_id}: the failure draws of action mode {name} differ from the controllers'")
    return drawn["controllers"]


def split_by_group(summary: dict, env_id: str, seeds, draws: list[dict]) -> list[dict]:
    """Per policy flown on ``env_id`` in the failure world: each thruster group's episodes (all of its runs),
    their mean return and their final-window success rate; ``draws`` are those of ``seeds``, which must be
    the entries' evaluation seeds (a ValueError names the policy whose are not)."""
    group = np.array([d["group"] for d in draws])
    rows = []
    for entry in summary["entries"]:
        if (entry["env"], entry["world"]) != (env_id, WORLD):
            continue
        if list(entry["eval_seeds"]) != list(seeds) or len(draws) != len(seeds):
            raise ValueError(f"{entry['policy']} on {env_id}: evaluated on other seeds than the draws'")
        returns = np.asarray(entry["episode_returns"], float)
        success = np.asarray(entry["episode_success_window"], float)
        split = {}
        for name in ("horizontal", "vertical"):
            picked = group == name
            if not picked.any():
                raise ValueError(f"{env_id}: no evaluation episode loses a {name} thruster; nothing to split")
            split[name] = {"episodes": int(picked.sum()), "mean_return": float(returns[:, picked].mean()),
                           "success_window_rate": float(success[:, picked].mean())}  # fmt: skip
        rows.append({"policy": entry["policy"], "runs": len(returns), **split})
    return rows


def sweep_envs() -> dict:
    """The sweep's envs evaluated in the failure world: env id -> (evaluation seeds, learned action modes,
    env options), from its spec."""
    envs = {}
    for job in load_sweep(REPO_ROOT / "sweeps" / "edition2" / f"{SWEEP}.yml").jobs:
        c = job.config
        if WORLD not in c["evaluate"]["worlds"]:
            continue
        seeds = evaluation_seeds_of(c["evaluate"])
        _, modes, options = envs.setdefault(c["env"], (seeds, set(), dict(c.get("env_options") or {})))
        if job.kind == "train":
            modes.add(c["mode"])
    return {env_id: (seeds, sorted(modes), options) for env_id, (seeds, modes, options) in envs.items()}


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
    out = {}
    for env_id, (seeds, modes, env_options) in sweep_envs().items():
        draws = failures(env_id, seeds, modes, env_options)
        out[env_id] = {"seeds": seeds, "draws": draws, "policies": split_by_group(summary, env_id, seeds, draws)}
        print(table(out[env_id]["policies"], env_id))
    write_json_atomic(OUT, out)
    print(f"wrote {OUT}")
