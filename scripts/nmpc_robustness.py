"""The NMPC's robustness curves: ``nmpc`` at each severity of the ``"ocean"`` world, beside the published curves.

    python scripts/nmpc_robustness.py                            # the three SE(3) missions (resumable)
    python scripts/nmpc_robustness.py --envs AUVHeave-v0 --episodes 10

The study is :mod:`baselines.studies.robustness`'s (the same seeds 1000-..., the same draws at every severity,
``auv_gym.disturbances.scaled``), run for ``nmpc`` alone, so that the published ``docs/results/robustness/``
stays as it is. Severities 0 and 1 are the nominal and ocean worlds, which the benchmark has already evaluated on
the same seeds (``docs/results/nmpc/<env>_<world>.json``, scripts/nmpc_benchmark.py): their episodes are read from
there, not run again (the published curves' severity-1 cells equal the published ocean evaluation to the bit, and
so do the severity-0 cells the nominal one). The other severities are evaluated here, each (env, severity) written
atomically to ``docs/results/nmpc/robustness/episodes.json`` as it finishes.

For each env whose every severity is done, the published baselines' curves (their per-episode values, restricted
to the same seeds) and the NMPC's go into ``robustness.json``, ``robustness.md`` and ``ENV_robustness.png`` in the
same folder, drawn by the study's own :func:`~baselines.studies.robustness.markdown` and
:func:`~baselines.studies.robustness.plot`.
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

import numpy as np

from baselines.harness.specs import evaluate_spec, resolve
from baselines.io import provenance, write_atomic, write_json_atomic
from baselines.studies.robustness import ENVS, SEVERITIES, markdown, plot

DOCS = Path(__file__).resolve().parents[1] / "docs"
OUT = DOCS / "results" / "nmpc" / "robustness"
PUBLISHED = DOCS / "results" / "robustness" / "robustness.json"
BENCHMARK = DOCS / "results" / "nmpc"
WORLD = "ocean"
FROM_BENCHMARK = {0.0: "nominal", 1.0: "ocean"}
"""The severities whose episodes the benchmark's files hold: the world each is."""
KEYS = ("return", "rms_position_error", "terminated")


def _episodes(record: dict, seeds: list[int]) -> dict:
    """The per-episode ``KEYS`` of an evaluation record for ``seeds`` (which it must hold, in its order)."""
    index = {int(s): i for i, s in enumerate(record["seed"] if "seed" in record else record["seeds"])}
    missing = [s for s in seeds if s not in index]
    if missing:
        raise ValueError(f"seeds {missing} are not in the record")
    return {k: [float(record[k][index[s]]) for s in seeds] for k in KEYS}


def evaluate(env: str, severity: float, seeds: list[int]) -> dict:
    """``nmpc``'s episodes on ``env`` at ``severity`` of the ocean world, with the wall and CPU time."""
    options = {"disturbances": WORLD, "severity": severity}
    spec = resolve("nmpc", env, 0.05, None, options)
    start, cpu, load = time.perf_counter(), time.process_time(), os.getloadavg()[0]
    r = evaluate_spec(spec, env, seeds, extra_options=options)
    episodes = {k: np.asarray(r["episodes"][k], dtype=float).tolist() for k in KEYS}
    return {**episodes, "seeds": seeds, "wall_s": time.perf_counter() - start, "cpu_s": time.process_time() - cpu,
            "load_average": [load, os.getloadavg()[0]]}  # fmt: skip


def curve(episodes_by_severity: dict, severities: list[float], spec: str, trained: bool = False, models: int = 1):
    """A curve in the study's format from ``{severity: {key: per-episode list}}``."""
    c = {"spec": spec, "trained": trained, "severities": severities, "models": models, "episodes": {}}
    for key in KEYS:
        c[key] = {"mean": [], "std": []}
    for s in severities:
        e = episodes_by_severity[s]
        c["episodes"][f"{s:g}"] = {k: list(e[k]) for k in KEYS}
        for key in KEYS:
            v = np.asarray(e[key], dtype=float)
            c[key]["mean"].append(float(v.mean()))
            c[key]["std"].append(float(v.std()))
    return c


def published_curves(env: str, seeds: list[int], severities: list[float]) -> dict:
    """The published controllers' curves on ``env`` (not the pooled agents), restricted to ``seeds``."""
    payload = json.loads(PUBLISHED.read_text())
    index = [payload["seeds"].index(s) for s in seeds]
    out = {}
    for label, c in payload["envs"][env].items():
        if c.get("trained"):
            continue
        by = {s: {k: [c["episodes"][f"{s:g}"][k][i] for i in index] for k in KEYS} for s in severities}
        out[label] = curve(by, severities, c["spec"])
    return out


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--envs", nargs="+", default=list(ENVS))
    parser.add_argument("--episodes", type=int, default=20, help="episodes per severity, seeds 1000-... (default 20)")
    args = parser.parse_args(argv)
    if not 1 <= args.episodes <= 20:
        raise SystemExit("--episodes must be 1-20 (the benchmark's seeds 1000-1019)")
    seeds = list(range(1000, 1000 + args.episodes))
    severities = list(SEVERITIES)
    OUT.mkdir(parents=True, exist_ok=True)
    store = OUT / "episodes.json"
    done = json.loads(store.read_text()) if store.exists() else {}
    for env in args.envs:
        for s in severities:
            key = f"{env} {s:g}"
            if s in FROM_BENCHMARK or (key in done and done[key]["seeds"][: len(seeds)] == seeds):
                continue
            print(f"{env} severity {s:g}: {len(seeds)} episodes ...", flush=True)
            done[key] = evaluate(env, s, seeds)
            write_json_atomic(store, done)
            d = done[key]
            print(f"  return {np.mean(d['return']):.1f}, {d['wall_s']:.0f} s wall, {d['cpu_s']:.0f} s CPU, "
                  f"load {d['load_average'][0]:.1f} / {d['load_average'][1]:.1f}", flush=True)  # fmt: skip
    results = {}
    for env in ENVS:
        keys = [f"{env} {s:g}" for s in severities if s not in FROM_BENCHMARK]
        if not all(k in done and done[k]["seeds"][: len(seeds)] == seeds for k in keys):
            continue
        by = {}
        for s in severities:
            if s in FROM_BENCHMARK:
                record = json.loads((BENCHMARK / f"{env}_{FROM_BENCHMARK[s]}.json").read_text())["episodes"]
            else:
                record = done[f"{env} {s:g}"]
            by[s] = _episodes(record, seeds)
        results[env] = {**published_curves(env, seeds, severities), "nmpc": curve(by, severities, "nmpc")}
    if not results:
        return
    payload = {"world": WORLD, "severities": severities, "seeds": seeds, "envs": results,
               "provenance": provenance(seeds)}  # fmt: skip
    write_json_atomic(OUT / "robustness.json", payload)
    write_atomic(OUT / "robustness.md", markdown(payload))
    for env in results:
        plot(results[env], env, WORLD, len(seeds), OUT / f"{env}_robustness.png")
    print(markdown(payload), flush=True)


if __name__ == "__main__":
    main()
