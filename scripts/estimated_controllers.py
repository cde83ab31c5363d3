"""Controllers and agents on the estimate (issue 25): each policy on each mission with the observation of
the true state and of the navigation filter's estimate (``observation="estimated"``, every default sensor),
20 evaluation seeds through the harness' evaluate path, and the filter's own error beside them.

    python scripts/estimated_controllers.py [--envs AUVHeave-v0 AUVSurvey-v0] [--policies pid geometric-tuned]
        [--out docs/results/sensors/controllers.json]

A policy is any spec of ``auv-gym evaluate`` (``LABEL=ppo:agents/.../seed*`` pools training seeds: their
episodes are averaged); an agent flies in the action mode it was trained in.

Writes the JSON atomically after each mission (progress on stderr) and prints a Markdown table
(docs/sensors.md, "In the envs"). The estimator's error is measured on the same episodes: a second run
of each policy on an identically seeded core, which replays them bit for bit.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import numpy as np
from gymnasium.utils import seeding

from auv_gym.envs.registry import env_id_of, make_core
from baselines.harness.evaluation import DEFAULT_EVAL_SEEDS
from baselines.harness.specs import evaluate_spec, resolve

ENVS = ("AUVHeave-v0", "AUVSurge-v0", "AUVSurvey-v0", "AUVAttitude-v0")
POLICIES = ("pid", "geometric", "geometric-tuned")
SUMMARY = ("return", "rms_position_error", "rms_attitude_error", "final_position_error", "final_attitude_error")


def estimation_errors(spec: str, env: str, seeds) -> dict:
    """The filter's errors over the episodes :func:`evaluate_spec` plays for ``spec`` on ``env`` with
    ``observation="estimated"`` (the same core, seeds and policy: the same episodes): per episode the RMS
    over its steps of |b - b_hat| (m) and of the attitude angle (rad), and their final values."""
    resolved = resolve(spec, env)
    options = {k: v for k, v in resolved.options.items() if k not in ("observation", "disturbances", "severity")}
    runs = [_estimation_errors(policy, env, list(seeds), options) for policy in resolved.policies]
    return {k: np.mean([run[k] for run in runs], axis=0).tolist() for k in runs[0]}


def _estimation_errors(policy, env: str, seeds: list, options: dict) -> dict:
    core = make_core(env_id_of(env), len(seeds), observation="estimated", **options)
    for i, seed in enumerate(seeds):
        core.rngs[i], _ = seeding.np_random(seed)
        core.reset_one(i)
    n = len(seeds)
    alive, state, starts = np.ones(n, dtype=bool), None, np.ones(n, dtype=bool)
    squares, steps, final = np.zeros((n, 2)), np.zeros(n), np.zeros((n, 2))
    for _ in range(core.mission_steps):
        actions, state = policy.predict(core.obs.copy(), state=state, episode_start=starts, deterministic=True)
        starts = np.zeros(n, dtype=bool)
        _, reasons, truncated = core.step(np.asarray(actions).reshape(n, core.action_dim))
        err = core.estimation_err[:, :2]
        squares[alive] += err[alive] ** 2
        steps[alive] += 1
        final[alive] = err[alive]
        alive &= ~(reasons > 0) & ~truncated
        if not alive.any():
            break
    rms = np.sqrt(squares / np.maximum(steps, 1)[:, None])
    return {"rms_position_estimation_error": rms[:, 0].tolist(), "rms_attitude_estimation_error": rms[:, 1].tolist(),
            "final_position_estimation_error": final[:, 0].tolist(),
            "final_attitude_estimation_error": final[:, 1].tolist()}  # fmt: skip


def measure(envs, policies, seeds, out: Path) -> dict:
    """Every policy on every env in both observation modes; the JSON at ``out`` rewritten after each env."""
    results = {"seeds": list(seeds), "sensors": "auv_gym.sensors.Sensors() (every default)", "envs": {}}
    for env in envs:
        results["envs"][env] = {}
        for spec in policies:
            start = time.perf_counter()
            row = {}
            for mode in ("true", "estimated"):
                summary = evaluate_spec(spec, env, seeds, extra_options={"observation": mode})["summary"]
                row[mode] = {k: summary[k]["mean"] for k in SUMMARY}
                row[mode]["success_rate"] = summary["success_rate"]
                row[mode]["terminated_rate"] = summary["terminated_rate"]
            est = estimation_errors(spec, env, seeds)
            row["estimator"] = {k: float(np.mean(v)) for k, v in est.items()}
            results["envs"][env][spec] = row
            print(f"{env} {spec}: {time.perf_counter() - start:.1f} s", file=sys.stderr, flush=True)
        tmp = out.with_suffix(".tmp")
        tmp.write_text(json.dumps(results, indent=1))
        os.replace(tmp, out)
    return results


def table(results: dict) -> str:
    """The Markdown table of docs/sensors.md."""
    lines = ["| mission | controller | return, true / estimated | RMS position error (m), true / estimated | "
             "RMS attitude error (deg), true / estimated | terminated, estimated | filter RMS error: position (m), "
             "attitude (deg) |", "|---|---|---|---|---|---|---|"]  # fmt: skip
    for env, rows in results["envs"].items():
        for spec, row in rows.items():
            t, e, f = row["true"], row["estimated"], row["estimator"]
            lines.append(f"| {env} | {spec} | {t['return']:.1f} / {e['return']:.1f} | "
                         f"{t['rms_position_error']:.3f} / {e['rms_position_error']:.3f} | "
                         f"{np.degrees(t['rms_attitude_error']):.2f} / {np.degrees(e['rms_attitude_error']):.2f} | "
                         f"{100 * e['terminated_rate']:.0f} % | {f['rms_position_estimation_error']:.3f}, "
                         f"{np.degrees(f['rms_attitude_estimation_error']):.2f} |")  # fmt: skip
    return "\n".join(lines)


def main(argv=None) -> None:
    """The command line (see the module docstring)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--envs", nargs="+", default=list(ENVS))
    parser.add_argument("--policies", nargs="+", default=list(POLICIES))
    parser.add_argument("--out", type=Path, default=Path("docs/results/sensors/controllers.json"))
    args = parser.parse_args(argv)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    results = measure(args.envs, args.policies, DEFAULT_EVAL_SEEDS, args.out)
    print(table(results))


if __name__ == "__main__":
    main()
