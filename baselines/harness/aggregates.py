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

**Second edition: paired statistics** (new summary keys; every first-edition key above keeps its value).
Every policy is evaluated on the same evaluation seeds, and a seed fixes the episode's initial errors and
its whole disturbance realisation whatever the policy flies (tested), so episodes pair seed by seed. A
policy's per-episode returns form a (runs, seeds) matrix: an agent group has one row per training seed, a
deterministic controller one row. Every second-edition interval is a 95 % percentile **two-stage
bootstrap** (:func:`two_stage_replicates`): each resample draws the evaluation seeds with replacement
(one draw shared by every policy compared, which keeps the pairing) and each policy's runs with
replacement, apart; a controller's one run stays, so only its seeds resample. Agents and controllers
therefore carry intervals of the same kind: over training runs and evaluation episodes both.

- :func:`two_stage_estimates`: the mean return, the IQM return (across runs, of each run's mean) and
  the success rate over the final window (``success_window``, docs/statistics.md), each with its CI
  (``entry["two_stage"]``, beside ``entry["episode_returns"]`` and ``entry["episode_success_window"]``).
- :func:`paired_probability_of_improvement`: P(X > Y) = the mean over seeds e and run pairs (i, j) of
  1[R_X(i, e) > R_Y(j, e)] + 0.5 1[tie], against :data:`REFERENCE` (``summary["paired"]``).
- :func:`paired_mission_aggregates`: over missions, the mean and IQM normalised score and the mean over
  missions of the paired P(> :data:`REFERENCE`), controllers included (``summary["paired_aggregates"]``,
  :func:`second_edition_aggregate_tables`).
- :func:`performance_profiles`: rliable's score distributions (the fraction of runs x episodes with a
  normalised score above tau) per evaluation world and mission set, stratified by mission
  (``summary["profiles"]``, figures in ``summary["profile_figures"]``).
- :func:`second_edition_tables` renders them: per env and world, mean return, success rate and
  P(> reference), each [95 % CI].
