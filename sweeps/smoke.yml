# A 4-run smoke sweep (about a minute on 2 cores): PPO on AUVHeave-v0, direct and residual, 2 seeds,
# a few thousand steps each, evaluated on 3 seeds in the nominal world, plus the tuned geometric law.
#   auv-gym sweep sweeps/smoke.yml --out runs/sweep-smoke
description: smoke test (PPO, 2048 steps)
algos: [ppo]
envs: [AUVHeave-v0]
modes: [direct, residual]
worlds: [nominal]
seeds: [0, 1]
timesteps: 2048
n_envs: 4
n_evals: 2
controllers: [geometric-tuned]
evaluate:
  episodes: 3
  seed: 1000
  worlds: [nominal]
resources:
  cpus: 1
retries: 2
