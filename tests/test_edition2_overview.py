"""The second edition's overview (baselines/studies/edition2_overview.py): per task and world, the best
controller against the best learned policy, on synthetic summaries, and the published page showing the
overview of the published summaries."""

import json

import numpy as np
import pytest

from baselines.harness.aggregates import two_stage_estimates
from baselines.studies import REPO_ROOT
from baselines.studies.edition2_overview import best_rows, overview_table


def _entry(policy, algo, returns, env="AUVHeave-v0", world="nominal"):
    returns = np.atleast_2d(returns)
    return {"env": env, "world": world, "policy": policy, "algo": algo, "episode_returns": returns.tolist(),
            "two_stage": two_stage_estimates(returns, np.ones_like(returns))}  # fmt: skip


def test_the_best_of_each_kind_and_their_paired_probability():
    rng = np.random.default_rng(0)
    base = rng.normal(100.0, 10.0, size=20)  # the episodes' difficulty, shared by every policy
    entries = [
        _entry("pid", None, base - 5.0),
        _entry("geometric-tuned", None, base),
        _entry("ppo", "ppo", base[None] + 1.0 + rng.normal(0.0, 0.1, size=(5, 20))),  # above on every episode
        _entry("ppo-residual", "ppo", base[None] - 3.0 + rng.normal(0.0, 0.1, size=(5, 20))),
        _entry("geometric", None, base, env="AUVSurge-v0"),  # no learned policy on surge: no row
    ]
    (row,) = best_rows({"demo": {"entries": entries}})
    assert (row["sweep"], row["env"], row["world"]) == ("demo", "AUVHeave-v0", "nominal")
    assert (row["controller"], row["learned"]) == ("geometric-tuned", "ppo")
    assert row["p_improvement"] == pytest.approx(1.0) and row["ci95_p_improvement"] == pytest.approx([1.0, 1.0])
    text = overview_table([row])
    assert text.count("\n") == 2
    assert f"| demo | AUVHeave-v0 | nominal | geometric-tuned: {base.mean():.1f} (100 %) | ppo: " in text
    assert text.endswith("| 1.00 [1.00, 1.00] |")


def test_the_page_shows_the_overview_of_the_published_sweeps():
    from baselines.studies.publish_edition2 import RESULTS, spec_names

    summaries = {name: json.loads((RESULTS / name / "summary.json").read_text())
                 for name in spec_names() if (RESULTS / name / "summary.json").exists()}  # fmt: skip
    assert overview_table(best_rows(summaries)) in (REPO_ROOT / "docs" / "edition2.md").read_text()
