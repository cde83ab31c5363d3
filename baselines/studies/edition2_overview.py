"""The second edition at a glance: on every task and evaluation world of the published sweeps, the best
controller against the best learned policy, on their paired episodes (docs/edition2.md, "Overview").

"Best" is the highest mean return over the 50 paired episodes (for an agent group, over its training
seeds too); P(learned > controller) is the paired probability of improvement with its 95 % two-stage
bootstrap CI (docs/statistics.md). Each row reads one sweep's summary only, so a policy is compared with
what that sweep ran beside it, on the same episodes.
"""

from __future__ import annotations

import numpy as np

from ..harness.aggregates import paired_probability_of_improvement


def best_rows(summaries: dict) -> list[dict]:
    """One row per (sweep, env, evaluation world) holding both kinds of policy: the best controller and the
    best learned policy (mean return), their success rates and P(learned > controller)."""
    rows = []
    for name, summary in summaries.items():
        entries = [e for e in summary["entries"] if e.get("two_stage")]
        for env, world in sorted({(e["env"], e["world"]) for e in entries}):
            here = [e for e in entries if (e["env"], e["world"]) == (env, world)]
            controllers = [e for e in here if e["algo"] is None]
            learned = [e for e in here if e["algo"] is not None]
            if not controllers or not learned:
                continue
            best_c = max(controllers, key=lambda e: e["two_stage"]["mean_return"])
            best_l = max(learned, key=lambda e: e["two_stage"]["mean_return"])
            p, ci = paired_probability_of_improvement(
                np.asarray(best_l["episode_returns"]), np.asarray(best_c["episode_returns"])
            )
            rows.append({"sweep": name, "env": env, "world": world,
                         "controller": best_c["policy"], "controller_stats": best_c["two_stage"],
                         "learned": best_l["policy"], "learned_stats": best_l["two_stage"],
                         "p_improvement": p, "ci95_p_improvement": ci})  # fmt: skip
    return rows


def _cell(name: str, stats: dict) -> str:
    """A policy's table cell: its name, mean return and final-window success rate."""
    success = stats.get("success_window_rate")
    return f"{name}: {stats['mean_return']:.1f}" + ("" if success is None else f" ({100 * success:.0f} %)")


def overview_table(rows: list[dict]) -> str:
    """:func:`best_rows` as a markdown table (mean return, final-window success in brackets)."""
    lines = ["| sweep | env | world | best controller | best learned policy | P(learned > controller) [95% CI] |",
             "|---|---|---|---|---|---|"]  # fmt: skip
    for r in rows:
        low, high = r["ci95_p_improvement"]
        controller, learned = _cell(r["controller"], r["controller_stats"]), _cell(r["learned"], r["learned_stats"])
        p = f"{r['p_improvement']:.2f} [{low:.2f}, {high:.2f}]"
        lines.append(f"| {r['sweep']} | {r['env']} | {r['world']} | {controller} | {learned} | {p} |")
    return "\n".join(lines)
