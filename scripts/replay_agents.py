"""Replay every shipped agent on this CPU and record how far its returns are from the published ones.

    python scripts/replay_agents.py                 # all agents with an evaluation.json (about 10 min)
    python scripts/replay_agents.py agents/ppo/direct/AUVHeave-v0/seed0 ...

Writes ``docs/results/replay.json``: per CPU model, per agent and evaluation world, the replayed returns,
the largest absolute and relative difference of an episode's return and whether the replay is bit for bit;
where some episode differs by more than ``REPLAY_RTOL``, also each episode's one-ulp sensitivity (the
explanation: such an episode must be ill-conditioned, and ``unexplained`` counts those that are not). The file is
rewritten atomically after each agent and an agent already measured on this CPU is skipped, so an
interrupted run resumes. ``baselines.harness.replay`` says why a replay on another CPU family is close
but not exact, and derives the tolerance the tests apply.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
from scipy.stats import trim_mean

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from baselines.harness.replay import REPLAY_RTOL, WELL_CONDITIONED, cpu_model, replay, sensitivity  # noqa: E402
from baselines.io import provenance, write_json_atomic  # noqa: E402

OUT = ROOT / "docs" / "results" / "replay.json"
SUMMARY = ROOT / "docs" / "results" / "summary.json"


def shipped_agents() -> list[str]:
    """Every agent folder under agents/ that publishes per-episode returns, repo-relative, sorted."""
    return sorted(str(p.parent.relative_to(ROOT)) for p in (ROOT / "agents").rglob("evaluation.json"))


def _off(record: dict, published: list) -> list[bool]:
    """Per episode of one (agent, world) record: whether its replay differs by more than REPLAY_RTOL."""
    return [abs(r - p) > REPLAY_RTOL * abs(p) for r, p in zip(record["replayed"], published, strict=True)]


def worst(agents: dict) -> dict:
    """Over every agent and world of one CPU: the largest differences, how many replays were exact, how
    many episodes were off by more than REPLAY_RTOL, and how many of those were well-conditioned."""
    rows = [(folder, world, r) for folder, worlds in agents.items() for world, r in worlds.items()]
    top = max(rows, key=lambda row: row[2]["max_rel"])
    off = unexplained = episodes = 0
    for folder, world, r in rows:
        flags = _off(r, _published(folder)[world])
        episodes += len(flags)
        off += sum(flags)
        moved = r.get("sensitivity", [0.0] * len(flags))
        unexplained += sum(f and m < WELL_CONDITIONED for f, m in zip(flags, moved, strict=True))
    return {
        "max_rel": top[2]["max_rel"], "max_rel_at": f"{top[0]} ({top[1]})",
        "max_abs": max(r["max_abs"] for *_, r in rows),
        "replays": len(rows), "exact": sum(r["exact"] for *_, r in rows),
        "episodes": episodes, "off_tolerance": off, "unexplained": unexplained,
    }  # fmt: skip


def _published(folder: str) -> dict:
    worlds = json.loads((ROOT / folder / "evaluation.json").read_text())["worlds"]
    return {world: w["episodes"]["return"] for world, w in worlds.items()}


def measure(folder: str, done: dict | None) -> dict:
    """The record of one agent: its replay (unless ``done`` has it) and, in each world where an episode
    is off by more than REPLAY_RTOL, every episode's one-ulp sensitivity."""
    keys = ("max_abs", "max_rel", "exact", "replayed")
    out = done or {w: {k: r[k] for k in keys} for w, r in replay(ROOT / folder).items()}
    worlds = json.loads((ROOT / folder / "evaluation.json").read_text())["worlds"]
    for world, r in out.items():
        if "sensitivity" not in r and any(_off(r, worlds[world]["episodes"]["return"])):
            r["sensitivity"] = sensitivity(ROOT / folder, world, worlds[world]["seeds"]).tolist()
    return out


def _measured(record: dict, folder: str) -> bool:
    published = _published(folder)
    return all("sensitivity" in r or not any(_off(r, published[w])) for w, r in record.items())


def table_shift(agents: dict) -> dict:
    """What the replays on this CPU do to the published tables: each agent entry of the summary whose
    agents were all replayed, recomputed from the replayed per-seed means (IQM: the 25 % trimmed mean,
    as the summary has it). The largest relative shift, and the cells that would print otherwise."""
    entries = json.loads(SUMMARY.read_text())["entries"]
    largest, changed, counted = (0.0, None), [], 0
    for e in entries:
        if not e["agents"] or any(a not in agents for a in e["agents"]):
            continue
        counted += 1
        means = [float(np.mean(agents[a][e["world"]]["replayed"])) for a in e["agents"]]
        label = f"{e['policy']} on {e['env']} ({e['world']})"
        for key, value in (("iqm_return", float(trim_mean(means, 0.25))), ("mean_return", float(np.mean(means)))):
            shift = abs(value - e[key]) / abs(e[key])
            largest = max(largest, (shift, f"{key} of {label}"), key=lambda x: x[0])
            if f"{value:.1f}" != f"{e[key]:.1f}":
                changed.append(f"{key} of {label}: {e[key]:.1f} -> {value:.1f}")
    return {
        "entries": counted,
        "max_rel_shift": largest[0],
        "max_rel_shift_at": largest[1],
        "printed_otherwise": changed,
    }


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("folders", nargs="*", help="agent folders (default: every shipped agent)")
    parser.add_argument("--out", type=Path, default=OUT, help="the record to update (default: %(default)s)")
    args = parser.parse_args(argv)
    folders = args.folders or shipped_agents()
    record = json.loads(args.out.read_text()) if args.out.exists() else {"cpus": {}}
    record["tolerance_rel"] = REPLAY_RTOL
    cpu = cpu_model()
    entry = record["cpus"].setdefault(cpu, {"agents": {}})
    entry["provenance"] = provenance()
    for k, folder in enumerate(folders, 1):
        done = entry["agents"].get(folder)
        if done is not None and _measured(done, folder):
            continue
        entry["agents"][folder] = measure(folder, done)
        entry["worst"] = worst(entry["agents"])
        write_json_atomic(args.out, record)
        rel = max(r["max_rel"] for r in entry["agents"][folder].values())
        print(f"[{k}/{len(folders)}] {folder}: max relative difference {rel:.2e}", flush=True)
    if entry["agents"]:
        entry["tables"] = table_shift(entry["agents"])
        write_json_atomic(args.out, record)
        t = entry["tables"]
        print(f"tables: {t['entries']} agent entries recomputed, largest relative shift {t['max_rel_shift']:.1e} "
              f"({t['max_rel_shift_at']}), {len(t['printed_otherwise'])} printed cells would change")  # fmt: skip
        w = worst({f: entry["agents"][f] for f in folders if f in entry["agents"]})
        print(f"{cpu}: {w['exact']}/{w['replays']} replays bit for bit; worst relative difference {w['max_rel']:.2e} "
              f"at {w['max_rel_at']}; {w['off_tolerance']}/{w['episodes']} episodes off by more than "
              f"{REPLAY_RTOL:g}, {w['unexplained']} of them well-conditioned")  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
