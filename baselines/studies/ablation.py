"""Which part of the "ocean" world a policy's score depends on: one part at a time added to the nominal
world, and one part at a time taken out of "ocean".

The comparison (docs/results.md) found that agents trained in "ocean-train" score higher in the ocean
than in the nominal world they never saw. This study isolates the cause: each policy is evaluated on
the 20 evaluation seeds (1000-1019) in the nominal world, in the nominal world plus one part of
"ocean" (current, external forces, model mismatch, sensor noise, thrusters), in "ocean" without one
part, and in "ocean". A seed draws the same random numbers in every world (each part reads its own
fixed places of the vehicle's random streams), so the columns differ by the part alone. Trained
agents pool their training seeds (a glob), and each cell is the mean over agents of each agent's mean
return; controllers run the episode the benchmark evaluates (``sweeps/benchmark.yml``'s env options:
the attitude mission's 60 s).

Writes docs/results/ablation/ablation.json and ablation.md (a table per env).

    python scripts/ablate_disturbances.py                  # the default agents and the tuned law (~8 min here)
    python scripts/ablate_disturbances.py --envs AUVSurge-v0 --policies geometric-tuned,pid
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time
from pathlib import Path

import numpy as np
import yaml

from auv_gym.disturbances import PRESETS, Disturbances

from ..harness.specs import evaluate_spec, resolve_on_envs
from ..io import provenance, write_atomic, write_json_atomic
from . import REPO_ROOT

AGENTS = REPO_ROOT / "agents"
PARTS = ("current", "external", "mismatch", "sensor_noise", "actuators")
"""The parts of a disturbance world (:class:`auv_gym.disturbances.Disturbances`)."""

ENVS = ("AUVHeave-v0", "AUVSurge-v0", "AUVSurvey-v0", "AUVAttitude-v0")
POLICIES = (
    "geometric-tuned",
    f"ppo=ppo:{AGENTS}/ppo/direct/{{env}}/seed*",
    f"ppo [ocean-train]=ppo:{AGENTS}/ppo/direct/{{env}}/ocean-train/seed*",
    f"td3 [ocean-train]=td3:{AGENTS}/td3/direct/{{env}}/ocean-train/seed*",
    f"sac [ocean-train]=sac:{AGENTS}/sac/direct/{{env}}/ocean-train/seed*",
    f"ppo-residual [ocean-train]=ppo:{AGENTS}/ppo/residual/{{env}}/ocean-train/seed*",
    f"sac-residual [ocean-train]=sac:{AGENTS}/sac/residual/{{env}}/ocean-train/seed*",
)
"""The default policies (``{env}``: the env id): the tuned law and six groups of shipped agents, PPO
trained in either world and every other agent trained in ``ocean-train``. Residual agents have no
attitude-mission folder and are left out there."""


def worlds(base: str = "ocean") -> list[tuple[str, Disturbances | None]]:
    """(column name, world) of the ablation of ``base`` (a preset): nominal, each part alone, ``base``
    without each part, ``base``."""
    full = PRESETS[base]
    on = [p for p in PARTS if getattr(full, p) is not None]
    columns = [("nominal", None)]
    columns += [(f"+{p}", Disturbances(**{p: getattr(full, p)}, name=f"nominal+{p}")) for p in on]
    columns += [(f"{base}-{p}", dataclasses.replace(full, **{p: None}, name=f"{base}-{p}")) for p in on]
    return columns + [(base, full)]


def benchmark_options(env: str) -> dict:
    """The env options the benchmark evaluates ``env`` with (a trained agent brings its own)."""
    spec = yaml.safe_load((REPO_ROOT / "sweeps" / "benchmark.yml").read_text())
    return dict(spec.get("env_options", {}).get(env, {}))


def ablate(policies, envs, seeds, base="ocean", log=print) -> dict:
    """Every policy on every env in every world of :func:`worlds`: ``{env: {label: {column: {"mean":
    mean return, "per_model": each model's mean return}}}}`` (a pool of trained agents: one entry per
    agent). Controllers run with the benchmark's env options (:func:`benchmark_options`)."""
    resolved = resolve_on_envs(policies, envs)  # a residual template is left out on attitude
    results = {}
    for env in envs:
        results[env] = {}
        for spec in resolved[env]:
            options = {} if spec.trained else benchmark_options(env)
            start, row = time.perf_counter(), {}
            for column, world in worlds(base):
                extra = {**options, **({"disturbances": world} if world is not None else {})}
                r = evaluate_spec(spec, env, seeds, extra_options=extra or None)
                per_model = np.asarray(r["episodes"]["return"], dtype=float).reshape(r["models"], len(seeds)).mean(1)
                row[column] = {"mean": float(per_model.mean()), "per_model": per_model.tolist()}
            results[env][spec.label] = row
            log(f"{env} {spec.label}: {len(row)} worlds x {len(seeds)} episodes x {len(spec.policies)} models in "
                f"{time.perf_counter() - start:.0f} s")  # fmt: skip
    return results


def markdown(results: dict, base: str, seeds) -> str:
    """A table per env: a row per policy, a column per world, the mean return."""
    lines = [f"# Ablation of the {base!r} world: which part a policy's return depends on\n",
             f"Mean return over the evaluation seeds {seeds[0]}-{seeds[-1]} (for a pool of trained agents, the "
             f"mean over agents of each agent's mean). `+part`: the nominal world with that part of {base!r} "
             f"alone; `{base}-part`: {base!r} without it. Generated by scripts/ablate_disturbances.py.\n"]  # fmt: skip
    for env, rows in results.items():
        if not rows:
            continue
        columns = list(next(iter(rows.values())))
        lines += [f"\n## {env}\n", "| policy | " + " | ".join(f"`{c}`" for c in columns) + " |",
                  "|---|" + "---|" * len(columns)]  # fmt: skip
        lines += [f"| {label} | " + " | ".join(f"{row[c]['mean']:.1f}" for c in columns) + " |"
                  for label, row in rows.items()]  # fmt: skip
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    """The ablation's command line (``python scripts/ablate_disturbances.py --help``); the exit code."""
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--policies", default=",".join(POLICIES), help="comma-separated specs ({env}: the env id)")
    parser.add_argument("--envs", default=",".join(ENVS), help="comma-separated env ids")
    parser.add_argument("--world", default="ocean", choices=[w for w in PRESETS if w != "nominal"])
    parser.add_argument("--episodes", type=int, default=20, help="evaluation seeds from --seed (default 20)")
    parser.add_argument("--seed", type=int, default=1000, help="first evaluation seed (default 1000)")
    parser.add_argument("--out", default=str(REPO_ROOT / "docs" / "results" / "ablation"))
    args = parser.parse_args(argv)
    if args.episodes < 1 or args.seed < 0:
        print(f"ablate: error: --episodes must be >= 1 and --seed >= 0, got {args.episodes}, {args.seed}",
              file=sys.stderr)  # fmt: skip
        return 2
    seeds = list(range(args.seed, args.seed + args.episodes))
    try:
        results = ablate([p.strip() for p in args.policies.split(",") if p.strip()],
                         [e.strip() for e in args.envs.split(",") if e.strip()], seeds, args.world)  # fmt: skip
    except ValueError as exc:
        print(f"ablate: error: {exc}", file=sys.stderr)
        return 2
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    write_json_atomic(out / "ablation.json", {"world": args.world, "seeds": seeds, "envs": results,
                                              "provenance": provenance(seeds)})  # fmt: skip
    write_atomic(out / "ablation.md", markdown(results, args.world, seeds))
    print(f"wrote {out / 'ablation.json'} and {out / 'ablation.md'}")
    return 0
