"""What equal tuning changes: PPO tuned by its own equal-budget search against the first edition's PPO.

The ``equal-tuning`` sweep (``sweeps/edition2/equal-tuning.yml``) trains PPO with the hyperparameters of
the mission's own search at the controllers' budget (32 trials x 3 seeds, :mod:`.tune_edition2`);
``equal-tuning-rescored`` with the entry that search's rescore chose at 1M steps (:data:`GROUPS`). The
first edition's PPO agents on the same mission (``agents/ppo/direct/ENV/seed*``, tuned by 8 trials x 1
seed on AUVSurge-v0) are flown here on the sweeps' evaluation (the same seeds, worlds and function as
their jobs, so the same episodes), and the groups compared on paired episodes: mean return and success
with 95 % two-stage bootstrap CIs, and each equal-tuned group's P(> first edition) (docs/statistics.md).
Residual PPO (:data:`ACTION_MODES`) is compared the same way, with the first edition's residual agents
(``agents/ppo/residual/ENV/seed*``), on every mission where a published group trains it; its files
carry ``_residual`` in their names (a mission with no first-edition residual agents, attitude, has no
such comparison). Its sweep (``equal-tuning-residual``) names no tuned-gains table, so that its base law is
the shipped one its search trained on; ``against_residual.json`` pairs it with every policy of every
published group's sweep (the controllers tuned at 32 x 3, NMPC, direct PPO, and the shipped laws of its
own sweep) on the same episodes, each rival with the gains table it flew.

    python scripts/publish_edition2.py equal-tuning   # first: the sweeps' published summaries
    python scripts/equal_tuning.py                    # then: the comparison (docs/results/edition2/equal-tuning/)

The first edition's agents' episodes are cached in ``first_edition_ENV.json`` there (each agent flown once); the
comparison is recomputed from it and the summary on every call. Beside it, ``failure_modes.json`` says which
tolerance of the success window each group's episodes miss (median window errors, shares within each).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import yaml

from ..harness.aggregates import paired_probability_of_improvement, policy_label, two_stage_estimates
from ..harness.evaluation import success_criterion
from ..harness.specs import BUILTIN_TUNED_TABLE
from ..harness.sweep import _evaluate_worlds
from ..harness.sweep_spec import load_sweep
from ..io import write_json_atomic
from . import REPO_ROOT

SWEEP = "equal-tuning"
SPEC = REPO_ROOT / "sweeps" / "edition2" / f"{SWEEP}.yml"
RESULTS = REPO_ROOT / "docs" / "results" / "edition2" / SWEEP
GROUPS = {"equal-tuned": SWEEP, "equal-tuned, rescored": "equal-tuning-rescored",
          "equal-tuned residual, rescored": "equal-tuning-residual"}  # fmt: skip
"""The equal-budget PPO groups set beside the first edition's: label -> sweep (sweeps/edition2/NAME.yml).
"rescored" takes the entry its search's rescore chose at 1M steps (:mod:`.tune_edition2`, ``--rescore``);
the residual's sweep flies it on the law its search trained on (the shipped gains)."""
ACTION_MODES = ("direct", "residual")
"""PPO's action modes compared (a group's policy name in a summary: :func:`ppo_label`)."""
SHIPPED_GAINS = "auv_gym/tuned_gains.json"
"""The tuned-gains table a sweep without ``tuned_gains`` flies its tuned controllers and base laws on."""
UNTUNED_GAINS = {"geometric": "the thesis'", "nmpc-tuned": "baselines/policies/nmpc_tuned.json"}
"""What the controllers that read no tuned-gains table fly on (the table's gains column; the rest: -)."""
FIRST_EDITION_AGENTS = "agents/ppo/{mode}/{env}/seed{seed}"
FIRST_EDITION_SEEDS = range(5)
WINDOW_ERRORS = ("window_position_error", "window_attitude_error")
"""Each episode's largest position (m) and attitude (rad) errors over the success window."""
KEPT = ("return", "success_window", *WINDOW_ERRORS)
"""The per-episode values kept of the first edition's agents."""


def ppo_label(mode: str) -> str:
    """The summary's policy name of PPO trained in the nominal world in action ``mode``."""
    return policy_label("ppo", mode, "nominal")


def first_edition_agents(env_id: str, mode: str) -> list[str]:
    """The first edition's PPO agents of action ``mode`` on ``env_id`` (repository paths; [] where it trained none)."""
    agents = _first_edition_paths(env_id, mode)
    return agents if all((REPO_ROOT / agent).is_dir() for agent in agents) else []


def _first_edition_paths(env_id: str, mode: str) -> list[str]:
    return [FIRST_EDITION_AGENTS.format(mode=mode, env=env_id, seed=seed) for seed in FIRST_EDITION_SEEDS]


