"""Off-policy backends side by side: SB3 (PyTorch) against SBX (stable-baselines3 in JAX) for SAC and TD3 on
AUVHeave-v0, at the same settings, and the env steps each fits into 10 minutes of one core.

Every run trains from scratch in its own process, pinned to one CPU core (``os.sched_setaffinity``), with
torch and XLA held to one thread, so the figure is per core whatever else the machine runs. The settings are
the shipped ``baselines/hyperparams/sac.yml`` / ``td3.yml`` entry of AUVHeave-v0 (4 envs, train_freq 4,
batch 256, observation normalisation), with the networks and gradient steps of the case: update-to-data
(UTD) 0.5 is 8 gradient steps per 16 transitions, 0.25 is 4. The runs are interleaved: each round runs
every case once, SB3 and SBX of a case back to back, the one that goes first alternating between rounds,
so a change of machine load falls on both; the load average is recorded around each run.

Measured per run: the steady training rate (env steps/s of wall time between the end of the first 1,000
training steps and the end, so JIT compilation and the cheap pre-``learning_starts`` steps are outside
it), the CPU seconds per wall second (about 1: the run had its core), the whole ``learn`` wall time and
the fixed cost ``learn wall - steps / rate``: compilation and start-up, less the time saved by the cheap
steps before ``learning_starts`` (so it can be negative where nothing compiles). The 10-minute budget of a case is
``(600 s - fixed cost) * rate``, using the median of the rounds, at the measured wall rate and, in CPU
seconds, at the rate per CPU second (``steps_in_10_min_of_a_free_core``: a core not shared; the load the other
users of this machine put on it shows as CPU seconds per wall second below 1); it leaves out the harness' periodic
evaluations and checkpoints (a few seconds, estimated; ``auv-gym train`` records a run's whole wall time).

Usage: python scripts/bench_offpolicy.py [--rounds 3] [--timesteps 6000] [--out docs/results/edition2/offpolicy.json]
(40 minutes here at a load average of 8 on 2 cores; needs the sbx extra). Results are rewritten atomically
after every run; ``--summarise`` recomputes the summary of a results file.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time

ENV_ID = "AUVHeave-v0"
LEARNING_STARTS = 1000
WARMUP_TRAINING_STEPS = 1000  # training steps after learning_starts left out of the steady rate
TRANSITIONS_PER_CALL = 16  # 4 envs x train_freq 4
BUDGET_S = 600.0
CASES = [  # (algorithm, update-to-data ratio, hidden layer widths)
    ("sac", 0.5, (128, 128)),
    ("td3", 0.5, (128, 128)),
    ("sac", 0.25, (128, 128)),
    ("td3", 0.25, (128, 128)),
    ("sac", 0.5, (256, 256)),  # the cost of the next network size up, for the choice of net_arch
]
BACKENDS = ("sb3", "sbx")


def single_thread_env() -> dict:
    """The environment of a child: XLA's CPU backend and the BLAS/OpenMP pools at one thread."""
    env = dict(os.environ)
    flags = env.get("XLA_FLAGS", "")
    if "xla_cpu_multi_thread_eigen" not in flags:
        env["XLA_FLAGS"] = f"{flags} --xla_cpu_multi_thread_eigen=false intra_op_parallelism_threads=1".strip()
    env.update(OMP_NUM_THREADS="1", MKL_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1")
    return env


def child(case: dict) -> dict:
    """Train one case in this process (pinned to ``case["cpu"]``) and return its measurement."""
    os.sched_setaffinity(0, {case["cpu"]})
    import numpy as np
    import torch

    torch.set_num_threads(1)
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.vec_env import VecMonitor, VecNormalize

    from auv_gym.envs.sb3 import AUVSB3VecEnv
    from baselines.harness.training import load_hyperparams, model_kwargs
    from baselines.policies.rl import algo_class

    algo = case["algo"] if case["backend"] == "sb3" else f"sbx-{case['algo']}"
    hp = load_hyperparams(case["algo"], ENV_ID)  # the SB3 entry: both backends run the same settings
    hp.update(learning_starts=LEARNING_STARTS, train_freq=4, n_envs=4,
              gradient_steps=round(case["utd"] * TRANSITIONS_PER_CALL),
              policy_kwargs=f"dict(net_arch={list(case['net_arch'])})")  # fmt: skip
    venv = AUVSB3VecEnv(ENV_ID, hp["n_envs"])
    venv.seed(0)
    venv = VecNormalize(VecMonitor(venv), norm_obs=True, norm_reward=False, gamma=hp["gamma"])
    model = algo_class(algo)("MlpPolicy", venv, seed=0, device="cpu", verbose=0,
                             **model_kwargs(hp, venv.action_space.shape[0], algo))  # fmt: skip
    marks = []

    class Marks(BaseCallback):
        def _on_step(self) -> bool:
            marks.append((self.num_timesteps, time.perf_counter(), time.process_time()))
            return True

    start, start_cpu = time.perf_counter(), time.process_time()
    model.learn(total_timesteps=case["timesteps"], callback=Marks())
    wall, cpu = time.perf_counter() - start, time.process_time() - start_cpu
    steps = np.array([m[0] for m in marks])
    first = int(np.searchsorted(steps, LEARNING_STARTS + WARMUP_TRAINING_STEPS))
    (n0, t0, c0), (n1, t1, c1) = marks[first], marks[-1]
    rate = (n1 - n0) / (t1 - t0)
    return {"algo": algo, "steps": int(model.num_timesteps), "steady_steps_per_s": rate,
            "steady_cpu_per_wall": (c1 - c0) / (t1 - t0), "learn_wall_s": wall, "learn_cpu_s": cpu,
            "fixed_cost_s": wall - model.num_timesteps / rate,
            "gradient_steps_per_s": rate * case["utd"]}  # fmt: skip


def run_child(case: dict) -> dict:
    """One case in a fresh process (its own JIT caches and thread pools), with the load average around it."""
    before = os.getloadavg()
    proc = subprocess.run([sys.executable, __file__, "--child", json.dumps(case)], env=single_thread_env(),
                          capture_output=True, text=True, check=False)  # fmt: skip
    if proc.returncode != 0:
        raise RuntimeError(f"case {case} failed:\n{proc.stderr[-3000:]}")
    result = json.loads(proc.stdout.strip().splitlines()[-1])
    return {**case, **result, "load_before": before, "load_after": os.getloadavg()}


def summarise(runs: list[dict]) -> list[dict]:
    """Per case: the median over rounds of each backend's figures, SBX's speed-up and the 10-minute budgets."""
    out = []
    for algo, utd, net in CASES:
        row = {"algo": algo, "utd": utd, "net_arch": list(net)}
        for backend in BACKENDS:
            mine = [r for r in runs if (r["algo"], r["utd"], tuple(r["net_arch"]), r["backend"]) ==
                    (algo if backend == "sb3" else f"sbx-{algo}", utd, net, backend)]  # fmt: skip
            if not mine:
                continue
            rates = [r["steady_steps_per_s"] for r in mine]
            per_cpu = [r["steady_steps_per_s"] / r["steady_cpu_per_wall"] for r in mine]
            rate, cpu_rate = statistics.median(rates), statistics.median(per_cpu)
            fixed = statistics.median(r["fixed_cost_s"] for r in mine)
            fixed_cpu = statistics.median(r["learn_cpu_s"] - r["steps"] / c for r, c in zip(mine, per_cpu, strict=True))
            row[backend] = {"rounds": len(mine), "steady_steps_per_s": rate,
                            "steady_steps_per_s_range": [min(rates), max(rates)],
                            "steady_steps_per_cpu_s": cpu_rate,
                            "steady_steps_per_cpu_s_range": [min(per_cpu), max(per_cpu)],
                            "fixed_cost_s": fixed, "fixed_cost_cpu_s": fixed_cpu,
                            "steps_in_10_min": int((BUDGET_S - fixed) * rate),
                            "steps_in_10_min_of_a_free_core": int((BUDGET_S - fixed_cpu) * cpu_rate)}  # fmt: skip
        if "sb3" in row and "sbx" in row:
            row["sbx_speedup"] = row["sbx"]["steady_steps_per_s"] / row["sb3"]["steady_steps_per_s"]
            row["sbx_speedup_per_cpu_s"] = row["sbx"]["steady_steps_per_cpu_s"] / row["sb3"]["steady_steps_per_cpu_s"]
            paired = [b["steady_steps_per_s"] / a["steady_steps_per_s"] for a in runs for b in runs
                      if a["backend"] == "sb3" and b["backend"] == "sbx" and a["round"] == b["round"]
                      and (a["algo"], a["utd"], tuple(a["net_arch"])) == (algo, utd, net)
                      and (b["utd"], tuple(b["net_arch"])) == (utd, net) and b["algo"] == f"sbx-{algo}"]  # fmt: skip
            row["sbx_speedup_per_round"] = paired
        out.append(row)
    return out


def versions() -> dict:
    """The versions of the libraries measured."""
    from importlib.metadata import version

    names = ("stable_baselines3", "sbx-rl", "torch", "jax", "jaxlib", "flax", "optax", "numpy")
    return {n: version(n) for n in names}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--rounds", type=int, default=3, help="runs of every case per backend (default 3)")
    parser.add_argument("--timesteps", type=int, default=6000, help="env steps per run (default 6000)")
    parser.add_argument("--cpu", type=int, default=0, help="the core the runs are pinned to (default 0)")
    parser.add_argument("--out", default="docs/results/edition2/offpolicy.json")
    parser.add_argument("--summarise", action="store_true", help="recompute the summary of the runs in --out")
    parser.add_argument("--child", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        print(json.dumps(child(json.loads(args.child))))
        return
    if args.summarise:
        from baselines.io import write_json_atomic

        record = json.loads(open(args.out).read())
        write_json_atomic(args.out, {**record, "summary": summarise(record["runs"])})
        return
    if args.rounds < 1 or args.timesteps <= LEARNING_STARTS + WARMUP_TRAINING_STEPS:
        raise ValueError(f"--rounds must be >= 1 and --timesteps > {LEARNING_STARTS + WARMUP_TRAINING_STEPS}")
    if args.cpu not in os.sched_getaffinity(0):
        raise ValueError(f"--cpu {args.cpu}: not one of this process's cores {sorted(os.sched_getaffinity(0))}")
    from baselines.io import provenance, write_json_atomic

    runs, started = [], time.time()
    record = {"env": ENV_ID, "timesteps": args.timesteps, "learning_starts": LEARNING_STARTS,
              "warmup_training_steps": WARMUP_TRAINING_STEPS, "n_envs": 4, "train_freq": 4, "batch_size": 256,
              "budget_s": BUDGET_S, "cpu_count": os.cpu_count(), "versions": versions()}  # fmt: skip
    total = args.rounds * len(CASES) * len(BACKENDS)
    for r in range(args.rounds):
        for i, (algo, utd, net) in enumerate(CASES):
            order = BACKENDS if (r + i) % 2 == 0 else BACKENDS[::-1]
            for backend in order:
                case = {"backend": backend, "algo": algo, "utd": utd, "net_arch": list(net), "round": r,
                        "timesteps": args.timesteps, "cpu": args.cpu}  # fmt: skip
                result = run_child(case)
                runs.append(result)
                print(f"[{len(runs)}/{total}] round {r} {result['algo']} UTD {utd} {net}: "
                      f"{result['steady_steps_per_s']:.0f} steps/s, fixed {result['fixed_cost_s']:.1f} s, "
                      f"cpu/wall {result['steady_cpu_per_wall']:.2f}, load {result['load_before'][0]:.2f}",
                      flush=True)  # fmt: skip
                summary = summarise(runs)
                write_json_atomic(args.out, {**record, "wall_s": time.time() - started, "runs_done": len(runs),
                                             "runs_total": total, "summary": summary, "runs": runs,
                                             "provenance": provenance(seeds=[0])})  # fmt: skip


if __name__ == "__main__":
    main()
