"""A sweep's results: the summary of its done jobs (``summary.json``), its results page
(``results.md``), the learning curves and the aggregates over missions, all computed with rliable
(Agarwal et al., 2021).

**Summary entries** (:func:`summary_entries`), one per env, evaluation world and policy: a group of
agents (every training seed of one algorithm, mode and training world) gets the IQM across training
seeds of each agent's mean over the evaluation episodes, with a 95 % stratified-bootstrap CI over
training seeds (:func:`iqm_ci`); a controller (one deterministic run) the mean over episodes, with a
bootstrap CI over episodes. :func:`aggregate` writes them, the tables and the figures.

**Aggregates over missions** (:func:`mission_aggregates`). Returns are not comparable across missions
(episodes last 160 to 1,200 steps), so each agent's mean return on a mission is first normalised by two
controllers evaluated on the same seeds:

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

import contextlib
import json
from pathlib import Path

import numpy as np

from auv_gym.envs.registry import mission_for

from ..io import provenance, save_figure_atomic, write_atomic, write_json_atomic
from .sweep_spec import MARKER, Job, Sweep, config_hash, job_status

BOOTSTRAP_REPS = 2000
"""Bootstrap resamples of every confidence interval (rliable's stratified bootstrap, percentile)."""
SUMMARY_METRICS = ("return", "rms_position_error", "rms_attitude_error")
"""The metrics of which a summary entry holds per-seed values, IQM and CI."""
FLOOR = "open-loop"
"""The controller whose normalised score is 0."""
REFERENCE = "geometric-tuned"
"""The controller whose normalised score is 1, and the baseline of the probability of improvement."""
STATISTICS = ("iqm", "mean", "optimality_gap", "p_improvement")
"""The aggregate statistics, in the order of the tables' columns."""
REFERENCE_LINES = ("geometric-tuned", "open-loop")
"""Controllers drawn as horizontal lines on the learning curves of the worlds they were evaluated in."""


# --------------------------------------------------------------------------- statistics


@contextlib.contextmanager
def _seeded_global_rng(seed: int = 0):
    """NumPy's global RNG seeded with ``seed`` inside the block and restored after it: rliable resamples
    with it (``np.random.choice``; its ``random_state`` does not cover every draw), so every CI is
    reproducible and the caller's global stream is left as it was."""
    state = np.random.get_state()  # noqa: NPY002
    np.random.seed(seed)  # noqa: NPY002
    try:
        yield
    finally:
        np.random.set_state(state)  # noqa: NPY002


def iqm(scores: np.ndarray) -> float:
    """Interquartile mean of all of ``scores``: scipy's ``trim_mean(scores, 0.25, axis=None)``, which is
    rliable's ``aggregate_iqm``, without scipy's per-call wrapper (it dominates 2000 bootstrap resamples)."""
    v = np.sort(scores, axis=None)
    cut = int(0.25 * v.size)
    return float(v[cut : v.size - cut].mean())


def iqm_ci(scores, *, over: str = "runs") -> tuple[float, list[float]]:
    """Point estimate and 95 % percentile stratified-bootstrap CI (rliable's ``StratifiedBootstrap``,
    :data:`BOOTSTRAP_REPS` resamples, fixed seed) of ``scores`` (n,): the IQM of n runs
    (``over="runs"``), or the mean of n episodes of a single run (``over="episodes"``)."""
    from rliable import library as rly
    from rliable import metrics

    scores = np.asarray(scores, dtype=float).reshape(-1, 1)  # (runs, tasks=1), rliable's layout
    point = float(metrics.aggregate_iqm(scores) if over == "runs" else metrics.aggregate_mean(scores))
    stat = (lambda s: np.array([iqm(s)])) if over == "runs" else (lambda s: np.array([s.mean()]))
    with _seeded_global_rng():
        ci = rly.StratifiedBootstrap(scores).conf_int(stat, reps=BOOTSTRAP_REPS, size=0.95, method="percentile")
    return point, [float(ci[0, 0]), float(ci[1, 0])]


def format_ci(point: float, ci: list[float] | None, digits: int) -> str:
    """``point [low, high]`` with ``digits`` decimals, as the tables show an estimate (``point`` alone
    without an interval)."""
    interval = f" [{ci[0]:.{digits}f}, {ci[1]:.{digits}f}]" if ci else ""
    return f"{point:.{digits}f}{interval}"


# --------------------------------------------------------------------------- summary entries


def policy_label(algo: str, mode: str, train_world: str) -> str:
    """The label of a group of agents: ``ppo``, ``ppo-residual``, ``sac [ocean-train]``..."""
    label = algo if mode == "direct" else f"{algo}-{mode}"
    return label if train_world == "nominal" else f"{label} [{train_world}]"


def _group_key(job: Job) -> tuple:
    c = job.config
    if job.kind == "controller":
        return (c["env"], c["policy"], None, None)
    return (c["env"], policy_label(c["algo"], c["mode"], c["world"]), c["algo"], c["mode"], c["world"])


def summary_entries(sweep: Sweep, out: Path) -> tuple[list[dict], list[dict], list[dict]]:
    """Summary entries (one per env, evaluation world, policy) and learning curves of the groups whose
    jobs are all done (a group of agents is all its training seeds: an IQM over a few of them would be
    another statistic), and ``{env, policy, done, of}`` for the groups still incomplete."""
    groups: dict = {}
    sizes: dict = {}
    for job in sweep.jobs:
        sizes[_group_key(job)] = sizes.get(_group_key(job), 0) + 1
        if job_status(out, job) != "done":
            continue
        folder = out / job.path
        evaluation = json.loads((folder / "evaluation.json").read_text())["worlds"]
        groups.setdefault(_group_key(job), []).append((job, folder, evaluation))
    incomplete = [{"env": key[0], "policy": key[1], "done": len(groups.get(key, [])), "of": size}
                  for key, size in sizes.items() if 0 < len(groups.get(key, [])) < size]  # fmt: skip
    groups = {key: members for key, members in groups.items() if len(members) == sizes[key]}
    entries, curves = [], []
    for key, members in groups.items():
        members.sort(key=lambda m: m[0].config.get("seed", 0))
        env, label = key[0], key[1]
        first = members[0][0].config
        for world in first["evaluate"]["worlds"]:
            evals = [m[2][world] for m in members]
            entry = {
                "env": env, "world": world, "policy": label, "algo": first.get("algo"),
                "mode": first.get("mode"), "train_world": first.get("world"), "eval_seeds": evals[0]["seeds"],
                "train_seeds": [m[0].config["seed"] for m in members] if first["kind"] == "train" else None,
                "agents": [m[0].path for m in members] if first["kind"] == "train" else None,
                "timesteps": first.get("timesteps"),
                "ci_over": "training seeds" if first["kind"] == "train" else "evaluation episodes",
            }  # fmt: skip
            for metric in SUMMARY_METRICS:
                per_seed = [float(np.mean(e["episodes"][metric])) for e in evals]
                if first["kind"] == "train":
                    point, ci = iqm_ci(per_seed, over="runs")
                else:
                    point, ci = iqm_ci(evals[0]["episodes"][metric], over="episodes")
                name = "return" if metric == "return" else metric
                entry[f"per_seed_{name}"], entry[f"iqm_{name}"], entry[f"ci95_{name}"] = per_seed, point, ci
            entry["mean_return"] = float(np.mean(entry["per_seed_return"]))
            entry["success_rate"] = float(np.mean([np.mean(e["episodes"]["success"]) for e in evals]))
            entries.append(entry)
        if first["kind"] == "train":
            curve = _curve(members)
            if curve is not None:
                curves.append({"env": env, "policy": label, "algo": first["algo"], "mode": first["mode"],
                               "train_world": first["world"], **curve})  # fmt: skip
    return entries, curves, incomplete


def _curve(members) -> dict | None:
    """IQM and CI across seeds of the periodic training-time evaluations (``evaluations.npz``)."""
    runs = []
    for _, folder, _ in members:
        f = folder / "evaluations.npz"
        if f.exists():
            with np.load(f) as data:
                runs.append((data["timesteps"], data["results"].mean(axis=1)))
    if not runs:
        return None
    n = min(len(t) for t, _ in runs)
    timesteps = runs[0][0][:n]
    scores = np.array([r[:n] for _, r in runs])  # (seeds, points)
    points = [iqm_ci(scores[:, i]) for i in range(n)]
    return {"timesteps": timesteps.astype(int).tolist(), "iqm_return": [p[0] for p in points],
            "ci95_return": [p[1] for p in points], "seeds": len(runs)}  # fmt: skip


# --------------------------------------------------------------------------- aggregates over missions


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
    """rliable's 95 % stratified-bootstrap intervals (2, statistics) of ``scores``, reproducible (its own
    ``random_state`` and the global RNG both seeded)."""
    with _seeded_global_rng():
        _, intervals = rly.get_interval_estimates({label: scores}, _statistics, reps=reps,
                                                  random_state=np.random.RandomState(0))  # fmt: skip
    return intervals[label]


def mission_aggregates(entries: list[dict], reps: int = BOOTSTRAP_REPS) -> dict:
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


# --------------------------------------------------------------------------- tables


def _estimate(entry: dict, metric: str, digits: int) -> str:
    """A summary entry's IQM of ``metric`` with its CI, as the results tables show it."""
    return format_ci(entry[f"iqm_{metric}"], entry[f"ci95_{metric}"], digits)


def results_tables(entries: list[dict]) -> str:
    """Markdown tables, one per (env, evaluation world), from summary entries."""
    blocks = []
    keys = sorted({(e["env"], e["world"]) for e in entries})
    for env, world in keys:
        rows = [e for e in entries if e["env"] == env and e["world"] == world]
        attitude_only = mission_for(env) == "attitude"
        head = (
            "| policy | train world | seeds | IQM return [95% CI] | mean return | "
            + ("" if attitude_only else "IQM RMS pos. (m) [95% CI] | ")
            + "IQM RMS att. (rad) [95% CI] | success |"
        )
        sep = "|---" * (head.count("|") - 1) + "|"
        lines = [f"### {env}, evaluation world `{world}`", "", head, sep]
        for e in rows:
            seeds = len(e["train_seeds"]) if e["train_seeds"] else "-"
            cells = [_estimate(e, "return", 1)] + [f"{e['mean_return']:.1f}"]
            cells += [] if attitude_only else [_estimate(e, "rms_position_error", 3)]
            cells += [_estimate(e, "rms_attitude_error", 3), f"{100 * e['success_rate']:.0f}%"]
            lines.append(f"| {e['policy']} | {e['train_world'] or '-'} | {seeds} | " + " | ".join(cells) + " |")
        blocks.append("\n".join(lines))
    return "\n\n".join(blocks) + "\n"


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
            cells = [format_ci(r[name], r[f"ci95_{name}"], 2) for name in STATISTICS]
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


# --------------------------------------------------------------------------- figures


def _plot_curves(curves: list[dict], out: Path, entries: list[dict] = ()) -> list[str]:
    """One learning-curve figure per env and training world (IQM across seeds, 95 % CI band; the curves
    are evaluated in the training world, so worlds do not share axes); names relative to ``out``. The step
    axis is logarithmic: PPO's million steps and SAC's and TD3's 80,000 side by side show the sample
    efficiency as well as the end point. Where ``entries`` hold a :data:`REFERENCE_LINES` controller
    evaluated in the figure's world, its mean return is a dashed line (on the evaluation seeds, not the
    curves' own seeds: a level to read the curves against)."""
    try:
        import matplotlib
    except ImportError:
        return []
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = []
    figures = sorted({(c["env"], c["train_world"]) for c in curves}, key=lambda k: (k[0], k[1] != "nominal", k[1]))
    for env, world in figures:
        fig, ax = plt.subplots(figsize=(6, 3.6))
        for c in (c for c in curves if (c["env"], c["train_world"]) == (env, world)):
            t = np.array(c["timesteps"])
            ci = np.array(c["ci95_return"])
            (line,) = ax.plot(t, c["iqm_return"], label=f"{c['policy']} ({c['seeds']} seeds)")
            ax.fill_between(t, ci[:, 0], ci[:, 1], color=line.get_color(), alpha=0.2)
        for i, name in enumerate(REFERENCE_LINES):
            for e in entries:
                if (e["env"], e["world"], e["policy"], e["algo"]) == (env, world, name, None):
                    ax.axhline(e["mean_return"], color="0.3", ls=("--", ":")[i], lw=1, label=f"{name} (evaluation)")
        ax.set_xscale("log")
        ax.set_xlabel("env steps")
        ax.set_ylabel("evaluation return (IQM)")
        ax.set_title(f"{env}, {world} world (training and evaluation): IQM across seeds, 95% CI", fontsize=8)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
        fig.tight_layout()
        suffix = "" if world == "nominal" else f"_{world}"
        name = f"figures/{env}{suffix}_learning_curves.png"
        save_figure_atomic(fig, out / name, dpi=110)
        plt.close(fig)
        names.append(name)
    return names


def plot_aggregates(aggregates: dict, out: Path) -> list[str]:
    """One figure per evaluation world and mission set: each statistic's point and 95 % CI per policy
    (rliable's interval plot, drawn here with matplotlib alone); names relative to ``out``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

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


# --------------------------------------------------------------------------- the results page


def aggregate(sweep: Sweep, out: Path, report: dict | None = None, force: bool = False) -> dict:
    """Write ``summary.json``, ``results.md`` and the learning curves of the sweep's done jobs into
    ``out``; returns the summary. Unless ``force``, nothing is rewritten when the summary already
    describes the same done jobs (their hashes), failures and spec."""
    out = Path(out)
    failed = (report or {}).get("failed", [])
    done_jobs = [j for j in sweep.jobs if job_status(out, j) == "done"]
    done = sorted((j.path, j.hash) for j in done_jobs)
    state = config_hash({"spec": sweep.spec_path, "done": done, "failed": failed, "reps": BOOTSTRAP_REPS})
    if not force and (out / "results.md").exists():
        try:
            previous = json.loads((out / "summary.json").read_text())
            if previous.get("state") == state:
                return previous
        except (OSError, ValueError):
            pass
    entries, curves, incomplete = summary_entries(sweep, out)
    aggregates = mission_aggregates(entries, BOOTSTRAP_REPS)
    figures = (_plot_curves(curves, out, entries) if curves else []) + (plot_aggregates(aggregates, out)
                                                              if aggregates["rows"] else [])  # fmt: skip
    job_times = [json.loads((out / j.path / MARKER).read_text())["wall_time_s"] for j in done_jobs]
    summary = {
        "state": state, "spec": sweep.spec_path, "description": sweep.description, "jobs": len(sweep.jobs),
        "done": len(done), "failed": failed, "job_times_s": job_times,
        "bootstrap": {"reps": BOOTSTRAP_REPS, "method": "percentile", "confidence": 0.95, "library": "rliable"},
        "incomplete": incomplete, "entries": entries, "aggregates": aggregates, "curves": curves, "figures": figures,
        "provenance": provenance(),
    }  # fmt: skip
    write_json_atomic(out / "summary.json", summary)
    wall = sum(job_times)
    evaluate = sweep.jobs[0].config["evaluate"]
    text = [
        f"# Sweep results{': ' + sweep.description if sweep.description else ''}", "",
        f"Generated by `auv-gym sweep {sweep.spec_path} --out {out}` on {summary['provenance']['created_utc']} "
        f"({summary['provenance']['machine']}): {summary['done']} of {len(sweep.jobs)} jobs done"
        f"{f', {len(failed)} failed' if failed else ''}; {wall / 3600:.2f} h of job time in all.", "",
        f"Every agent is evaluated on seeds {evaluate['seed']}-{evaluate['seed'] + evaluate['episodes'] - 1} "
        f"(deterministic policy). Agents: the IQM across training seeds of each agent's mean over those episodes, "
        f"with a 95% stratified-bootstrap CI over training seeds; controllers (one deterministic run): the mean over "
        f"episodes, with a bootstrap CI over episodes (rliable, {BOOTSTRAP_REPS} resamples, percentile). "
        f"Machine-readable: `summary.json`.", "",
        results_tables(entries) if entries else "No job finished yet.\n",
    ]  # fmt: skip
    if aggregates["rows"]:
        text += ["## Aggregates over missions", "", aggregates_tables(aggregates)]
        text += [f"![{f}]({f})" for f in figures if "aggregates_" in f] + [""]
    if curves:
        text += ["## Learning curves", "", "Periodic evaluation during training (the training world, seeds "
                 "SEED+10000...), IQM across training seeds with 95% CI.", ""]  # fmt: skip
        text += [f"![{f}]({f})" for f in figures if "_learning_curves" in f] + [""]
    if incomplete:
        text += ["## Groups still running (left out above)", ""]
        text += [f"- {g['policy']} on {g['env']}: {g['done']} of {g['of']} runs done" for g in incomplete] + [""]
    if failed:
        text += ["## Failed jobs", ""] + [f"- `{p}`: {e}" for p, e in failed] + [""]
    write_atomic(out / "results.md", "\n".join(text))
    return summary
