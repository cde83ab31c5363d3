"""Training overhead: SB3 PPO steps/s on AUVHeave-v0 against the same PPO on a zero-cost env with the
same spaces and episode length (the difference is what the simulator costs in training), and PPO in
the "ocean-train" world against the nominal one (target: within 20 %), with the machine's load.

Usage: python scripts/bench_training.py [--timesteps 131072]   (about 10 minutes on 2 cores)
"""

import argparse
import os
import time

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


def main():
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--timesteps", type=int, default=131_072)
    args = parser.parse_args()
    hp = load_hyperparams("ppo", "AUVHeave-v0")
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
