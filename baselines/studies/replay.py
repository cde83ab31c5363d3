"""Replay shipped agents against the per-episode returns they published, and say how close they come.

What "reproduces" means for a trained agent. The physics and the controllers compute in float64 with
numba code whose results do not depend on the CPU (``tests/test_kernel_simd.py``), so their published
numbers come back bit for bit on any x86-64 machine. An agent's network does not: torch's CPU kernels
evaluate the float32 matrix products with the instruction set the CPU offers (AVX-512 on the Xeon that
trained the shipped agents, AVX2 on an AMD EPYC), and the two paths sum in different orders. Each
action then differs by a few float32 ulps (relative 1e-7), the closed loop carries that difference
through the episode, and the return moves by about as much.

How far the return moves depends on the episode. Where the closed loop is stable, it damps the
difference: a float32 ulp is 1.2e-7 relative, and the return's relative change stays below that.
Where it is not (an agent that chatters between its limits, or flies out of its training world), a
one-ulp change flips later actions and the episode goes elsewhere. :func:`sensitivity` measures this
on the machine at hand: the relative change of each episode's return when every action is moved by one
float32 ulp. An episode is *well-conditioned* when that change is below :data:`WELL_CONDITIONED`.

So a replay is bit for bit on the CPU family that trained the agent; on any other, every
well-conditioned episode agrees within :data:`REPLAY_RTOL` (relative), and an ill-conditioned one
only to about its own sensitivity, which no tolerance can promise.

    python scripts/replay_agents.py             # every shipped agent (about 30 min on 2 cores)
    python scripts/replay_agents.py agents/ppo/direct/AUVHeave-v0/seed0 ...

replays the agents on this machine and updates ``docs/results/replay.json``: per CPU model, per agent
and evaluation world, the replayed returns, the largest absolute and relative difference of an
episode's return and whether the replay is bit for bit; where some episode is off by more than
:data:`REPLAY_RTOL`, every episode's sensitivity (``unexplained`` counts the off episodes that are
well-conditioned: it must be 0); and what the replays do to the summary's tables. The file is
rewritten atomically after each agent, and an agent already measured on this CPU is skipped, so an
interrupted run resumes. ``agents/README.md`` and ``docs/results.md`` give the figures.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
from scipy.stats import trim_mean

from ..io import cpu_model, provenance, write_json_atomic
from . import REPO_ROOT

OUT = REPO_ROOT / "docs" / "results" / "replay.json"
"""The record of every shipped agent's replay, per CPU model (``python scripts/replay_agents.py``)."""
SUMMARY = REPO_ROOT / "docs" / "results" / "summary.json"

#: Relative per-episode tolerance of a well-conditioned episode's replay on a CPU family other than the
#: one that trained the agent: 100 times the largest one-ulp sensitivity such an episode may have (a
#: CPU changes each action by a few ulps, not one, and the sensitivity is one sample of the response),
#: eight times a float32 ulp, and still two orders of magnitude below the 4 significant figures the
#: tables print. The largest differences measured are in agents/README.md.
REPLAY_RTOL = 1e-6

#: An episode whose return moves by less than this (relative) when every action moves by one float32
#: ulp is well-conditioned: its loop damps the perturbation to a tenth of an ulp of the return.
WELL_CONDITIONED = 1e-8


class _OneUlp:
    """A policy whose every action component is moved by one float32 ulp: up on the components of
    parity ``phase`` and down on the others (a fixed pattern, so the perturbed run is reproducible)."""

    def __init__(self, policy, phase: int):
        self.policy, self.phase = policy, phase

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        actions, state = self.policy.predict(observation, state, episode_start, deterministic)
        actions = np.asarray(actions, dtype=np.float32)
        up = np.arange(actions.shape[-1]) % 2 == self.phase
        return np.nextafter(actions, np.where(up, np.inf, -np.inf).astype(np.float32)), state