def first_edition_episodes(env_id: str, evaluate: dict, env_options: dict, cache: Path, echo=print,
                           mode: str = "direct") -> dict:  # fmt: skip
    """Per world, the first edition's PPO agents' (of action ``mode``) per-episode :data:`KEPT` values (runs,
    E), flown with the sweep's ``env_options`` for the env (the attitude mission's 60 s episode): read from
    ``cache`` where it holds them for this evaluation, else flown and written there."""
    agents = _first_edition_paths(env_id, mode)
    if cache.exists():
        record = json.loads(cache.read_text())
        same = (record["env"], record["evaluate"], record.get("env_options", {})) == (env_id, evaluate, env_options)
        if same and record["agents"] == agents and all(set(KEPT) <= set(e) for e in record["worlds"].values()):
            return record["worlds"]
    worlds = {world: {key: [] for key in KEPT} for world in evaluate["worlds"]}
    for agent in agents:
        echo(f"  evaluating {agent} on {evaluate['episodes']} seeds from {evaluate['seed']}, {evaluate['worlds']}")
        for world, result in _evaluate_worlds(f"ppo:{REPO_ROOT / agent}", env_id, evaluate, env_options).items():
            for key in worlds[world]:
                worlds[world][key].append(result["episodes"][key])
    record = {"env": env_id, "evaluate": evaluate, "env_options": env_options, "agents": agents, "worlds": worlds}
    write_json_atomic(cache, record)
    return worlds


def published_groups() -> dict:
    """label -> (sweep, summary) of each of :data:`GROUPS` whose sweep is published
    (``docs/results/edition2/NAME/summary.json``)."""
    out = {}
    for label, name in GROUPS.items():
        path = RESULTS.parent / name / "summary.json"
        if path.exists():
            out[label] = (load_sweep(SPEC.parent / f"{name}.yml"), json.loads(path.read_text()))
    return out


def compare(summaries: dict, first: dict, env_id: str, mode: str = "direct") -> list[dict]:
    """Per evaluation world: each group's mean return and success rate with their CIs, and each equal-tuned
    group's P(> first edition), from the entries of ``summaries`` of PPO in action ``mode`` (label -> a
    sweep's summary; a summary without it on ``env_id`` is left out) and the first edition's episodes."""
    rows = []
    for world, old in first.items():
        old_r = np.asarray(old["return"])
        groups, p, ci = {}, {}, {}
        for label, summary in summaries.items():
            found = [
                e for e in summary["entries"] if (e["env"], e["world"], e["policy"]) == (env_id, world, ppo_label(mode))
            ]
            if found:
                (entry,) = found
                groups[label] = entry["two_stage"]  # the summary's own estimates for the sweep's group
                p[label], ci[label] = paired_probability_of_improvement(np.asarray(entry["episode_returns"]), old_r)
        groups["first-edition"] = two_stage_estimates(old_r, np.asarray(old["success_window"], float))
        rows.append({"world": world, "groups": groups, "p_improvement": p, "ci95_p_improvement": ci})
    return rows


def against_all(summaries: dict, env_id: str, mode: str) -> list[dict]:
    """Per evaluation world, PPO in action ``mode`` (its equal-tuned group: the last of ``summaries``, label ->
    summary, that holds it on ``env_id``) paired with every other policy any of ``summaries`` flew on the same
    episodes there: each one's group, mean return and success, and P(PPO in ``mode`` > it) with its CI.
    Sweeps evaluated on the same seeds and worlds share episodes (the disturbance realisation is the seed's),
    so policies of different sweeps pair as those of one sweep do (checked: a ValueError names a rival
    evaluated on other seeds); a policy two sweeps flew alike (a controller on the same gains: the same
    returns) is listed once, under the first."""
    name = ppo_label(mode)
    mine = lambda e: (e["env"], e["policy"]) == (env_id, name)  # noqa: E731
    holders = [label for label, summary in summaries.items() if any(map(mine, summary["entries"]))]
    if not holders:
        return []
    label = holders[-1]
    rows = []
    for entry in filter(mine, summaries[label]["entries"]):
        x, against, seen = np.asarray(entry["episode_returns"]), [], set()
        for other_label, summary in summaries.items():
            for other in summary["entries"]:
                same_task = (other["env"], other["world"]) == (env_id, entry["world"])
                flown = (other["policy"], json.dumps(other["episode_returns"]))
                if same_task and (other_label, other["policy"]) != (label, name) and flown not in seen:
                    seen.add(flown)
                    if other["eval_seeds"] != entry["eval_seeds"]:
                        raise ValueError(f"{other_label}: {other['policy']} on {env_id} was evaluated on other seeds "
                                         f"than {label}'s {name}; the episodes do not pair")  # fmt: skip
                    p, ci = paired_probability_of_improvement(x, np.asarray(other["episode_returns"]))
                    against.append({"policy": other["policy"], "group": other_label, "gains": gains_of(summary),
                                    "two_stage": other["two_stage"], "p_improvement": p,
                                    "ci95_p_improvement": ci})  # fmt: skip
        rows.append({"world": entry["world"], "group": label, "two_stage": entry["two_stage"], "against": against})
    return rows


