"""Held-out comparison of tuned gain tables: every controller with each table's gains on the evaluation seeds.

For each mission and controller, the untuned law (the geometric law's thesis gains, PID's defaults, the
integral law's thesis gains without integral action: what each starts from or falls back to) and the
gains of each table named, evaluated on ``baselines.harness.evaluation.DEFAULT_EVAL_SEEDS`` (1000-1019,
never seen by a tuner) in the env the gains were tuned on (``baselines.harness.tuning.tuning_env_id``: the
BlueROV2 ids through the allocator; the attitude mission on its first 60 s). Writes the JSON atomically
and prints a markdown table (docs/tuning.md and docs/thrusters.md quote it).

  python scripts/heldout_tuned_gains.py --vehicle odin \
      --table cem=auv_gym/tuned_gains.json --table optuna=sweeps/edition2/tuned_gains.json \
      --out sweeps/edition2/heldout_odin.json
  python scripts/heldout_tuned_gains.py --vehicle bluerov2-heavy \
      --table odin-cem=auv_gym/tuned_gains.json@odin --table optuna=auv_gym/tuned_gains.json \
      --out sweeps/edition2/heldout_bluerov2.json
"""

from __future__ import annotations

import argparse
import json
import os
import time

from auv_gym.control import GeometricGains, tuned_key, vehicle_table
from auv_gym.envs.registry import make_core
from baselines.harness.evaluation import DEFAULT_EVAL_SEEDS, run_episodes
from baselines.harness.tuning import CONTROLLERS, MISSION_ENV_OPTIONS, TUNABLE_MISSIONS, make_controller, tuning_env_id
from baselines.io import provenance, write_json_atomic
from baselines.policies.geometric_integral import GeometricIntegralGains
from baselines.policies.pid import PIDGains

BUDGET_KEYS = ("method", "evaluations", "train_seeds", "trials", "seeds_per_trial", "episodes", "env_steps",
               "episode_steps", "seconds", "load_average")  # fmt: skip
"""What a tuned entry says of its search, copied beside its held-out scores."""

GAINS_CLASS = {"geometric": GeometricGains, "pid": PIDGains, "geometric-integral": GeometricIntegralGains}


def untuned_gains(controller: str, mission: str):
    """The gains a controller has without tuning (its search's reference point)."""
    if controller == "pid":
        return PIDGains()
    thesis = GeometricGains.thesis(mission)
    return thesis if controller == "geometric" else GeometricIntegralGains.from_geometric(thesis)


def evaluate(controller: str, mission: str, vehicle: str, gains, seeds) -> dict:
    """Mean return, RMS position and attitude errors (means over the episodes) and successes."""
    env_id = tuning_env_id(mission, vehicle)
    options = dict(MISSION_ENV_OPTIONS.get(mission, {}))
    core = make_core(env_id, **options)
    run = run_episodes(make_controller(controller, core, gains), env_id, seeds, options or None)
    return {"env": env_id, "return": float(run["return"].mean()), "return_std": float(run["return"].std(ddof=1)),
            "rms_position_error": float(run["rms_position_error"].mean()),
            "rms_attitude_error": float(run["rms_attitude_error"].mean()),
            "success": int(run["success"].sum()), "episodes": len(seeds),
            "returns": run["return"].tolist()}  # fmt: skip


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--vehicle", default="odin")
    parser.add_argument("--table", action="append", required=True,
                        help="LABEL=PATH[@VEHICLE] of a tuned-gains file (VEHICLE: whose entries to read, by "
                        "default --vehicle's: odin-cem=auv_gym/tuned_gains.json@odin flies ODIN's gains)")  # fmt: skip
    parser.add_argument("--controllers", default=",".join(CONTROLLERS))
    parser.add_argument("--missions", default=",".join(TUNABLE_MISSIONS))
    parser.add_argument("--out", required=True, help="the JSON to write")
    args = parser.parse_args(argv)
    tables = {}
    for item in args.table:
        label, _, path = item.partition("=")
        path, _, table_vehicle = path.partition("@")
        with open(path) as f:
            tables[label] = vehicle_table(json.load(f), table_vehicle or args.vehicle)
    seeds = list(DEFAULT_EVAL_SEEDS)
    rows, start = [], time.time()
    for controller in args.controllers.split(","):
        for mission in args.missions.split(","):
            row = {
                "controller": controller,
                "mission": mission,
                "untuned": evaluate(controller, mission, args.vehicle, untuned_gains(controller, mission), seeds),
            }
            for label, table in tables.items():
                entry = table.get(controller, {}).get(tuned_key(controller, mission))
                if entry is not None:
                    gains = GAINS_CLASS[controller](**entry["gains"])
                    row[label] = evaluate(controller, mission, args.vehicle, gains, seeds)
                    row[label]["budget"] = {k: entry.get(k) for k in BUDGET_KEYS}
            rows.append(row)
            print(markdown_row(row, list(tables)), flush=True)
    named = dict(t.split("=", 1) for t in args.table)
    write_json_atomic(args.out, {"vehicle": args.vehicle, "seeds": seeds, "tables": named, "rows": rows,
                                 "seconds": time.time() - start, "load_average": os.getloadavg(),
                                 "provenance": provenance(seeds)})  # fmt: skip


def markdown_row(row: dict, labels: list) -> str:
    """``| controller | mission | return (RMS pos m / att rad) of each column |``."""
    cells = []
    for label in ["untuned", *labels]:
        r = row.get(label)
        cells.append("-" if r is None else f"{r['return']:.1f} ({r['rms_position_error']:.3f} / "
                                           f"{r['rms_attitude_error']:.3f})")  # fmt: skip
    return f"| {row['controller']} | {row['mission']} | " + " | ".join(cells) + " |"


if __name__ == "__main__":
    main()
