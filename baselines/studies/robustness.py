"""Robustness curves: return and RMS position error of each policy against the disturbances' severity.

For every env and policy, the policy is evaluated (:func:`~baselines.harness.specs.evaluate_spec`) on
the same seeds at each severity of one world (``auv_gym.disturbances.scaled``: 0 is the nominal
world, 1 the preset, 2 twice every range). A seed draws the same random numbers at every severity
(the streams do not depend on the ranges), so the levels are common-random-number comparisons: a
curve's shape is the severity's doing, not the draw's. Where a controller breaks shows as its return
falling and its RMS position error and divergence rate rising.

Outputs (under ``out``, each written atomically): ``robustness.json`` (per env, policy and severity:
the summary and the per-episode return, RMS position error and divergence flag; the provenance),
``robustness.md`` (a table per env) and ``ENV_robustness.png`` (two panels per env: return and RMS
position error against severity, one line per policy, the mean with its 95 % confidence band).

Usage (``docs/results/robustness/`` by default; a few minutes for the baselines):

    python scripts/robustness.py
    python scripts/robustness.py --policies geometric,ppo:runs/heave/ppo_s0 --envs AUVHeave-v0
    python scripts/robustness.py --agents     # the baselines and the shipped agents
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from auv_gym.disturbances import resolve, scaled
from auv_gym.envs.registry import env_id_of
from auv_gym.validation import nonnegative_number

from ..harness.evaluation import DEFAULT_EVAL_SEEDS
from ..harness.specs import BUILTIN, evaluate_spec, resolve_on_envs
from ..io import provenance, save_figure_atomic, write_atomic, write_json_atomic

SEVERITIES = (0.0, 0.5, 1.0, 1.5, 2.0)
"""The default severity levels."""

ENVS = ("AUVHeave-v0", "AUVSurge-v0", "AUVSurvey-v0")
"""The three SE(3) missions of the thesis."""

BASELINES = tuple(b for b in BUILTIN if b != "nmpc-tuned")
"""The built-in controllers (every baseline :mod:`~baselines.harness.specs` names by a word), less
``nmpc-tuned``, which would double the NMPC's cost (name it with ``--policies``)."""

CURVES = (("return", "return", "{:.1f}"), ("rms_position_error", "RMS position error (m)", "{:.3f}"))
"""The metrics plotted against severity: key, axis label, table format."""


def robustness(policies=BASELINES, envs=ENVS, severities=SEVERITIES, seeds=DEFAULT_EVAL_SEEDS, world="ocean",
               out="docs/results/robustness", log=print) -> dict:  # fmt: skip
    """Evaluate every policy specification on every env at every severity of ``world`` (a preset
    name) on ``seeds``; write the JSON, the table and the figures into ``out``; return the results
    (``{"envs": {env: {label: {"severities": [...], metric: {"mean": [...], "std": [...]}, ...}}}}``).

    Every argument is checked, and every specification resolved on every env
    (:func:`~baselines.harness.specs.resolve_on_envs`: ``{env}`` in a specification stands for the env
    id), before any episode runs. ``log``: called with a progress line per (env, policy)."""
    if not isinstance(world, str):
        raise ValueError(f"world must be a preset name (e.g. 'ocean'), got {world!r}")
    if resolve(world) is None:
        raise ValueError(f"world: {world!r} has no disturbance to scale; choose 'ocean' or 'ocean-train'")
    severities = [nonnegative_number(s, "severity") for s in severities]
    if not severities or sorted(set(severities)) != severities:
        raise ValueError(f"severities must be distinct and increasing, got {severities}")
    for s in severities:
        scaled(world, s)  # a severity that scales a range out of bounds fails here, before any episode
    seeds = [int(s) for s in seeds]
    if not seeds:
        raise ValueError("seeds: at least one evaluation seed is needed")
    envs = [env_id_of(e) for e in envs]
    resolved = resolve_on_envs(list(policies), envs)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    results = {}
    for env in envs:
        results[env] = {}
        for spec in resolved[env]:
            start = time.perf_counter()
            curve = {"spec": spec.spec, "trained": spec.trained, "severities": severities, "episodes": {}}
            for key, _, _ in CURVES + (("terminated", "", ""),):
                curve[key] = {"mean": [], "std": []}
            for s in severities:
                r = evaluate_spec(spec, env, seeds, extra_options={"disturbances": world, "severity": s})
                curve["models"], episodes = r["models"], r["episodes"]
                curve["episodes"][f"{s:g}"] = {k: episodes[k].tolist() for k in ("return", "rms_position_error",
                                                                                  "terminated")}  # fmt: skip
                for key, _, _ in CURVES + (("terminated", "", ""),):
                    v = np.asarray(episodes[key], dtype=float)
                    curve[key]["mean"].append(float(v.mean()))
                    curve[key]["std"].append(float(v.std()))
            results[env][spec.label] = curve
            pooled = f" x {curve['models']} models" if curve["models"] > 1 else ""
            log(f"{env} {spec.label}: {len(severities)} severities x {len(seeds)} episodes{pooled} in "
                f"{time.perf_counter() - start:.0f} s")  # fmt: skip
    return save(results, world, severities, seeds, out)


def save(results: dict, world: str, severities, seeds, out: Path) -> dict:
    """Write a study's ``results`` (env -> policy -> curve) to ``out``: robustness.json, robustness.md and one
    figure per env, each atomically; returns the JSON payload."""
    payload = {"world": world, "severities": severities, "seeds": seeds, "envs": results,
               "provenance": provenance(seeds)}  # fmt: skip
    write_json_atomic(out / "robustness.json", payload)
    write_atomic(out / "robustness.md", markdown(payload))
    for env in results:
        plot(results[env], env, world, len(seeds), out / f"{env}_robustness.png")
    return payload


