"""The first edition's PPO attitude agents, trained on the mission's first 60 s, flown over its full 600 s.

The second edition trains PPO on the whole 600 s attitude mission (sweeps/edition2/attitude-full.yml);
this script answers the obvious counter-question: would an agent trained on the short episode simply
carry on? Each of the 5 shipped agents (agents/ppo/direct/AUVAttitude-v0/seed*) flies the registered
600 s episode (the env's own phase field, t / 600 s) from the evaluation seeds, deterministic, nominal
world. Writes docs/results/edition2/attitude-full/extrapolated_60s.json (atomically) and prints a line
per agent. Two episodes of an agent took 7 s here once the machine was free, 4-5 minutes at load 8.

    python scripts/attitude_full_extrapolation.py --episodes 2
"""

import argparse
import time
from pathlib import Path

from baselines.harness.specs import evaluate_spec
from baselines.io import write_json_atomic

ROOT = Path(__file__).resolve().parents[1]
AGENTS = "agents/ppo/direct/AUVAttitude-v0/seed{}"
OUT = ROOT / "docs" / "results" / "edition2" / "attitude-full" / "extrapolated_60s.json"
METRICS = ("return", "rms_attitude_error", "final_attitude_error", "success_window_rate")


def main(argv=None) -> int:
    """Fly every shipped seed over the full mission and write their summaries."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--episodes", type=int, default=2, help="evaluation episodes per agent (seeds 1000...)")
    parser.add_argument("--out", type=Path, default=OUT, help="JSON output")
    args = parser.parse_args(argv)
    if args.episodes < 1:
        parser.error(f"--episodes must be a positive integer, got {args.episodes}")
    seeds = list(range(1000, 1000 + args.episodes))
    results = {}
    for seed in range(5):
        started = time.time()
        spec = f"ppo-60s=ppo:{ROOT / AGENTS.format(seed)}"
        summary = evaluate_spec(spec, "AUVAttitude-v0", seeds=seeds, extra_options={"duration": 600.0})["summary"]
        row = {k: summary[k]["mean"] if isinstance(summary[k], dict) else summary[k] for k in METRICS}
        results[f"seed{seed}"] = row
        print(f"seed {seed}: " + ", ".join(f"{k} {v:.4g}" for k, v in row.items())
              + f" ({time.time() - started:.0f} s)", flush=True)  # fmt: skip
    write_json_atomic(args.out, {"env": "AUVAttitude-v0", "duration_s": 600.0, "evaluation_seeds": seeds,
                                 "agents": AGENTS.format("*"), "per_agent": results})  # fmt: skip
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
