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
only to about its own sensitivity, which no tolerance can promise. ``scripts/replay_agents.py``
measures both for every shipped agent and records them in ``docs/results/replay.json``;
``agents/README.md`` and ``docs/results.md`` give the figures and what they do to the published
aggregates.
"""

from __future__ import annotations

import json
import platform
from pathlib import Path

import numpy as np

#: Relative per-episode tolerance of a well-conditioned episode's replay on a CPU family other than the
#: one that trained the agent: 100 times the largest one-ulp sensitivity such an episode may have (a
#: CPU changes each action by a few ulps, not one, and the sensitivity is one sample of the response),
#: eight times a float32 ulp, and still two orders of magnitude below the 4 significant figures the
#: tables print. The largest differences measured are in agents/README.md.
REPLAY_RTOL = 1e-6

#: An episode whose return moves by less than this (relative) when every action moves by one float32
#: ulp is well-conditioned: its loop damps the perturbation to a tenth of an ulp of the return.
WELL_CONDITIONED = 1e-8


def cpu_model() -> str:
    """The CPU's model name (``/proc/cpuinfo`` on Linux; ``platform.processor()`` elsewhere)."""
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


class _OneUlp:
    """A policy whose every action component is moved by one float32 ulp, up on even components and
    down on odd ones (a fixed pattern, so the perturbed run is reproducible)."""

    def __init__(self, policy):
        self.policy = policy

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        actions, state = self.policy.predict(observation, state, episode_start, deterministic)
        actions = np.asarray(actions, dtype=np.float32)
        towards = np.where(np.arange(actions.shape[-1]) % 2 == 0, np.inf, -np.inf).astype(np.float32)
        return np.nextafter(actions, towards), state


def _relative(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.abs(a - b) / np.maximum(np.abs(b), np.finfo(float).tiny)


def sensitivity(folder: str | Path, world: str, seeds) -> np.ndarray:
    """Per episode, the relative change of the return when every action of the agent in ``folder`` moves
    by one float32 ulp (``world``: an evaluation world, as in ``evaluation.json``), on this machine."""
    from .specs import ResolvedSpec, evaluate_spec, resolve

    config = json.loads((Path(folder) / "config.json").read_text())
    extra = None if world == "nominal" else {"disturbances": world}
    spec = resolve(f"{config['algo']}:{folder}", config["env"])
    nudged = ResolvedSpec(spec.spec, spec.label, [_OneUlp(p) for p in spec.policies], spec.options)
    plain = evaluate_spec(spec, config["env"], seeds, extra_options=extra)["episodes"]["return"]
    moved = evaluate_spec(nudged, config["env"], seeds, extra_options=extra)["episodes"]["return"]
    return _relative(np.asarray(moved, dtype=float), np.asarray(plain, dtype=float))


def replay(folder: str | Path, with_sensitivity: bool = False) -> dict:
    """Evaluate the agent in ``folder`` again on the seeds and worlds of its ``evaluation.json``.

    Returns ``{world: {"published": [...], "replayed": [...], "max_abs": d, "max_rel": r, "exact": bool}}``
    with ``max_rel`` the largest ``|replayed - published| / |published|`` over the episodes; with
    ``with_sensitivity``, also ``"sensitivity"``: each episode's :func:`sensitivity`.
    """
    from .specs import evaluate_spec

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
        if with_sensitivity:
            out[world]["sensitivity"] = sensitivity(folder, world, published["seeds"]).tolist()
    return out
