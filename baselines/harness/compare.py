"""Comparing policies on one env: a markdown table, a JSON file and one figure per metric.

Policy specifications (``--policies`` of ``auv-gym compare``; ``LABEL=SPEC`` sets the label):

- ``open-loop``: feed-forward inverse dynamics; ``pid``: the tuned PID baseline;
- ``geometric``: the thesis' geometric law with the thesis' gains; ``geometric-tuned``: with the
  package's tuned gains (``auv_gym/tuned_gains.json``);
- ``ppo:PATH`` (or ``sac:``, ``td3:``, or a bare PATH): trained run folder(s) or model file(s); a
  glob (``runs/heave/ppo_s*``) pools the episodes of several training seeds. Runs trained in residual
  mode are evaluated in residual mode (their ``config.json`` says so).
"""

from __future__ import annotations

import glob
from pathlib import Path

import numpy as np

from auv_gym.control import load_gains
from auv_gym.envs.vector import ENV_IDS, MISSION_OF_ID
from auv_gym.io import provenance, save_figure_atomic, write_atomic, write_json_atomic
from auv_gym.missions import get_mission

from .evaluation import DEFAULT_EVAL_SEEDS, SUCCESS_ATTITUDE, SUCCESS_POSITION, aggregate, run_episodes
from .pid import PIDController
from .policies import GeometricController, OpenLoopController

BUILTIN = ("open-loop", "pid", "geometric", "geometric-tuned")


def env_id_of(env: str) -> str:
    env_id = env if env in MISSION_OF_ID else ENV_IDS.get(env, env)
    if env_id not in MISSION_OF_ID:
        raise ValueError(f"unknown environment {env!r}; choose one of {sorted(MISSION_OF_ID)}")
    return env_id


def resolve(spec: str, env: str, control_dt: float = 0.05) -> tuple[str, list, dict]:
    """(label, [policies], env options) for a policy specification on ``env`` (``control_dt``: the
    env's control interval, which the PID's integrals need)."""
    label, _, body = spec.rpartition("=") if "=" in spec else ("", "", spec)
    env_id = env_id_of(env)
    mission = get_mission(MISSION_OF_ID[env_id])
    if body == "open-loop":
        return label or body, [OpenLoopController(mission)], {}
    if body == "pid":
        return label or body, [PIDController(mission, control_dt=control_dt)], {}
    if body == "geometric":
        return label or body, [GeometricController(mission)], {}
    if body == "geometric-tuned":
        return label or body, [GeometricController(mission, gains=load_gains(mission.gains, "tuned"))], {}
    from .training import ALGOS, TrainedPolicy

    prefix, sep, path = body.partition(":")
    if not sep or prefix not in ALGOS:
        prefix, path = "", body
    paths = sorted(glob.glob(path)) or [path]
    if not any(Path(p).exists() for p in paths):
        raise ValueError(f"unknown policy {spec!r}: not one of {list(BUILTIN)} and no model at {path!r}")
    policies = [TrainedPolicy(p) for p in paths]
    for p in policies:
        if p.env != env_id:
            raise ValueError(f"model {paths[0]} was trained on {p.env}, not {env_id}")
        if prefix and p.config["algo"] != prefix:
            raise ValueError(f"model {paths[0]} is a {p.config['algo']} model, not {prefix}")
    options = policies[0].env_options
    default = f"{policies[0].config['algo']}" + (" residual" if options.get("action_mode") == "residual" else "")
    return label or default, policies, options


def evaluate_spec(spec: str, env: str, seeds=DEFAULT_EVAL_SEEDS, record=False, extra_options=None) -> dict:
    """Evaluate a policy specification on the seeds: pooled per-episode metrics and aggregates."""
    label, policies, options = resolve(spec, env, (extra_options or {}).get("control_dt", 0.05))
    # Evaluation conditions (e.g. disturbances) override those a model was trained under.
    options = {k: v for k, v in options.items() if k != "disturbances"}
    runs = [run_episodes(p, env_id_of(env), seeds, {**options, **(extra_options or {})}, record=record)
            for p in policies]  # fmt: skip
    pooled = {k: np.concatenate([r[k] for r in runs]) for k in runs[0] if k != "series"}
    out = {"label": label, "spec": spec, "models": len(policies), "episodes": pooled, "summary": aggregate(pooled)}
    if record:
        out["series"] = {k: np.concatenate([r["series"][k] for r in runs], axis=1) for k in runs[0]["series"]}
    return out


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
    results = []
    for spec in specs:
        progress(f"evaluating {spec} on {env_id} ({len(seeds)} seeds)")
        results.append(evaluate_spec(spec, env_id, seeds, record=True, extra_options=extra_options))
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
