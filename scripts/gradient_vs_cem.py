"""The geometric gains tuned by gradient (the JAX twin) against the cross-entropy search, at equal env steps.

For each mission: the cross-entropy search of baselines/harness/tuning.py (``iterations`` x
``population`` candidates on the 8 training seeds) and the gradient tuner of
baselines/harness/gradient_tuning.py at the same number of episodes; then both gain sets, and the
thesis', evaluated on the 20 fixed evaluation seeds (never seen by either) in the Gymnasium env
(numba physics). Writes runs/jax/gradient_vs_cem.json (atomically, after each mission) and prints a
Markdown table, with the machine's load.

Resumable: a mission already in the output at the same budget is skipped (``--force`` reruns it), and
the search's result is written before the gradient tuner starts, so a run stopped there resumes from it.

Usage: python scripts/gradient_vs_cem.py [--missions heave] [--iterations 16] [--population 16] [--force]
(heave: about 2 minutes for the search and 3-6 minutes for the gradient on 2 shared cores; the other
missions' episodes are 4-8 times longer; needs the jax extra)
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path

from auv_gym.control import GeometricGains
from auv_gym.envs.registry import ENV_IDS
from baselines.harness.evaluation import DEFAULT_EVAL_SEEDS
from baselines.harness.gradient_tuning import tune_gradient
from baselines.harness.tuning import MISSION_ENV_OPTIONS, mean_return, tune_mission
from baselines.io import write_atomic
from baselines.policies.geometric import GeometricController


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--missions", default="heave", help="comma-separated (default heave)")
    parser.add_argument("--iterations", type=int, default=16, help="CEM iterations (default 16)")
    parser.add_argument("--population", type=int, default=16, help="CEM candidates per iteration (default 16)")
    parser.add_argument("--out", default="runs/jax/gradient_vs_cem.json")
    parser.add_argument("--force", action="store_true", help="rerun missions already in the output")
    args = parser.parse_args(argv)
    out = Path(args.out)
    table = json.loads(out.read_text()) if out.exists() else {}
    partial_path = out.with_name(out.stem + "_partial.json")  # the searches whose gradient run is not done yet
    partial = json.loads(partial_path.read_text()) if partial_path.exists() else {}
    budget = {"iterations": args.iterations, "population": args.population}
    rows = []
    for mission in args.missions.split(","):
        done = table.get(mission)
        if done is not None and not args.force and done.get("budget", DEFAULT_BUDGET) == budget:
            print(f"{mission}: already in {out} at this budget (--force reruns it)", flush=True)
            rows.append((mission, done))
            continue
        load_before = os.getloadavg()
        cem = partial.get(mission) if not args.force else None
        if cem is None or cem["budget"] != budget:
            cem = tune_mission(mission, "geometric", iterations=args.iterations, population=args.population)
            cem = {k: cem[k] for k in CEM_KEYS} | {"budget": budget}
            partial[mission] = cem
            write_atomic(partial_path, json.dumps(partial, indent=2) + "\n")
        gradient = tune_gradient(mission, cem_iterations=args.iterations, cem_population=args.population)
        entry = {
            "cem": {k: cem[k] for k in ("gains", "train_mean_return", "start_mean_return", "evaluations", "seconds")},
            "gradient": {
                k: gradient[k]
                for k in (
                    "gains",
                    "train_mean_return",
                    "start_mean_return",
                    "episodes",
                    "env_steps",
                    "iterations",
                    "batch",
                    "seconds",
                )
            },  # fmt: skip
            "eval_mean_return": {
                "thesis": evaluate(mission, GeometricGains.thesis(get_gain_set(mission))),
                "cem": evaluate(mission, GeometricGains(**cem["gains"])),
                "gradient": evaluate(mission, GeometricGains(**gradient["gains"])),
            },  # fmt: skip
            "load_average": {"before": load_before, "after": os.getloadavg()},
            "budget": budget,
        }
        entry["cem"]["episodes"] = cem["evaluations"] * len(cem["train_seeds"])
        entry["cem"]["env_steps"] = entry["cem"]["episodes"] * cem["episode_steps"]
        table[mission] = entry
        write_atomic(out, json.dumps(table, indent=2) + "\n")
        print(f"{mission}: written to {out}", flush=True)
        rows.append((mission, entry))
    print("| mission | method | episodes | env steps | train return | eval return (20 seeds) | seconds |")
    print("|---|---|---|---|---|---|---|")
    for mission, e in rows:
        print(f"| {mission} | thesis gains | - | - | {e['cem']['start_mean_return']:.2f} | "
              f"{e['eval_mean_return']['thesis']:.2f} | - |")  # fmt: skip
        for method in ("cem", "gradient"):
            m = e[method]
            print(f"| {mission} | {method} | {m['episodes']} | {m['env_steps']:,} | {m['train_mean_return']:.2f} | "
                  f"{e['eval_mean_return'][method]:.2f} | {m['seconds']:.0f} |")  # fmt: skip
        print(f"load average (1, 5, 15 min) before {e['load_average']['before']}, after {e['load_average']['after']}")


DEFAULT_BUDGET = {"iterations": 16, "population": 16}
"""The budget of an entry written before entries recorded theirs (heave's first run)."""

CEM_KEYS = ("gains", "train_mean_return", "start_mean_return", "evaluations", "seconds", "train_seeds",
            "episode_steps")  # fmt: skip
"""The fields of the search's result that the table reads (kept in the partial file)."""


def evaluate(mission: str, gains: GeometricGains) -> float:
    """The mean return of the law with ``gains`` on the 20 evaluation seeds (Gymnasium env, numba physics)."""
    options = MISSION_ENV_OPTIONS.get(mission) or None
    return mean_return(GeometricController(mission, gains=gains), ENV_IDS[mission], DEFAULT_EVAL_SEEDS, options)


def get_gain_set(mission: str) -> str:
    """The thesis gain set a mission uses (surge and survey share one)."""
    from auv_gym.missions import get_mission

    return get_mission(mission).gains


if __name__ == "__main__":
    main()
