"""docs/thrusters.md Section 10's table is the `thrusters` sweep's published summary
(docs/results/edition2/thrusters/summary.json): every cell recomputed from the JSON, so the page cannot
drift from the data (the same numbers as docs/edition2.md's generated tables)."""

import json
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
SUMMARY = ROOT / "docs" / "results" / "edition2" / "thrusters" / "summary.json"
ENVS = ("AUVHeave-v0", "BlueROV2Heave-v0", "AUVSurvey-v0", "BlueROV2Survey-v0")
POLICIES = {
    "geometric-tuned+alloc": "geometric-tuned+alloc",
    "geometric-integral+alloc": "geometric-integral+alloc",
    "pid+alloc": "pid+alloc",
    "geometric+alloc": "geometric+alloc (thesis gains)",
    "nmpc+alloc": "nmpc+alloc (the wrench NMPC, default settings)",
    "ppo-thrusters": "PPO on thrusters, trained nominal",
    "ppo-thrusters [thruster-failure]": "PPO on thrusters, trained with failures",
    "ppo-residual-thrusters": "residual PPO on the allocated law, trained nominal",
    "ppo-residual-thrusters [thruster-failure]": "residual PPO, trained with failures",
}


def _cell(entries, env_id, policy) -> str:
    """'nominal (success) -> failure (success)': mean return and the final-window success rate."""
    parts = []
    for world in ("nominal", "thruster-failure"):
        (entry,) = [e for e in entries if (e["env"], e["world"], e["policy"]) == (env_id, world, policy)]
        success = 100 * np.mean(entry["episode_success_window"])
        parts.append(f"{entry['mean_return']:.1f} ({success:.0f} %)")
    return " -> ".join(parts)


def failure_table() -> str:
    """The Markdown table of Section 10, from the summary."""
    entries = json.loads(SUMMARY.read_text())["entries"]
    lines = ["| policy | ODIN heave | BlueROV2 Heavy heave | ODIN survey | BlueROV2 Heavy survey |",
             "|---|---|---|---|---|"]  # fmt: skip
    for policy, label in POLICIES.items():
        lines.append(f"| {label} | " + " | ".join(_cell(entries, env_id, policy) for env_id in ENVS) + " |")
    return "\n".join(lines)


def test_section_10_shows_the_published_table():
    assert failure_table() in (ROOT / "docs" / "thrusters.md").read_text()


if __name__ == "__main__":
    print(failure_table())