"""

from __future__ import annotations

import contextlib
import json
from pathlib import Path

import numpy as np

from auv_gym.envs.registry import mission_for
from auv_gym.validation import positive_int

from ..io import provenance, save_figure_atomic, write_atomic, write_json_atomic
from .specs import ALLOCATED_SUFFIX
from .sweep_spec import MARKER, Job, Sweep, config_hash, job_inputs, job_status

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
            # Second edition (new keys): per-episode returns and final-window success, runs x evaluation seeds.
            entry["episode_returns"] = episode_matrix(evals, "return", entry["eval_seeds"])
            entry["episode_success_window"] = episode_matrix(evals, "success_window", entry["eval_seeds"])
            entry["two_stage"] = two_stage_estimates(entry["episode_returns"], entry["episode_success_window"],
                                                     BOOTSTRAP_REPS)  # fmt: skip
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


def controller_label(entries: list[dict], name: str, world: str | None = None) -> str:
    """The label under which the controller ``name`` (:data:`FLOOR`, :data:`REFERENCE`) stands in ``entries``
    (in ``world``; None: any): ``name`` itself, or ``name+alloc`` in a sweep that flies the controllers on
    thrusters through the allocator (and not the wrench controller itself)."""
    labels = {e["policy"] for e in entries if e["algo"] is None and world in (None, e["world"])}
    allocated = name + ALLOCATED_SUFFIX
    return allocated if name not in labels and allocated in labels else name


def _controller_returns(entries: list[dict], world: str, name: str) -> dict:
    """{env: mean return over the evaluation episodes} of controller ``name`` in ``world`` (or of its
    allocated stand-in, :func:`controller_label`)."""
    name = controller_label(entries, name, world)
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


# --------------------------------------------------------------------------- paired statistics (second edition)


def _runs_by_seeds(matrix, name: str) -> np.ndarray:
    """``matrix`` as a float array (runs, evaluation seeds, ...) (a 1-D array: one run, a controller);
    ``ValueError`` naming ``name`` for an empty or scalar one."""
    m = np.asarray(matrix, dtype=float)
    if m.ndim == 1:
        m = m[None]
    if m.ndim < 2 or m.shape[0] == 0 or m.shape[1] == 0:
        raise ValueError(f"{name} must be a (runs, evaluation seeds) array with at least one of each, "
                         f"got shape {np.shape(matrix)}")  # fmt: skip
    return m


def _paired_matrices(matrices) -> list[np.ndarray]:
    """``matrices`` as (runs, E, ...) float arrays (:func:`_runs_by_seeds`) on the same E evaluation
    seeds; ``ValueError`` otherwise."""
    mats = [_runs_by_seeds(m, f"matrices[{k}]") for k, m in enumerate(matrices)]
    if any(m.shape[1] != mats[0].shape[1] for m in mats):
        raise ValueError(f"matrices must share their evaluation seeds (axis 1), got shapes {[m.shape for m in mats]}")
    return mats


def two_stage_replicates(statistic, matrices, reps: int = BOOTSTRAP_REPS, seed: int = 0) -> np.ndarray:
    """Bootstrap replicates ``(reps, ...)`` of ``statistic`` over ``matrices``, each (runs_k, E, ...) of
    one policy on the same E evaluation seeds (column e: seed e for every matrix). Each replicate draws
    the E columns with replacement, the same draw for every matrix (the pairing), and each matrix's rows
    (training runs) with replacement, independently (each policy is its own stratum); a one-run matrix (a
    controller) keeps its run, so only its seeds resample. ``statistic`` takes the resampled arrays, each
    (r, runs_k, E, ...), and returns (r,) or (r, ...). Reproducible: NumPy's ``default_rng(seed)``."""
    mats = _paired_matrices(matrices)
    seeds = mats[0].shape[1]
    reps = positive_int(reps, "reps")
    rng = np.random.default_rng(seed)
    out = []
    for start in range(0, reps, _CHUNK):  # chunks bound the memory of the (r, runs, runs, E) comparisons
        r = min(_CHUNK, reps - start)
        columns = rng.integers(0, seeds, size=(r, 1, seeds))
        resampled = [m[rng.integers(0, m.shape[0], size=(r, m.shape[0], 1)), columns] for m in mats]
        out.append(np.asarray(statistic(*resampled), dtype=float))
    return np.concatenate(out)


_CHUNK = 250
"""Bootstrap replicates drawn at once by :func:`two_stage_replicates`."""
SECOND_EDITION_BOOTSTRAP = {
    "reps": BOOTSTRAP_REPS, "method": "percentile", "confidence": 0.95,
    "over": "training runs and evaluation seeds (two-stage)", "rng": "numpy default_rng(0)",
}  # fmt: skip
"""How every second-edition interval is drawn (:func:`two_stage_replicates`)."""


def percentile_ci(replicates: np.ndarray) -> list:
    """The 95 % percentile interval ``[low, high]`` of bootstrap ``replicates`` (reps,) (or, for (reps,
    k), ``[lows, highs]``, each of k)."""
    low, high = np.percentile(replicates, [2.5, 97.5], axis=0)
    return [float(low), float(high)] if np.ndim(low) == 0 else [low.tolist(), high.tolist()]


def two_stage_ci(statistic, *matrices, reps: int = BOOTSTRAP_REPS, seed: int = 0) -> tuple[float, list[float]]:
    """``statistic`` of ``matrices`` (each (runs, E), see :func:`two_stage_replicates`) and its 95 %
    two-stage bootstrap percentile CI."""
    mats = _paired_matrices(matrices)
    point = float(np.asarray(statistic(*(m[None] for m in mats))).reshape(-1)[0])
    return point, percentile_ci(two_stage_replicates(statistic, mats, reps, seed))


def mean_of_runs(m: np.ndarray) -> np.ndarray:
    """The mean over runs and evaluation seeds of (..., runs, E) arrays."""
    return m.mean(axis=(-2, -1))


def iqm_of_runs(m: np.ndarray) -> np.ndarray:
    """The IQM across runs of each run's mean over the evaluation seeds, of (..., runs, E) arrays (the
    first edition's statistic, :func:`iqm`: the middle half of the runs; one run is its own mean)."""
    per_run = np.sort(m.mean(axis=-1), axis=-1)
    cut = int(0.25 * per_run.shape[-1])
    return per_run[..., cut : per_run.shape[-1] - cut].mean(axis=-1)