def gains_of(summary: dict) -> str:
    """The tuned-gains table a published sweep's tuned controllers (and residual base law) flew: the spec's
    ``tuned_gains`` (relative to the repository), or :data:`SHIPPED_GAINS`."""
    spec = REPO_ROOT / summary["spec"]
    table = yaml.safe_load(spec.read_text()).get("tuned_gains")
    return SHIPPED_GAINS if table is None else str((spec.parent / table).relative_to(REPO_ROOT))


def _mean_and_success(estimates: dict) -> str:
    return f"{estimates['mean_return']:.1f} ({100 * estimates['success_window_rate']:.0f} %)"


def against_table(rows: list[dict], env_id: str, mode: str) -> str:
    """:func:`against_all` as a markdown table."""
    lines = [f"| {env_id}, world | {mode} PPO, equal-tuned | against | its sweep | its gains | "
             f"its mean return (success) | P({mode} PPO > it) |", "|---|---|---|---|---|---|---|"]  # fmt: skip
    for row in rows:
        head = f"| {row['world']} | {_mean_and_success(row['two_stage'])}"
        if not row["against"]:
            lines.append(f"{head} | (none) | | | | |")
        for i, other in enumerate(row["against"]):
            low, high = other["ci95_p_improvement"]
            p = f"{other['p_improvement']:.2f} [{low:.2f}, {high:.2f}]"
            gains = (
                other["gains"] if other["policy"] in BUILTIN_TUNED_TABLE else UNTUNED_GAINS.get(other["policy"], "-")
            )
            its = _mean_and_success(other["two_stage"])
            lines.append(
                f"{head if i == 0 else '| |'} | {other['policy']} | {GROUPS[other['group']]} | {gains} | {its} | {p} |"
            )
    return "\n".join(lines)


def trains(job, env_id: str | None, mode: str) -> bool:
    """Whether sweep job ``job`` trains PPO in action ``mode`` in the nominal world on ``env_id`` (None: any env)."""
    if job.kind != "train":
        return False
    c = job.config
    return (c["algo"], c["mode"], c["world"]) == ("ppo", mode, "nominal") and env_id in (None, c["env"])


def equal_tuned_window_errors(sweep, env_id: str, name: str, mode: str = "direct") -> dict:
    """Per world, the :data:`WINDOW_ERRORS` (runs, E) of the PPO runs in action ``mode`` on ``env_id`` of the
    sweep ``name``, from the evaluation each shipped agent carries (``agents/edition2/NAME/JOB/evaluation.json``)."""
    worlds: dict = {}
    for job in sweep.jobs:
        if not trains(job, env_id, mode):
            continue
        evaluation = json.loads((REPO_ROOT / "agents" / "edition2" / name / job.path / "evaluation.json").read_text())
        for world, result in evaluation["worlds"].items():
            for key in WINDOW_ERRORS:
                worlds.setdefault(world, {k: [] for k in WINDOW_ERRORS})[key].append(result["episodes"][key])
    return worlds


def window_groups(published: dict, env_id: str, first: dict, mode: str = "direct") -> dict:
    """Per group label, per world, the window errors of its agents in action ``mode`` on ``env_id`` (the
    groups whose sweep trains them, in :data:`GROUPS` order), then the first edition's (``first``): what
    :func:`failure_modes` reads."""
    groups = {label: equal_tuned_window_errors(sweep, env_id, GROUPS[label], mode)
              for label, (sweep, _) in published.items()
              if any(trains(job, env_id, mode) for job in sweep.jobs)}  # fmt: skip
    return {**groups, "first-edition": first}


def failure_modes(groups: dict, criterion) -> list[dict]:
    """Which tolerance each group's episodes miss: per world and group (``groups[name][world]`` holds the
    :data:`WINDOW_ERRORS`, runs x episodes), the median window errors over all episodes and the shares of
    episodes within the position, the attitude and both tolerances of ``criterion`` (a
    :class:`~baselines.harness.evaluation.WindowCriterion`)."""
    rows = []
    for world in next(iter(groups.values())):
        for name, worlds in groups.items():
            position = np.asarray(worlds[world]["window_position_error"], float).ravel()
            attitude = np.asarray(worlds[world]["window_attitude_error"], float).ravel()
            within_p, within_a = position < criterion.position, attitude < criterion.attitude
            rows.append({"world": world, "group": name, "episodes": int(position.size),
                         "median_position_error": float(np.median(position)),
                         "median_attitude_error": float(np.median(attitude)),
                         "within_position": float(within_p.mean()), "within_attitude": float(within_a.mean()),
                         "within_both": float((within_p & within_a).mean())})  # fmt: skip
    return rows


