"""Training overhead: SB3 PPO steps/s on AUVHeave-v0 against the same PPO on a zero-cost env with the
same spaces and episode length (the difference is what the simulator costs in training), and PPO in
the "ocean-train" world against the nominal one (target: within 20 %), with the machine's load.

Usage: python scripts/bench_training.py [--timesteps 131072]   (about 10 minutes on 2 cores)

With ``--jax``: instead, SB3 PPO on AUVHeave-v0 (its rl-zoo3 settings, VecEnv of 16 envs) beside the PPO
compiled with the JAX twin of the env (auv_gym.jax.ppo: same network, rollout length, minibatch count,
epochs and normalisation), the latter also at more parallel envs (``--jax-envs``, the minibatch size
scaled with them); env-steps/s of wall-clock time after compilation (reported apart), and per second of
this process's CPU time (all its threads), which other jobs on a shared machine disturb far less, on
whatever device JAX finds (the same command runs on a GPU). ``--out FILE`` writes the rows as JSON
(atomically). Needs the jax extra.
"""

import argparse
import json
import os
import time
from pathlib import Path

import numpy as np
import torch
from stable_baselines3 import PPO
from stable_baselines3.common.vec_env import VecNormalize

from auv_gym.envs.sb3 import AUVSB3VecEnv, InProcessVecEnv
from baselines.harness.training import load_hyperparams, model_kwargs


class ZeroCostVecEnv(InProcessVecEnv):
    """Same spaces and episode length as the AUV env; observations and rewards are constants."""

    def __init__(self, like: AUVSB3VecEnv):
        self.render_mode = None
        super().__init__(like.num_envs, like.observation_space, like.action_space)
        self.horizon = like.core.max_episode_steps
        self.steps = np.zeros(self.num_envs, dtype=int)
        self.obs = np.zeros((self.num_envs,) + like.observation_space.shape, dtype=np.float32)

    def reset(self):
        self.steps[:] = 0
        return self.obs.copy()

    def step_async(self, actions):
        self.actions = actions

    def step_wait(self):
        self.steps += 1
        dones = self.steps >= self.horizon
        infos = [{} for _ in range(self.num_envs)]
        for i in np.flatnonzero(dones):
            infos[i] = {"terminal_observation": self.obs[i].copy(), "TimeLimit.truncated": True}
            self.steps[i] = 0
        return self.obs.copy(), np.zeros(self.num_envs, dtype=np.float32), dones, infos


def timed_learn(venv, timesteps, hp, cpu=False):
    """PPO steps per second of wall-clock time, or with ``cpu`` (wall, CPU) pair: steps per second of
    this process's CPU time too, which other jobs on a shared machine disturb far less."""
    model = PPO("MlpPolicy", VecNormalize(venv), seed=0, device="cpu", **model_kwargs(hp, venv.action_space.shape[0]))
    start, start_cpu = time.perf_counter(), time.process_time()
    model.learn(total_timesteps=timesteps)
    wall, used = time.perf_counter() - start, time.process_time() - start_cpu
    return (timesteps / wall, timesteps / used) if cpu else timesteps / wall


def jax_ppo(hp, n_envs, timesteps, env_id="AUVHeave-v0"):
    """(env-steps/s after compilation, compile seconds, steps run, last update's mean episode return,
    env-steps per CPU second) of the compiled PPO with ``hp``'s settings at ``n_envs`` parallel envs (the
    minibatch size scaled with them)."""
    import jax

    from auv_gym import jax as aj
    from auv_gym.jax.ppo import PPOConfig, make_train

    env, params = aj.make(env_id)
    kwargs = model_kwargs(hp, env.action_dim)
    batch_size = kwargs["batch_size"] * n_envs // hp["n_envs"]
    config = PPOConfig(n_envs=n_envs, n_steps=kwargs["n_steps"], batch_size=batch_size, n_epochs=kwargs["n_epochs"],
                       gamma=kwargs["gamma"], gae_lambda=kwargs["gae_lambda"],
                       learning_rate=kwargs["learning_rate"], clip_range=kwargs["clip_range"],
                       ent_coef=kwargs["ent_coef"], log_std_init=kwargs["policy_kwargs"]["log_std_init"],
                       hidden=tuple(kwargs["policy_kwargs"]["net_arch"]["pi"]), total_timesteps=timesteps)  # fmt: skip
    key = jax.random.PRNGKey(0)
    start = time.perf_counter()
    train = jax.jit(make_train(env, params, config)).lower(key).compile()
    compile_s = time.perf_counter() - start
    start, start_cpu = time.perf_counter(), time.process_time()
    out = jax.block_until_ready(train(key))
    steps = config.num_updates * config.n_envs * config.n_steps
    rate, cpu_rate = steps / (time.perf_counter() - start), steps / (time.process_time() - start_cpu)
    returns = np.asarray(out["returns"])
    finite = returns[np.isfinite(returns)]
    return rate, compile_s, steps, float(finite[-1]) if finite.size else float("nan"), cpu_rate


