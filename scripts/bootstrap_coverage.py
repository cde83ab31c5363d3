"""Coverage of the second edition's two-stage bootstrap intervals on synthetic crossed data (docs/statistics.md).

    python scripts/bootstrap_coverage.py      # ~5 min on 2 cores; writes docs/results/statistics/coverage.json

Each data set is a policy X of n runs x 50 seeds, R = 1 + a_i + b_e + eps_ie (all standard normal), and a
policy Y of n runs on the same seeds, R = c_j + b_e + eps'_je (the same seed effects b_e: paired). The truths
are the mean 1 and P(X > Y) = Phi(1 / 2) (X - Y = 1 + a_i - c_j + eps - eps', variance 4); a controller is
one run of X with no run effect. The coverage is the fraction of data sets whose 95 % interval (1,000
resamples) contains the truth; its binomial standard deviation over 400 sets is about 1 point.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
from scipy.stats import norm

from baselines.harness import aggregates as agg
from baselines.io import provenance, write_json_atomic

OUT = Path(__file__).resolve().parents[1] / "docs" / "results" / "statistics" / "coverage.json"
SETS, SEEDS, REPS = 400, 50, 1000
RUNS = (1, 5, 10, 20)
"""Runs per policy; 1 is a controller (no run effect: only its seeds vary)."""


def main() -> None:
    """Measure and write the coverage of the mean's and the paired P's intervals for each number of runs."""
    start, rows = time.time(), []
    truth_poi = float(norm.cdf(1.0 / 2.0))
    for runs in RUNS:
        rng = np.random.default_rng(runs)
        covered = {"mean": 0, "p_improvement": 0}
        run_sd = 0.0 if runs == 1 else 1.0
        for k in range(SETS):
            b = rng.normal(size=(1, SEEDS))
            x = 1.0 + run_sd * rng.normal(size=(runs, 1)) + b + rng.normal(size=(runs, SEEDS))
            y = run_sd * rng.normal(size=(runs, 1)) + b + rng.normal(size=(runs, SEEDS))
            low, high = agg.two_stage_ci(agg.mean_of_runs, x, reps=REPS, seed=k)[1]
            covered["mean"] += low <= 1.0 <= high
            low, high = agg.paired_probability_of_improvement(x, y, reps=REPS, seed=k)[1]
            # With one run each, X - Y = 1 + eps - eps' (variance 2): the truth is Phi(1 / sqrt 2).
            truth = truth_poi if runs > 1 else float(norm.cdf(1.0 / np.sqrt(2.0)))
            covered["p_improvement"] += low <= truth <= high
        rows.append({"runs": runs, "seeds": SEEDS, "sets": SETS, "reps": REPS,
                     **{f"coverage_{name}": count / SETS for name, count in covered.items()}})  # fmt: skip
        print(rows[-1], f"({time.time() - start:.0f} s)", flush=True)
    write_json_atomic(OUT, {"rows": rows, "wall_time_s": time.time() - start, "provenance": provenance()})


if __name__ == "__main__":
    main()
