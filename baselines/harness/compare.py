"""Comparing policies on one env: a markdown table, a JSON file and one figure per metric.

Policies are named by the specifications of :mod:`baselines.harness.specs`.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from auv_gym.envs.registry import env_id_of

from ..io import provenance, save_figure_atomic, write_atomic, write_json_atomic
from .evaluation import DEFAULT_EVAL_SEEDS, METRIC_BY_KEY, METRICS, metric_definitions
from .specs import evaluate_spec, resolve_specs

WORST_10 = "rms_position_error"
"""The metric whose worst-10% mean (CVaR) gets its own column of the table."""


def markdown_table(results: list[dict]) -> str:
    """The comparison as a markdown table: a row per policy (its label), a column per metric of
    :data:`~baselines.harness.evaluation.METRICS` headed with its name and unit (those ``auv-gym
    evaluate`` prints), mean ± std over the episodes (a rate: its percentage), then the worst-10% mean of
    the RMS position error; and a note on the episodes and the success criterion."""
    worst = METRIC_BY_KEY[WORST_10]
    headings = ["policy"] + [m.heading for m in METRICS] + [f"worst 10% {worst.heading}"]
    lines = ["| " + " | ".join(headings) + " |", "|" + "---|" * len(headings)]
    for r in results:
        s = r["summary"]
        cells = [r["label"].replace("|", "\\|").replace("*", "\\*")]  # a glob's * is no emphasis
        for m in METRICS:
            v = s[m.summary_key]
            cells.append(m.format(v) if m.rate else f"{m.format(v['mean'])} ± {m.format(v['std'])}")
        cells.append(worst.format(s[WORST_10]["cvar10"]))
        lines.append("| " + " | ".join(cells) + " |")
    episodes = sorted({r["summary"]["episodes"] for r in results})
    note = (
        f"\nMean ± std over {'/'.join(map(str, episodes))} episodes per policy (fixed seeds; a policy pooling "
        f"several models counts the episodes of all); {METRIC_BY_KEY['success'].name}: "
        f"{METRIC_BY_KEY['success'].definition}; {METRIC_BY_KEY['terminated'].name}: "
        f"{METRIC_BY_KEY['terminated'].definition}."
    )
    return "\n".join(lines) + "\n" + note + "\n"


def _plot(results, env_id, out_dir: Path) -> list[str]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = []
    series_keys = [("position_error", "position error (m)"), ("attitude_error", "attitude error (rad)")]
    for key, ylabel in series_keys + [("effort", "control effort")]:
        fig, axes = plt.subplots(1, 2 if key == "effort" else 1, figsize=(9 if key == "effort" else 5.5, 3.4),
                                 squeeze=False)  # fmt: skip
        for r in results:
            s = r["series"]
            t = np.nanmean(s["t"], axis=1)
            if key == "effort":
                ys = [np.linalg.norm(s["force"], axis=-1), np.linalg.norm(s["torque"], axis=-1)]
                labels = ["|phi| (N)", "|tau| (Nm)"]
            else:
                ys, labels = [s[key]], [ylabel]
            for ax, y, lab in zip(axes[0], ys, labels, strict=True):
                mean = np.nanmean(y, axis=1)
                lo, hi = np.nanpercentile(y, 10, axis=1), np.nanpercentile(y, 90, axis=1)
                (line,) = ax.plot(t, mean, label=r["label"])
                ax.fill_between(t, lo, hi, color=line.get_color(), alpha=0.15)
                ax.set_xlabel("t (s)")
                ax.set_ylabel(lab)
                ax.grid(True, alpha=0.3)
                if key != "effort":
                    ax.set_yscale("log")
        axes[0, 0].legend(fontsize=7)
        axes[0, 0].set_title(f"{env_id}: mean and 10-90% band over episodes", fontsize=9)
        fig.tight_layout()
        name = f"{env_id}_{key}.png"
        save_figure_atomic(fig, out_dir / name, dpi=110)
        plt.close(fig)
        names.append(name)
    return names


def compare(env: str, specs: list[str], seeds=DEFAULT_EVAL_SEEDS, out_dir="runs/compare", extra_options=None,
            progress=print, split=None) -> dict:  # fmt: skip
    """Evaluate every policy on the same seeds; write ``{env}_table.md``, ``{env}_results.json`` and
    figures into ``out_dir``; returns the results. ``split`` (AUVTrack-v0): as :func:`evaluate_spec` takes it."""
    env_id = env_id_of(env)
    out = Path(out_dir)
    resolved = resolve_specs(specs, env_id, extra_options)  # every spec checked before any work
    results = []
    for spec, policy in zip(specs, resolved, strict=True):
        progress(f"evaluating {spec} on {env_id} ({len(seeds)} seeds)")
        results.append(evaluate_spec(policy, env_id, seeds, record=True, extra_options=extra_options, split=split))
    table = markdown_table(results)
    figures = _plot(results, env_id, out)
    write_atomic(out / f"{env_id}_table.md", f"# {env_id}\n\n{table}\n" + "".join(f"![{f}]({f})\n" for f in figures))
    payload = {
        "env": env_id,
        "seeds": list(map(int, seeds)),
        "extra_options": extra_options or {},
        "split": split,
        "metrics": metric_definitions(),
        "policies": [{"label": r["label"], "spec": r["spec"], "models": r["models"], "summary": r["summary"],
                      "episodes": {k: v.tolist() for k, v in r["episodes"].items()}} for r in results],
        "figures": figures,
        "provenance": provenance(seeds=list(map(int, seeds))),
    }  # fmt: skip
    write_json_atomic(out / f"{env_id}_results.json", payload)
    return {"table": table, "results": results, "figures": figures}