def compare_jax(args, hp):
    """SB3 PPO and the compiled PPO on AUVHeave-v0, side by side (see the module docstring)."""
    import jax

    auv = AUVSB3VecEnv("AUVHeave-v0", hp["n_envs"])
    timed_learn(auv, 4096, hp)  # warm-up (numba compilation, torch)
    load = os.getloadavg()
    rate_sb3, cpu_sb3 = timed_learn(auv, args.timesteps, hp, cpu=True)
    rows = [("SB3 PPO, AUVSB3VecEnv (numba)", "cpu (torch)", hp["n_envs"], args.timesteps, "-", rate_sb3, cpu_sb3,
             os.getloadavg())]  # fmt: skip
    print(f"SB3 PPO: {rate_sb3:,.0f} env-steps/s, {cpu_sb3:,.0f} per CPU second", flush=True)
    for n_envs in (int(n) for n in args.jax_envs.split(",")):
        rate, compile_s, steps, _, cpu_rate = jax_ppo(hp, n_envs, max(args.timesteps, n_envs * hp["n_steps"]))
        device = jax.devices()[0].platform
        rows.append(("PPO in XLA (auv_gym.jax.ppo)", device, n_envs, steps, f"{compile_s:.0f}", rate, cpu_rate,
                     os.getloadavg()))  # fmt: skip
        print(f"compiled PPO, {n_envs} envs: {rate:,.0f} env-steps/s, {cpu_rate:,.0f} per CPU second (compiled in "
              f"{compile_s:.0f} s)", flush=True)  # fmt: skip
    after = os.getloadavg()
    loads = [", ".join(f"{x:.2f}" for x in row) for row in (load, after)]
    print(f"torch threads: {torch.get_num_threads()}, jax {jax.__version__} on {jax.devices()[0]}, "
          f"load average before: {loads[0]}, after: {loads[1]}")  # fmt: skip
    print("| learner | device | envs | env steps | compile (s) | env-steps/s | per CPU second | load after (1 min) |")
    print("|---|---|---|---|---|---|---|---|")
    for name, device, n_envs, steps, compile_s, rate, cpu_rate, row_load in rows:
        print(f"| {name} | {device} | {n_envs} | {steps:,} | {compile_s} | {rate:,.0f} | {cpu_rate:,.0f} | "
              f"{row_load[0]:.1f} |")  # fmt: skip
    if args.out:
        from baselines.io import write_atomic

        keys = ("learner", "device", "envs", "env_steps", "compile_s", "env_steps_per_s", "env_steps_per_cpu_s",
                "load_after")  # fmt: skip
        record = {"rows": [dict(zip(keys, row, strict=True)) for row in rows], "load_before": load,
                  "load_after": after, "torch_threads": torch.get_num_threads(), "jax": jax.__version__,
                  "device": str(jax.devices()[0]), "timesteps": args.timesteps, "env_id": "AUVHeave-v0"}  # fmt: skip
        write_atomic(Path(args.out), json.dumps(record, indent=2) + "\n")


def main():
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--timesteps", type=int, default=131_072)
    parser.add_argument("--jax", action="store_true", help="SB3 PPO against the PPO compiled with the JAX twin")
    parser.add_argument("--jax-envs", default="16,128,1024", help="compiled PPO's parallel envs (default 16,128,1024)")
    parser.add_argument("--out", default=None, help="with --jax: write the rows as JSON to this file")
    parser.add_argument("--torch-threads", type=int, default=None, help="torch's threads (default: torch's own)")
    args = parser.parse_args()
    if args.torch_threads is not None:
        torch.set_num_threads(args.torch_threads)
    hp = load_hyperparams("ppo", "AUVHeave-v0")
    if args.jax:
        compare_jax(args, hp)
        return
    auv = AUVSB3VecEnv("AUVHeave-v0", hp["n_envs"])
    zero = ZeroCostVecEnv(auv)
    worlds = {"nominal": auv, "ocean-train": AUVSB3VecEnv("AUVHeave-v0", hp["n_envs"], disturbances="ocean-train")}
    for venv in (zero, *worlds.values()):
        timed_learn(venv, 4096, hp)  # warm-up (numba compilation, torch)
    rate_zero = timed_learn(zero, args.timesteps, hp)
    rate_auv = timed_learn(auv, args.timesteps, hp)
    # The world comparison in alternation (nominal, ocean-train, twice; best of each), half as long, so
    # that a changing machine load hits both alike.
    load = ", ".join(f"{x:.2f}" for x in os.getloadavg())
    best = {world: np.zeros(2) for world in worlds}
    for _ in range(2):
        for world, venv in worlds.items():
            best[world] = np.maximum(best[world], timed_learn(venv, args.timesteps // 2, hp, cpu=True))
    (rate_ocean, cpu_ocean), (rate_nominal, cpu_nominal) = best["ocean-train"], best["nominal"]
    share = 1 - rate_auv / rate_zero
    print(f"torch threads: {torch.get_num_threads()}, n_envs: {hp['n_envs']}, timesteps: {args.timesteps}")
    print("| env | PPO steps/s |\n|---|---|")
    print(f"| zero-cost env, same spaces | {rate_zero:,.0f} |")
    print(f"| AUVHeave-v0 (SB3 VecEnv) | {rate_auv:,.0f} |")
    print(f'| AUVHeave-v0, disturbances="ocean-train" | {rate_ocean:,.0f} |')
    print(f"\nsimulator share of training time: {100 * share:.1f}% (target < 20%)")
    print(
        f"ocean-train / nominal PPO speed: {rate_ocean / rate_nominal:.2f} ({rate_ocean:,.0f} / {rate_nominal:,.0f} "
        f"steps/s, alternated; target >= 0.80; load {load}); per CPU second: {cpu_ocean / cpu_nominal:.2f} "
        f"({cpu_ocean:,.0f} / {cpu_nominal:,.0f})"
    )


if __name__ == "__main__":
    main()