def tuning_column(mode: str) -> str:
    """The tables' column of the groups: "PPO tuning", or "residual PPO tuning"."""
    return "PPO tuning" if mode == "direct" else f"{mode} PPO tuning"


def failure_table(rows: list[dict], env_id: str, criterion, mode: str = "direct") -> str:
    """:func:`failure_modes` as a markdown table."""
    lines = [f"| {env_id}, world | {tuning_column(mode)} | episodes | median window position error (m) | median window "
             f"attitude error (rad) | within {criterion.position} m | within {criterion.attitude} rad | both |",
             "|---|---|---|---|---|---|---|---|"]  # fmt: skip
    for i, r in enumerate(rows):
        world = r["world"] if i == 0 or rows[i - 1]["world"] != r["world"] else ""
        lines.append(f"| {world} | {r['group']} | {r['episodes']} | {r['median_position_error']:.3f} | "
                     f"{r['median_attitude_error']:.3f} | {100 * r['within_position']:.0f}% | "
                     f"{100 * r['within_attitude']:.0f}% | {100 * r['within_both']:.0f}% |")  # fmt: skip
    return "\n".join(lines)


def table(rows: list[dict], env_id: str, mode: str = "direct") -> str:
    """The comparison as a markdown table."""
    header = (f"| {env_id}, world | {tuning_column(mode)} | runs | mean return [95% CI] | success [95% CI] | "
              "P(> first edition) |")  # fmt: skip
    lines = [header, "|---|---|---|---|---|---|"]
    for row in rows:
        for i, (name, g) in enumerate(row["groups"].items()):
            p = ""
            if name in row["p_improvement"]:
                low, high = row["ci95_p_improvement"][name]
                p = f"{row['p_improvement'][name]:.2f} [{low:.2f}, {high:.2f}]"
            lines.append(
                f"| {row['world'] if i == 0 else ''} | {name} | {g['runs']} | {g['mean_return']:.1f} "
                f"[{g['ci95_mean_return'][0]:.1f}, {g['ci95_mean_return'][1]:.1f}] | "
                f"{100 * g['success_window_rate']:.0f}% [{100 * g['ci95_success_window_rate'][0]:.0f}, "
                f"{100 * g['ci95_success_window_rate'][1]:.0f}] | {p} |"
            )
    return "\n".join(lines)


def main(argv=None) -> None:
    """Fly the first edition's agents on the sweeps' episodes (once), compare, write and print the tables."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.parse_args(argv)
    published = published_groups()
    if "equal-tuned" not in published:
        raise SystemExit(f"{RESULTS / 'summary.json'}: not published; run python scripts/publish_edition2.py {SWEEP}")
    evaluate = dict(published["equal-tuned"][0].jobs[0].config["evaluate"])
    for label, (sweep, _) in published.items():
        if dict(sweep.jobs[0].config["evaluate"]) != evaluate:
            raise SystemExit(f"{GROUPS[label]}: evaluated on other episodes than {SWEEP}; the groups must be paired")
    jobs = [job for sweep, _ in published.values() for job in sweep.jobs]
    summaries = {label: summary for label, (_, summary) in published.items()}
    for mode in ACTION_MODES:
        out, failures = {}, {}
        envs = sorted({job.config["env"] for job in jobs if trains(job, None, mode)})
        for env_id in (env_id for env_id in envs if first_edition_agents(env_id, mode)):
            options = next(job.config["env_options"] for job in jobs if trains(job, env_id, mode))
            cache = RESULTS / f"first_edition{suffix(mode)}_{env_id}.json"
            first = first_edition_episodes(env_id, evaluate, options, cache, mode=mode)
            out[env_id] = compare(summaries, first, env_id, mode)
            print(table(out[env_id], env_id, mode))
            criterion = success_criterion(env_id)
            failures[env_id] = failure_modes(window_groups(published, env_id, first, mode), criterion)
            print(failure_table(failures[env_id], env_id, criterion, mode))
        if out:
            write_json_atomic(RESULTS / f"comparison{suffix(mode)}.json", out)
            write_json_atomic(RESULTS / f"failure_modes{suffix(mode)}.json", failures)
        if envs and mode != "direct":  # direct PPO meets every other policy in its own sweep's tables
            against = {env_id: against_all(summaries, env_id, mode) for env_id in envs}
            for env_id, rows in against.items():
                print(against_table(rows, env_id, mode))
            write_json_atomic(RESULTS / f"against{suffix(mode)}.json", against)


def suffix(mode: str) -> str:
    """The part of a results file's name that says its action mode: none for direct, ``_residual``."""
    return "" if mode == "direct" else f"_{mode}"
