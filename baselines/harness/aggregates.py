"""Aggregates over missions of a sweep's summary entries, computed with rliable (Agarwal et al., 2021).

Returns are not comparable across missions (episodes last 160 to 1,200 steps), so each agent's mean
return on a mission is first normalised by two controllers evaluated on the same seeds:

    score = (R - R_open-loop) / (R_geometric-tuned - R_open-loop)

0 is the feed-forward open loop, 1 the CEM-tuned geometric law. Over the (training seeds x missions)
score matrix of each group of agents, rliable gives the IQM, the mean, the optimality gap (the mean
shortfall below 1, the tuned law) and the probability of improvement P(agent > geometric-tuned)
(Mann-Whitney, averaged over missions), each with a 95 % stratified-bootstrap confidence interval
(resampling training seeds within each mission). A controller is one deterministic run per mission: its
row has point values and no interval.

Policies need not cover the same missions (residual agents skip the attitude mission), and an aggregate
is only comparable across policies over the same missions. So each evaluation world has one table per
mission set that some policy covers (:func:`mission_sets`), over the policies that cover all of it:
here all four missions (the direct agents and the controllers) and the three SE(3) missions (every
policy).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

FLOOR = "open-loop"
"""The controller whose normalised score is 0."""
REFERENCE = "geometric-tuned"
"""The controller whose normalised score is 1, and the baseline of the probability of improvement."""
STATISTICS = ("iqm", "mean", "optimality_gap", "p_improvement")
"""The aggregate statistics, in the order of the tables' columns."""


def _controller_returns(entries: list[dict], world: str, name: str) -> dict:
    """{env: mean return over the evaluation episodes} of controller ``name`` in ``world``."""
    return {e["env"]: e["mean_return"] for e in entries if e["world"] == world and e["algo"] is None
            and e["policy"] == name}  # fmt: skip


def _normalisable(entries: list[dict], world: str) -> dict:
    """{policy label: {env: entry}} in ``world`` on the missions where both normalising controllers ran."""
    floor, ref = _controller_returns(entries, world, FLOOR), _controller_returns(entries, world, REFERENCE)
    groups: dict = {}
    for e in entries:
        if e["world"] == world and e["env"] in floor and e["env"] in ref and ref[e["env"]] != floor[e["env"]]:
            groups.setdefault(e["policy"], {})[e["env"]] = e
    return groups


def mission_sets(entries: list[dict], world: str) -> list[list[str]]:
    """The mission sets aggregated in ``world``: every set of missions some policy covers exactly (a
    group still running on some missions adds its own), largest first; each is aggregated over the
    policies that cover all of it."""
    covered = {frozenset(by_env) for by_env in _normalisable(entries, world).values()}
    return [sorted(m) for m in sorted(covered, key=lambda m: (-len(m), sorted(m)))]


def score_matrices(entries: list[dict], world: str, missions=None) -> dict:
    """{policy label: (missions, seeds, (seeds, missions) normalised scores)} in evaluation ``world``, over
    the missions where the policy and both normalising controllers were evaluated (with ``missions``: over
    exactly those, for the policies that cover them all); agents keep the training seeds present on all of
    those missions, controllers are one run."""
    floor, ref = _controller_returns(entries, world, FLOOR), _controller_returns(entries, world, REFERENCE)
    groups = _normalisable(entries, world)
    if missions is not None:
        groups = {label: {env: by_env[env] for env in missions} for label, by_env in groups.items()
                  if set(missions) <= set(by_env)}  # fmt: skip
    out = {}
    for label, by_env in groups.items():
        envs = sorted(by_env)
        seeds = sorted(set.intersection(*(set(by_env[env]["train_seeds"] or [0]) for env in envs)))
        if not seeds:
            continue
        columns = []
        for env in envs:
            e = by_env[env]
            per_seed = dict(zip(e["train_seeds"] or [0], e["per_seed_return"], strict=True))
            returns = np.array([per_seed[s] for s in seeds])
            columns.append((returns - floor[env]) / (ref[env] - floor[env]))
        out[label] = (envs, seeds if by_env[envs[0]]["train_seeds"] else None, np.stack(columns, axis=1))
    return out


def _statistics(scores: np.ndarray) -> np.ndarray:
    """IQM, mean, optimality gap (below 1) and P(scores > the reference's 1) of a (runs, missions) matrix."""
    from rliable import metrics

    reference = np.ones((1, scores.shape[1]))
    return np.array([metrics.aggregate_iqm(scores), metrics.aggregate_mean(scores),
                     metrics.aggregate_optimality_gap(scores, 1.0),
                     metrics.probability_of_improvement(scores, reference)])  # fmt: skip


def _bootstrap(rly, label: str, scores: np.ndarray, reps: int) -> np.ndarray:
    """rliable's 95 % stratified-bootstrap intervals (2, statistics) of ``scores``, reproducible: rliable
    also draws from NumPy's global RNG (its ``random_state`` does not cover every draw), so that is seeded
    here and restored after."""
    state = np.random.get_state()  # noqa: NPY002
    np.random.seed(0)  # noqa: NPY002
    try:
        _, intervals = rly.get_interval_estimates({label: scores}, _statistics, reps=reps,
                                                  random_state=np.random.RandomState(0))  # fmt: skip
    finally:
        np.random.set_state(state)  # noqa: NPY002
    return intervals[label]