def _relative(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.abs(a - b) / np.maximum(np.abs(b), np.finfo(float).tiny)


def sensitivity(folder: str | Path, world: str, seeds) -> np.ndarray:
    """Per episode, the relative change of the return when every action of the agent in ``folder`` moves
    by one float32 ulp (``world``: an evaluation world, as in ``evaluation.json``), on this machine: the
    larger of two mirrored patterns, since one pattern alone can happen to cancel in an unstable loop."""
    from ..harness.specs import ResolvedSpec, evaluate_spec, resolve

    config = json.loads((Path(folder) / "config.json").read_text())
    extra = None if world == "nominal" else {"disturbances": world}
    spec = resolve(f"{config['algo']}:{folder}", config["env"])
    plain = np.asarray(evaluate_spec(spec, config["env"], seeds, extra_options=extra)["episodes"]["return"])
    out = np.zeros(len(plain))
    for phase in (0, 1):
        nudged = ResolvedSpec(spec.spec, spec.label, [_OneUlp(p, phase) for p in spec.policies], spec.options)
        moved = np.asarray(evaluate_spec(nudged, config["env"], seeds, extra_options=extra)["episodes"]["return"])
        out = np.maximum(out, _relative(moved.astype(float), plain.astype(float)))
    return out


def replay(folder: str | Path) -> dict:
    """Evaluate the agent in ``folder`` again on the seeds and worlds of its ``evaluation.json``.

    Returns ``{world: {"published": [...], "replayed": [...], "max_abs": d, "max_rel": r, "exact": bool}}``
    with ``max_rel`` the largest ``|replayed - published| / |published|`` over the episodes.
    """
    from ..harness.specs import evaluate_spec

    folder = Path(folder)
    record_path = folder / "evaluation.json"
    if not record_path.is_file():
        raise ValueError(f"folder {str(folder)!r}: no evaluation.json (only benchmark agents publish episodes)")
    record = json.loads(record_path.read_text())["worlds"]
    config = json.loads((folder / "config.json").read_text())
    out = {}
    for world, published in record.items():
        extra = None if world == "nominal" else {"disturbances": world}
        result = evaluate_spec(f"{config['algo']}:{folder}", config["env"], published["seeds"], extra_options=extra)
        replayed = np.asarray(result["episodes"]["return"], dtype=float)
        expected = np.asarray(published["episodes"]["return"], dtype=float)
        out[world] = {
            "published": expected.tolist(),
            "replayed": replayed.tolist(),
            "max_abs": float(np.abs(replayed - expected).max()),
            "max_rel": float(_relative(replayed, expected).max()),
            "exact": bool(np.array_equal(replayed, expected)),
        }
    return out


# --------------------------------------------------------------------------- every shipped agent


def shipped_agents() -> list[str]:
    """Every agent folder of the first edition under agents/ that publishes per-episode returns,
    repo-relative, sorted (the second edition's, ``agents/edition2/``, are still being trained: their
    replay record comes with their edition)."""
    agents = REPO_ROOT / "agents"
    return sorted(str(p.parent.relative_to(REPO_ROOT)) for p in agents.rglob("evaluation.json")
                  if p.relative_to(agents).parts[0] != "edition2")  # fmt: skip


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
    """The published returns of one agent folder (repo-relative), per evaluation world."""
    worlds = json.loads((REPO_ROOT / folder / "evaluation.json").read_text())["worlds"]
    return {world: w["episodes"]["return"] for world, w in worlds.items()}


def measure(folder: str, done: dict | None) -> dict:
    """The record of one agent: its replay (unless ``done`` has it) and, in each world where an episode
    is off by more than REPLAY_RTOL, every episode's one-ulp sensitivity."""
    keys = ("max_abs", "max_rel", "exact", "replayed")
    out = done or {w: {k: r[k] for k in keys} for w, r in replay(REPO_ROOT / folder).items()}
    worlds = json.loads((REPO_ROOT / folder / "evaluation.json").read_text())["worlds"]
    for world, r in out.items():
        if "sensitivity" not in r and any(_off(r, worlds[world]["episodes"]["return"])):
            r["sensitivity"] = sensitivity(REPO_ROOT / folder, world, worlds[world]["seeds"]).tolist()
    return out


def _measured(record: dict, folder: str) -> bool:
    """Whether an agent's record is complete: its sensitivities measured wherever an episode is off."""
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
    """``scripts/replay_agents.py``: replay the agents named (default: every shipped one), update the record."""
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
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
