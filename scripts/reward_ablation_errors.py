"""The reward ablation's tracking errors: PPO on AUVSurvey-v0 with the default reward and with attitude
weighted as position, per training seed, on the same 50 evaluation seeds.

Returns under two rewards are not comparable; the errors and the success rates are. The default-reward
agents are the first edition's (agents/ppo/direct/AUVSurvey-v0), the ablated ones the second edition's
`reward-ablation` sweep (agents/edition2/reward-ablation). Each agent flies seeds 1000-1049, nominal
world, deterministic. Writes docs/results/edition2/reward-ablation/errors.json (atomically); 24 s
here at load 2.

    python scripts/reward_ablation_errors.py
"""

import argparse
import glob
from pathlib import Path

from baselines.harness.specs import evaluate_spec
from baselines.io import write_json_atomic

ROOT = Path(__file__).resolve().parents[1]
AGENTS = {
    "default reward (first edition)": "agents/ppo/direct/AUVSurvey-v0/seed*",
    "attitude weighted as position": "agents/edition2/reward-ablation/ppo/direct/AUVSurvey-v0/nominal/seed*",
}
METRICS = ("rms_position_error", "rms_attitude_error", "final_position_error", "final_attitude_error",
           "success_rate", "success_window_rate")  # fmt: skip
OUT = ROOT / "docs" / "results" / "edition2" / "reward-ablation" / "errors.json"


def main(argv=None) -> int:
    """Evaluate both groups of agents and write their per-seed summaries."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=OUT, help="JSON output")
    args = parser.parse_args(argv)
    seeds = list(range(1000, 1050))
    groups = {}
    for label, pattern in AGENTS.items():
        paths = sorted(glob.glob(str(ROOT / pattern)))
        if not paths:
            raise SystemExit(f"no agents match {pattern}")
        rows = []
        for path in paths:
            summary = evaluate_spec(f"ppo:{path}", "AUVSurvey-v0", seeds=seeds)["summary"]
            rows.append({k: summary[k]["mean"] if isinstance(summary[k], dict) else summary[k] for k in METRICS})
        groups[label] = {"agents": pattern, "per_seed": rows}
        print(label, {k: [round(r[k], 3) for r in rows] for k in METRICS}, flush=True)
    write_json_atomic(args.out, {"env": "AUVSurvey-v0", "evaluation_seeds": seeds, "groups": groups})
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