def markdown(payload: dict) -> str:
    """A table per env: a row per policy, a column per severity, each cell the mean ± std over the
    episodes of the return and of the RMS position error, with the divergence rate where not zero."""
    severities, world = payload["severities"], payload["world"]
    lines = [f"# Robustness: severity of the {world!r} world\n",
             f"Mean ± std over {len(payload['seeds'])} episodes (seeds {payload['seeds'][0]}-{payload['seeds'][-1]}) "
             f"at each severity (every range of {world!r} times the severity; 0 is the nominal world). Each cell: "
             "return / RMS position error (m); (d N %): N % of the episodes diverged. A row of trained agents "
             "pools its N models (the training seeds): N times as many episodes.\n"]  # fmt: skip
    for env, curves in payload["envs"].items():
        lines.append(f"\n## {env}\n")
        lines.append("| policy | " + " | ".join(f"severity {s:g}" for s in severities) + " |")
        lines.append("|---|" + "---|" * len(severities))
        for label, c in curves.items():
            cells = []
            for k in range(len(severities)):
                ret, rms = c["return"], c["rms_position_error"]
                cell = f"{ret['mean'][k]:.1f} ± {ret['std'][k]:.1f} / {rms['mean'][k]:.3f} ± {rms['std'][k]:.3f}"
                if c["terminated"]["mean"][k] > 0:
                    cell += f" (d {100 * c['terminated']['mean'][k]:.0f} %)"
                cells.append(cell)
            pooled = f" ({c['models']} models)" if c.get("models", 1) > 1 else ""
            lines.append(f"| {label}{pooled} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def plot(curves: dict, env: str, world: str, episodes: int, path) -> None:
    """Return and RMS position error against severity, one line per policy (dashed: trained agents):
    the mean over the episodes and its 95 % confidence band (1.96 standard errors of the episodes, a
    pool's episodes counted as independent); the error axis is logarithmic."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(9.0, 3.6))
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, 2)
    for label, c in curves.items():
        x = np.asarray(c["severities"])
        style = "--" if c.get("trained") else "-"
        for ax, (key, ylabel, _) in zip(axes, CURVES, strict=True):
            mean, std = np.asarray(c[key]["mean"]), np.asarray(c[key]["std"])
            half = 1.96 * std / np.sqrt(episodes * c.get("models", 1))
            (line,) = ax.plot(x, mean, marker="o", linestyle=style, label=label)
            ax.fill_between(x, mean - half, mean + half, color=line.get_color(), alpha=0.15)
            ax.set_xlabel(f"severity of {world!r} (0: nominal)")
            ax.set_ylabel(ylabel)
            ax.grid(True, alpha=0.3)
    axes[1].set_yscale("log")
    axes[0].legend(fontsize=7)
    pools = sorted({c.get("models", 1) for c in curves.values()} - {1})
    pooled = f" (dashed: trained agents, {'/'.join(map(str, pools))} models pooled)" if pools else ""
    fig.suptitle(f"{env}: mean and 95 % band over {episodes} episodes per level and model{pooled}", fontsize=9)
    fig.tight_layout()
    save_figure_atomic(fig, path, dpi=120)


SHIPPED_AGENTS = (
    "ppo=ppo:agents/ppo/direct/{env}/seed*",
    "ppo [ocean-train]=ppo:agents/ppo/direct/{env}/ocean-train/seed*",
    "ppo-residual=ppo:agents/ppo/residual/{env}/seed*",
    "sac-residual=sac:agents/sac/residual/{env}/seed*",
)
"""The shipped agents ``--agents`` adds (each label pools its five training seeds): the best direct
agent of the comparison, trained in either world, and the two residual agents. The paths are the
repository's (run from its root, as ``--out``'s default is), so the JSON records no machine's path."""


def main(argv=None) -> int:
    """The command line of the robustness curves (``python scripts/robustness.py --help``); the exit code."""
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--policies", default=",".join(BASELINES), help="comma-separated specs (auv-gym compare's)")
    parser.add_argument("--envs", default=",".join(ENVS), help="comma-separated env ids")
    parser.add_argument("--severities", default=",".join(f"{s:g}" for s in SEVERITIES))
    parser.add_argument("--world", default="ocean", help="the preset whose ranges are scaled (default ocean)")
    parser.add_argument("--episodes", type=int, default=20, help="evaluation episodes per level (default 20)")
    parser.add_argument("--seed", type=int, default=1000, help="first evaluation seed (default 1000)")
    parser.add_argument("--agents", action="store_true", help="add the shipped agents (SHIPPED_AGENTS)")
    parser.add_argument("--out", default="docs/results/robustness")
    args = parser.parse_args(argv)
    try:
        if args.episodes < 1 or args.seed < 0:
            raise ValueError(f"--episodes must be >= 1 and --seed >= 0, got {args.episodes} and {args.seed}")
        severities = [float(s) for s in args.severities.split(",") if s.strip()]
        policies = [s.strip() for s in args.policies.split(",") if s.strip()] + list(SHIPPED_AGENTS * args.agents)
        robustness(policies,
                   [e.strip() for e in args.envs.split(",") if e.strip()], severities,
                   range(args.seed, args.seed + args.episodes), args.world, args.out)  # fmt: skip
    except ValueError as exc:
        print(f"robustness: error: {exc}", file=sys.stderr)
        return 2
    print(f"JSON, table and figures in {args.out}")
    return 0