def paired_poi(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """P(X > Y) on paired episodes, of (..., runs_x, E) and (..., runs_y, E) arrays: the mean over the
    seeds e and every run pair (i, j) of 1[x_ie > y_je] + 0.5 1[x_ie = y_je]."""
    a, b = x[..., :, None, :], y[..., None, :, :]
    return ((a > b) + 0.5 * (a == b)).mean(axis=(-3, -2, -1))


def paired_probability_of_improvement(x, y, reps: int = BOOTSTRAP_REPS, seed: int = 0) -> tuple[float, list[float]]:
    """P(X > Y) of policy X's per-episode returns ``x`` (runs_x, E) over policy Y's ``y`` (runs_y, E) on
    the same E evaluation seeds (column e of both: seed e), pairs compared seed by seed (:func:`paired_poi`),
    with its 95 % two-stage bootstrap CI (:func:`two_stage_replicates`). A deterministic controller is one
    run (a 1-D array). A tie counts one half, so P(Y > Y) is 0.5."""
    return two_stage_ci(paired_poi, x, y, reps=reps, seed=seed)


def two_stage_estimates(returns, success=None, reps: int = BOOTSTRAP_REPS) -> dict:
    """A policy's second-edition estimates from its per-episode ``returns`` (runs, E) and ``success``
    flags (runs, E; None: not evaluated): the mean and the IQM (across runs, of each run's mean) return
    and the success rate (the mean of the flags), each with its 95 % two-stage bootstrap CI, every
    statistic from the same resamples (runs and seeds)."""
    returns = _runs_by_seeds(returns, "returns")
    stacked = returns[..., None]
    if success is not None:
        success = _runs_by_seeds(success, "success")
        if success.shape != returns.shape:
            raise ValueError(f"success must have the shape of returns {returns.shape}, got {success.shape}")
        stacked = np.stack([returns, success], axis=-1)

    def statistics(m):  # (r, runs, E, k) -> (r, 2 or 3)
        columns = [mean_of_runs(m[..., 0]), iqm_of_runs(m[..., 0])]
        return np.stack(columns + ([mean_of_runs(m[..., 1])] if m.shape[-1] > 1 else []), axis=-1)

    point = statistics(stacked[None])[0]
    low, high = np.percentile(two_stage_replicates(statistics, [stacked], reps), [2.5, 97.5], axis=0)
    out = {"runs": returns.shape[0], "episodes": returns.shape[1]}
    names = ["mean_return", "iqm_return"] + (["success_window_rate"] if success is not None else [])
    for i, name in enumerate(names):
        out[name], out[f"ci95_{name}"] = float(point[i]), [float(low[i]), float(high[i])]
    if success is None:
        out["success_window_rate"] = out["ci95_success_window_rate"] = None
    return out


def episode_matrix(evals: list[dict], metric: str, seeds: list[int]) -> list[list[float]] | None:
    """(runs, seeds) of per-episode ``metric`` from a group's evaluations of one world (one per run, as in
    ``evaluation.json``), each run's episodes in the order of ``seeds``; None where an evaluation lacks
    the metric (it predates it). ``ValueError`` when a run's episodes are not on ``seeds``."""
    if any(metric not in e["episodes"] for e in evals):
        return None
    rows = []
    for e in evals:
        episode_seeds = [int(s) for s in e["episodes"]["seed"]]
        if episode_seeds != list(seeds):
            raise ValueError(f"paired statistics need every run on the same evaluation seeds: {seeds[:3]}... and "
                             f"{episode_seeds[:3]}... differ")  # fmt: skip
        rows.append([float(v) for v in e["episodes"][metric]])
    return rows


def paired_rows(entries: list[dict], reference: str = REFERENCE, reps: int = BOOTSTRAP_REPS) -> list[dict]:
    """P(policy > ``reference``) on paired per-episode returns, with its two-stage CI, for every policy of
    every (env, evaluation world) where ``reference`` was evaluated on the same seeds."""
    rows = []
    for e in entries:
        label = controller_label(entries, reference, e["world"])
        ref = next((r for r in entries if (r["env"], r["world"], r["policy"]) == (e["env"], e["world"], label)
                    and r["algo"] is None), None)  # fmt: skip
        if ref is None or ref["eval_seeds"] != e["eval_seeds"] or "episode_returns" not in e:
            continue
        point, ci = paired_probability_of_improvement(e["episode_returns"], ref["episode_returns"], reps)
        rows.append({"env": e["env"], "world": e["world"], "policy": e["policy"], "reference": label,
                     "p_improvement": point, "ci95_p_improvement": ci, "runs": len(e["episode_returns"]),
                     "reference_runs": len(ref["episode_returns"]), "episodes": len(e["eval_seeds"])})  # fmt: skip
    return rows


# --------------------------------------------------------------------------- performance profiles

PROFILE_TAUS = tuple(float(t) for t in np.round(np.linspace(-0.5, 2.0, 101), 3))
"""The normalised-score thresholds tau of the performance profiles: -0.5 to 2 in steps of 0.025 (the open
loop is 0, the tuned law 1; the first edition's scores lay in about -0.3 to 1.8)."""


def score_distribution(scores, taus) -> np.ndarray:
    """The fraction of (..., runs, E) normalised scores above each tau of the increasing ``taus``:
    (..., len(taus)) (rliable's ``score_distributions``, over runs x episodes). Counted through each
    score's number of taus below it, so a bootstrap's thousands of resamples stay cheap."""
    taus = np.asarray(taus, dtype=float)
    if taus.ndim != 1 or taus.size == 0 or np.any(np.diff(taus) <= 0):
        raise ValueError(f"taus must be a non-empty increasing 1-D sequence, got {taus!r}")
    s = np.asarray(scores, dtype=float)
    flat = s.reshape(-1, s.shape[-2] * s.shape[-1])
    below = np.searchsorted(taus, flat, side="left")  # taus strictly below each score: it exceeds taus[:below]
    width = taus.size + 1
    counts = np.bincount((below + width * np.arange(flat.shape[0])[:, None]).ravel(), minlength=flat.shape[0] * width)
    above = counts.reshape(-1, width)[:, ::-1].cumsum(axis=1)[:, ::-1][:, 1:]  # scores with more than j taus below
    return (above / flat.shape[1]).reshape(s.shape[:-2] + (taus.size,))


def episode_scores(entries: list[dict], world: str, missions) -> dict:
    """{policy: {env: (runs, E) normalised per-episode scores}} in ``world`` for the policies that cover
    ``missions``: each episode's return R as ``(R - R_open-loop) / (R_geometric-tuned - R_open-loop)``, the
    controllers' mean returns over the evaluation episodes, as in the first edition's aggregates."""
    floor, ref = _controller_returns(entries, world, FLOOR), _controller_returns(entries, world, REFERENCE)
    out = {}
    for label, by_env in _normalisable(entries, world).items():
        if set(missions) <= set(by_env) and all("episode_returns" in by_env[env] for env in missions):
            out[label] = {env: (np.asarray(by_env[env]["episode_returns"], dtype=float) - floor[env])
                          / (ref[env] - floor[env]) for env in missions}  # fmt: skip
    return out


def performance_profiles(entries: list[dict], reps: int = BOOTSTRAP_REPS, taus=PROFILE_TAUS) -> dict:
    """rliable's performance profiles (score distributions) per evaluation world and mission set (as
    :func:`mission_aggregates`' tables): for each policy the fraction of its runs x episodes whose
    normalised score exceeds tau, averaged over the missions, with 95 % two-stage bootstrap CIs
    stratified by mission (each mission's runs and seeds resampled apart, :func:`two_stage_replicates`)."""
    rows = []
    for world in sorted({e["world"] for e in entries}):
        for missions in mission_sets(entries, world):
            for label, by_env in episode_scores(entries, world, missions).items():
                point = np.mean([score_distribution(by_env[env], taus) for env in missions], axis=0)
                profile = lambda s: score_distribution(s, taus)  # noqa: E731
                # Missions are strata: each resampled apart (its own stream), the replicates averaged.
                replicates = np.mean([two_stage_replicates(profile, [by_env[env]], reps, seed=k)
                                      for k, env in enumerate(missions)], axis=0)  # fmt: skip
                rows.append({"world": world, "missions": list(missions), "policy": label,
                             "runs": [len(by_env[env]) for env in missions], "fraction": point.tolist(),
                             "ci95_fraction": percentile_ci(replicates)})  # fmt: skip
    return {"taus": list(taus), "score": f"(R - R_{FLOOR}) / (R_{REFERENCE} - R_{FLOOR}), per episode", "rows": rows}


def plot_performance_profiles(profiles: dict, out: Path) -> list[str]:
    """One figure per evaluation world and mission set: each policy's performance profile (fraction of
    runs x episodes with normalised score > tau) and its 95 % CI band, drawn with matplotlib as rliable's
    ``plot_performance_profiles`` draws them; written atomically; names relative to ``out``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    taus, names = np.array(profiles["taus"]), []
    groups = []
    for r in profiles["rows"]:
        if (r["world"], r["missions"]) not in groups:
            groups.append((r["world"], r["missions"]))
    for world, missions in groups:
        rows = [r for r in profiles["rows"] if (r["world"], r["missions"]) == (world, missions)]
        fig, ax = plt.subplots(figsize=(7, 4.2))
        colours = plt.get_cmap("tab20")(np.linspace(0, 1, 20))
        for i, r in enumerate(rows):
            (line,) = ax.plot(taus, r["fraction"], color=colours[i % 20], lw=1.4, label=r["policy"])
            ax.fill_between(taus, *r["ci95_fraction"], color=line.get_color(), alpha=0.15, lw=0)
        ax.axvline(0.0, color="0.5", lw=0.8, ls=":")
        ax.axvline(1.0, color="0.3", lw=0.8, ls="--")
        ax.set_xlabel(rf"normalised score $\tau$ (0: {FLOOR}, 1: {REFERENCE})")
        ax.set_ylabel(r"fraction of runs x episodes with score $> \tau$")
        ax.set_ylim(0, 1.02)
        ax.set_title(f"performance profiles over {len(missions)} missions, evaluation world {world} (95% two-stage "
                     "bootstrap CI)", fontsize=8)  # fmt: skip
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=6, ncol=2, loc="lower left")
        fig.tight_layout()
        name = f"figures/profiles_{world}_{len(missions)}_missions.png"
        save_figure_atomic(fig, out / name, dpi=110)
        plt.close(fig)
        names.append(name)
    return names


def paired_mission_aggregates(entries: list[dict], reference: str = REFERENCE, reps: int = BOOTSTRAP_REPS) -> dict:
    """The second edition's aggregates over missions, per evaluation world and mission set (as
    :func:`mission_aggregates`'): over the normalised per-episode scores (:func:`episode_scores`), the mean
    score, the IQM across runs x missions of each run's mean score, and the mean over the missions of the
    paired P(policy > ``reference``), each with a 95 % two-stage bootstrap CI stratified by mission (each
    mission's runs and seeds resampled apart, the seeds shared with the reference). Controllers get
    intervals too (their seeds resample). The normalising controllers' means are held fixed, as in the
    first edition."""
    rows = []
    for world in sorted({e["world"] for e in entries}):
        for missions in mission_sets(entries, world):
            scores = episode_scores(entries, world, missions)
            ref_label = controller_label(entries, reference, world)
            if ref_label not in scores:
                continue
            for label, by_env in scores.items():
                ref = scores[ref_label]
                point = _mission_statistics([np.concatenate([by_env[env].mean(axis=-1), [paired_poi(by_env[env],
                                             ref[env])]]) for env in missions])  # fmt: skip
                replicates = _mission_statistics([two_stage_replicates(_run_means_and_poi, [by_env[env], ref[env]],
                                                  reps, seed=k) for k, env in enumerate(missions)])  # fmt: skip
                row = {"world": world, "missions": list(missions), "policy": label, "reference": ref_label,
                       "runs": [len(by_env[env]) for env in missions]}  # fmt: skip
                for i, name in enumerate(("mean", "iqm", "p_improvement")):
                    row[name], row[f"ci95_{name}"] = float(point[i]), percentile_ci(replicates[:, i])
                rows.append(row)
    return {"reference": reference, "score": f"(R - R_{FLOOR}) / (R_{REFERENCE} - R_{FLOOR}), per episode",
            "bootstrap": SECOND_EDITION_BOOTSTRAP, "rows": rows}  # fmt: skip


def _run_means_and_poi(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """(r, runs_x + 1): each resampled run's mean score, then the paired P(x > y)."""
    return np.concatenate([x.mean(axis=-1), paired_poi(x, y)[:, None]], axis=-1)


def _mission_statistics(per_mission: list[np.ndarray]) -> np.ndarray:
    """(..., 3) mean, IQM and P(improvement) from each mission's (..., runs + 1) run means and P: the mean
    and P averaged over missions (each weighs the same), the IQM over every run of every mission."""
    means = [np.asarray(m)[..., :-1] for m in per_mission]
    mean = np.mean([m.mean(axis=-1) for m in means], axis=0)
    pooled = np.sort(np.concatenate(means, axis=-1), axis=-1)
    cut = int(0.25 * pooled.shape[-1])
    iqm_value = pooled[..., cut : pooled.shape[-1] - cut].mean(axis=-1)
    poi = np.mean([np.asarray(m)[..., -1] for m in per_mission], axis=0)
    return np.stack([mean, iqm_value, poi], axis=-1)


def second_edition_aggregate_tables(summary: dict) -> str:
    """Markdown tables of :func:`paired_mission_aggregates` (``summary["paired_aggregates"]``), one per
    evaluation world and mission set."""
    aggregates = summary.get("paired_aggregates", {"rows": []})
    blocks, groups = [], []
    for r in aggregates["rows"]:
        if (r["world"], r["missions"]) not in groups:
            groups.append((r["world"], r["missions"]))
    for world, missions in groups:
        lines = [f"### Aggregates over {len(missions)} missions, evaluation world `{world}` (paired, two-stage "
                 "bootstrap)", "", f"Missions: {', '.join(missions)}. Normalised score {aggregates['score']}.", "",
                 f"| policy | runs | mean [95% CI] | IQM [95% CI] | P(> {aggregates['reference']}) [95% CI] |",
                 "|---|---|---|---|---|"]  # fmt: skip
        for r in (r for r in aggregates["rows"] if (r["world"], r["missions"]) == (world, missions)):
            cells = [format_ci(r[name], r[f"ci95_{name}"], 2) for name in ("mean", "iqm", "p_improvement")]
            lines.append(f"| {r['policy']} | {max(r['runs'])} | " + " | ".join(cells) + " |")
        blocks.append("\n".join(lines))
    return "\n\n".join(blocks) + "\n" if blocks else ""


def second_edition_tables(summary: dict) -> str:
    """Markdown tables of the second edition, one per (env, evaluation world), from a summary
    (:func:`aggregate`'s): per policy the mean return, the success rate over the final window and the
    paired P(policy > reference), each with its 95 % two-stage bootstrap CI (runs and evaluation seeds)."""
    paired = {(r["env"], r["world"], r["policy"]): r for r in summary.get("paired", {}).get("rows", [])}
    reference = summary.get("paired", {}).get("reference", REFERENCE)
    blocks = []
    for env, world in sorted({(e["env"], e["world"]) for e in summary["entries"] if e.get("two_stage")}):
        lines = [f"### {env}, evaluation world `{world}` (paired, two-stage bootstrap)", "",
                 f"| policy | train world | runs | episodes | mean return [95% CI] | success (final window) [95% CI] "
                 f"| P(> {reference}) [95% CI] |", "|---|---|---|---|---|---|---|"]  # fmt: skip
        for e in (e for e in summary["entries"] if (e["env"], e["world"]) == (env, world) and e.get("two_stage")):
            s, p = e["two_stage"], paired.get((env, world, e["policy"]))
            success = "-" if s["success_window_rate"] is None else (
                f"{100 * s['success_window_rate']:.0f}% [{100 * s['ci95_success_window_rate'][0]:.0f}, "
                f"{100 * s['ci95_success_window_rate'][1]:.0f}]")  # fmt: skip
            poi = "-" if p is None else format_ci(p["p_improvement"], p["ci95_p_improvement"], 2)
            lines.append(f"| {e['policy']} | {e['train_world'] or '-'} | {s['runs']} | {s['episodes']} | "
                         f"{format_ci(s['mean_return'], s['ci95_mean_return'], 1)} | {success} | {poi} |")  # fmt: skip
        blocks.append("\n".join(lines))
    return "\n\n".join(blocks) + "\n" if blocks else "No entry has per-episode returns.\n"


# --------------------------------------------------------------------------- the results page


def aggregate(sweep: Sweep, out: Path, report: dict | None = None, force: bool = False) -> dict:
    """Write ``summary.json``, ``results.md`` and the learning curves of the sweep's done jobs into
    ``out``; returns the summary. Unless ``force``, nothing is rewritten when the summary already
    describes the same done jobs (their hashes and the tuned gains they read: a job rerun for new gains
    changes the tables), failures and spec."""
    out = Path(out)
    failed = (report or {}).get("failed", [])
    done_jobs = [j for j in sweep.jobs if job_status(out, j) == "done"]
    done = sorted((j.path, j.hash, config_hash(job_inputs(j.config, j.tuned_gains))) for j in done_jobs)
    state = config_hash({"spec": sweep.spec_path, "done": done, "failed": failed, "reps": BOOTSTRAP_REPS})
    if not force and (out / "results.md").exists():
        try:
            previous = json.loads((out / "summary.json").read_text())
            if previous.get("state") == state and "paired" in previous:  # (a summary of before the paired keys)
                return previous
        except (OSError, ValueError):
            pass
    entries, curves, incomplete = summary_entries(sweep, out)
    aggregates = mission_aggregates(entries, BOOTSTRAP_REPS)
    figures = (_plot_curves(curves, out, entries) if curves else []) + (plot_aggregates(aggregates, out)
                                                              if aggregates["rows"] else [])  # fmt: skip
    paired = {"reference": controller_label(entries, REFERENCE),
              "statistic": "P(X > reference) on paired per-episode returns",
              "bootstrap": SECOND_EDITION_BOOTSTRAP,
              "rows": paired_rows(entries, REFERENCE, BOOTSTRAP_REPS)}  # fmt: skip
    paired_aggregates = paired_mission_aggregates(entries, REFERENCE, BOOTSTRAP_REPS)
    no_profiles = {"taus": list(PROFILE_TAUS), "rows": []}
    profiles = performance_profiles(entries, BOOTSTRAP_REPS) if aggregates["rows"] else no_profiles
    profile_figures = plot_performance_profiles(profiles, out) if profiles["rows"] else []
    job_times = [json.loads((out / j.path / MARKER).read_text())["wall_time_s"] for j in done_jobs]
    summary = {
        "state": state, "spec": sweep.spec_path, "description": sweep.description, "jobs": len(sweep.jobs),
        "done": len(done), "failed": failed, "job_times_s": job_times,
        "bootstrap": {"reps": BOOTSTRAP_REPS, "method": "percentile", "confidence": 0.95, "library": "rliable"},
        "incomplete": incomplete, "entries": entries, "aggregates": aggregates, "curves": curves, "figures": figures,
        "provenance": provenance(),
        "paired": paired, "paired_aggregates": paired_aggregates, "profiles": profiles,
        "profile_figures": profile_figures,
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
    if paired["rows"]:
        text += ["## Paired statistics (second edition)", "",
                 "Mean return, success over the final window and P(> reference) on paired episodes, each with a 95% "
                 "two-stage bootstrap CI (training runs and evaluation seeds resampled; docs/statistics.md).", "",
                 second_edition_aggregate_tables(summary), second_edition_tables(summary)]  # fmt: skip
        text += [f"![{f}]({f})" for f in profile_figures] + [""]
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
