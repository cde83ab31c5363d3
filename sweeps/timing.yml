# The 8-run sweep whose wall time docs/sweeps.md reports at --max-concurrent 1 and 2:
#   auv-gym sweep sweeps/timing.yml --out runs/sweep-timing-1 --max-concurrent 1
#   auv-gym sweep sweeps/timing.yml --out runs/sweep-timing-2 --max-concurrent 2
description: timing of 8 short PPO runs (50,000 steps each)
algos: [ppo]
envs: [AUVHeave-v0]
modes: [direct, residual]
seeds: [0, 1, 2, 3]
timesteps: 50000
n_evals: 2
evaluate:
  episodes: 5
resources:
  cpus: 1
