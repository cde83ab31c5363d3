"""The cost of one control step of each kind of policy, beside the NMPC's: a micro-benchmark.

    python scripts/nmpc_step_cost.py            # writes docs/results/nmpc/step_cost.json

Each policy (a spec of ``auv-gym evaluate``) is resolved on AUVHeave-v0 and its ``predict`` called on one
vehicle's observation (a random initial error, seed 0), first 5 times to warm up (the NMPC's first solve is its
cold start), then ``calls`` times on the same observation, carrying its recurrent state: the wall clock and the
process's CPU time per call, with the load average. One thread (torch's too). The NMPC's steady solve here is its
warm RTI step; its per-episode medians and p99s, cold starts included, are scripts/nmpc_benchmark.py's.
"""

from __future__ import annotations

import os
import time
from pathlib import Path

from baselines.harness.specs import resolve
from baselines.io import provenance, write_json_atomic

OUT = Path(__file__).resolve().parents[1] / "docs" / "results" / "nmpc" / "step_cost.json"
SPECS = {"pid": 2000, "geometric-tuned": 2000, "ppo-residual=ppo:agents/ppo/residual/AUVHeave-v0/seed0": 2000,
         "nmpc": 200}  # fmt: skip
"""Each spec and its timed calls."""


def main() -> None:
    import torch

    from auv_gym.envs.registry import make_core

    torch.set_num_threads(1)
    core = make_core("AUVHeave-v0")
    core.reset_one(0)
    obs = core.obs.copy()
    rows = {}
    for spec, calls in SPECS.items():
        resolved = resolve(spec, "AUVHeave-v0")
        policy, state = resolved.policies[0], None
        for _ in range(5):
            _, state = policy.predict(obs, state=state)
        load, wall, cpu = os.getloadavg()[0], time.perf_counter(), time.process_time()
        for _ in range(calls):
            _, state = policy.predict(obs, state=state)
        rows[resolved.label] = {"calls": calls, "wall_ms": 1e3 * (time.perf_counter() - wall) / calls,
                                "cpu_ms": 1e3 * (time.process_time() - cpu) / calls,
                                "load_average": [load, os.getloadavg()[0]]}  # fmt: skip
        print(f"{resolved.label}: {rows[resolved.label]['cpu_ms']:.3f} ms CPU per step", flush=True)
    write_json_atomic(OUT, {"env": "AUVHeave-v0", "policies": rows, "provenance": provenance([0])})


if __name__ == "__main__":
    main()