def mission_aggregates(entries: list[dict], reps: int = 2000) -> dict:
    """The aggregates over missions of every policy in every evaluation world (see the module docstring);
    empty ``rows`` when the normalising controllers were not evaluated."""
    from rliable import library as rly

    rows = []
    for world, missions in ((w, m) for w in sorted({e["world"] for e in entries}) for m in mission_sets(entries, w)):
        meta = {e["policy"]: e for e in entries if e["world"] == world}
        for label, (envs, seeds, scores) in score_matrices(entries, world, missions).items():
            point = _statistics(scores)
            ci = None
            if seeds is not None and len(seeds) > 1:
                ci = _bootstrap(rly, label, scores, reps)  # (2, statistics)
            e = meta[label]
            row = {"world": world, "policy": label, "algo": e["algo"], "mode": e["mode"],
                   "train_world": e["train_world"], "missions": envs, "train_seeds": seeds}  # fmt: skip
            for i, name in enumerate(STATISTICS):
                row[name] = float(point[i])
                row[f"ci95_{name}"] = None if ci is None else [float(ci[0, i]), float(ci[1, i])]
            rows.append(row)
    return {"floor": FLOOR, "reference": REFERENCE, "score": f"(R - R_{FLOOR}) / (R_{REFERENCE} - R_{FLOOR})",
            "bootstrap": {"reps": reps, "method": "percentile", "confidence": 0.95, "over": "training seeds"},
            "rows": rows}  # fmt: skip


def aggregates_tables(aggregates: dict) -> str:
    """Markdown tables of :func:`mission_aggregates`, one per evaluation world and mission set."""
    blocks = []
    for world, missions in _tables(aggregates):
        lines = [
            f"### Aggregates over {len(missions)} missions, evaluation world `{world}`", "",
            f"Missions: {', '.join(missions)}.", "",
            f"Normalised score {aggregates['score']}; P(improvement) is over `{aggregates['reference']}`.", "",
            "| policy | seeds | IQM [95% CI] | mean [95% CI] | optimality gap [95% CI] "
            f"| P(improvement over {aggregates['reference']}) [95% CI] |",
            "|---|---|---|---|---|---|",
        ]  # fmt: skip
        for r in (r for r in aggregates["rows"] if (r["world"], r["missions"]) == (world, missions)):
            cells = []
            for name in STATISTICS:
                ci = r[f"ci95_{name}"]
                cells.append(f"{r[name]:.2f}" + (f" [{ci[0]:.2f}, {ci[1]:.2f}]" if ci else ""))
            seeds = len(r["train_seeds"]) if r["train_seeds"] else "-"
            lines.append(f"| {r['policy']} | {seeds} | " + " | ".join(cells) + " |")
        blocks.append("\n".join(lines))
    return "\n\n".join(blocks) + "\n"


def _tables(aggregates: dict) -> list[tuple[str, list[str]]]:
    """The (world, missions) of the aggregates' tables, in the rows' order."""
    seen = []
    for r in aggregates["rows"]:
        if (r["world"], r["missions"]) not in seen:
            seen.append((r["world"], r["missions"]))
    return seen


def plot_aggregates(aggregates: dict, out: Path) -> list[str]:
    """One figure per evaluation world and mission set: each statistic's point and 95 % CI per policy
    (rliable's interval plot, drawn here with matplotlib alone); names relative to ``out``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ..io import save_figure_atomic

    titles = {"iqm": "IQM", "mean": "mean", "optimality_gap": "optimality gap",
              "p_improvement": f"P(> {aggregates['reference']})"}  # fmt: skip
    names = []
    for world, missions in _tables(aggregates):
        rows = [r for r in aggregates["rows"] if (r["world"], r["missions"]) == (world, missions)]
        fig, axes = plt.subplots(1, len(STATISTICS), figsize=(12, 0.35 * len(rows) + 1.2), sharey=True)
        y = np.arange(len(rows))
        for ax, name in zip(axes, STATISTICS, strict=True):
            for i, r in enumerate(rows):
                ci = r[f"ci95_{name}"]
                if ci:
                    ax.plot(ci, [i, i], lw=6, alpha=0.45, solid_capstyle="butt")
                ax.plot([r[name]], [i], "k|", ms=12)
            ax.set_title(titles[name], fontsize=9)
            ax.grid(True, axis="x", alpha=0.3)
        axes[0].set_yticks(y, [r["policy"] for r in rows], fontsize=8)
        fig.suptitle(f"normalised score over {len(missions)} missions, evaluation world {world} (95% "
                     f"stratified-bootstrap CI)", fontsize=9)  # fmt: skip
        fig.tight_layout()
        name = f"figures/aggregates_{world}_{len(missions)}_missions.png"
        save_figure_atomic(fig, out / name, dpi=110)
        plt.close(fig)
        names.append(name)
    return names
