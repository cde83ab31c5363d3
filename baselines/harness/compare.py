"""Comparing policies on one env: a markdown table, a JSON file and one figure per metric.

Policies are named by the specifications of :mod:`baselines.harness.specs`.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from auv_gym.envs.registry import env_id_of
from auv_gym.io import provenance, save_figure_atomic, write_atomic, write_json_atomic

from .evaluation import DEFAULT_EVAL_SEEDS, SUCCESS_ATTITUDE, SUCCESS_POSITION
from .specs import evaluate_spec, resolve_specs


def markdown_table(results: list[dict]) -> str:
    head = (
        "| policy | return | RMS pos. (m) | final pos. (m) | RMS att. (rad) | final att. (rad) | "
        "energy (kN^2 s) | peak |phi| (N) | peak |tau| (Nm) | success | worst-10% RMS pos. |\n"
        "|---|---|---|---|---|---|---|---|---|---|---|"
    )
    rows = []
    for r in results:
        s = r["summary"]

        def f(k, scale=1.0, fmt=".3f", s=s):
            return f"{s[k]['mean'] * scale:{fmt}} ± {s[k]['std'] * scale:{fmt}}"

        rows.append(
            f"| {r['label']} | {f('return', fmt='.1f')} | {f('rms_position_error')} | {f('final_position_error')} | "
            f"{f('rms_attitude_error')} | {f('final_attitude_error')} | {f('control_energy', 1e-3, '.1f')} | "
            f"{s['peak_force']['mean']:.0f} | {s['peak_torque']['mean']:.0f} | {100 * s['success_rate']:.0f}% | "
            f"{s['rms_position_error']['cvar10']:.3f} |"
        )
    note = (
        f"\nMean ± std over {results[0]['summary']['episodes']} episodes per model (fixed seeds); success: final "
        f"position error < {SUCCESS_POSITION} m and attitude error < {SUCCESS_ATTITUDE} rad without divergence."
    )
    return head + "\n" + "\n".join(rows) + "\n" + note + "\n"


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
            progress=print) -> dict:  # fmt: skip
    """Evaluate every policy on the same seeds; write ``{env}_table.md``, ``{env}_results.json`` and
    figures into ``out_dir``; returns the results."""
    env_id = env_id_of(env)
    out = Path(out_dir)
    resolved = resolve_specs(specs, env_id, extra_options)  # every spec checked before any work
    results = []
    for spec, policy in zip(specs, resolved, strict=True):
        progress(f"evaluating {spec} on {env_id} ({len(seeds)} seeds)")
        results.append(evaluate_spec(policy, env_id, seeds, record=True, extra_options=extra_options))
    table = markdown_table(results)
    figures = _plot(results, env_id, out)
    write_atomic(out / f"{env_id}_table.md", f"# {env_id}\n\n{table}\n" + "".join(f"![{f}]({f})\n" for f in figures))
    payload = {
        "env": env_id,
        "seeds": list(map(int, seeds)),
        "extra_options": extra_options or {},
        "policies": [{"label": r["label"], "spec": r["spec"], "models": r["models"], "summary": r["summary"],
                      "episodes": {k: v.tolist() for k, v in r["episodes"].items()}} for r in results],
        "figures": figures,
        "provenance": provenance(seeds=list(map(int, seeds))),
    }  # fmt: skip
    write_json_atomic(out / f"{env_id}_results.json", payload)
    return {"table": table, "results": results, "figures": figures}
