# The full comparison grid of issue 14 (docs/results.md): PPO, SAC and TD3 in direct mode on the four
# missions, PPO and SAC in residual mode on the three SE(3) missions, trained in the nominal and the
# ocean-train worlds, 5 training seeds each, every agent evaluated on seeds 1000-1019 in the nominal and
# the ocean worlds beside the four controllers.
#   auv-gym sweep sweeps/benchmark.yml --out runs/benchmark --dry-run     # the grid (180 runs + 16 evaluations)
#   auv-gym sweep sweeps/benchmark.yml --out runs/benchmark               # here (resumable: re-run to resume)
#   auv-gym sweep sweeps/benchmark.yml --out runs/benchmark --address auto   # on a Ray cluster (docs/sweeps.md)
description: PPO, SAC and TD3 against the controllers, 5 seeds, nominal and ocean-train training worlds
algos: [ppo, sac, td3]
envs: [AUVHeave-v0, AUVSurge-v0, AUVSurvey-v0, AUVAttitude-v0]
modes: [direct, residual]
worlds: [nominal, ocean-train]
seeds: [0, 1, 2, 3, 4]
exclude:
  - {mode: residual, algo: td3}                # residual mode: PPO and SAC only
  - {mode: residual, env: AUVAttitude-v0}      # residual mode: the SE(3) missions only
# Env steps per run; sized so one run takes at most 10 minutes here (PPO: 150-300 s per 1e6 steps with
# two runs in parallel, docs/results.md). Tuned hyperparameter files from `auv-gym tune-rl` go under
# `hyperparams` (paths relative to this file), e.g. {ppo: ../runs/tune-rl/ppo.yml, ppo/residual: ...}.
timesteps:
  ppo: 1000000
  sac: 100000
  td3: 100000
# hyperparams: {ppo: ../runs/tune-rl/ppo.yml, ppo/residual: ../runs/tune-rl/ppo-residual.yml}
# env_options: {AUVAttitude-v0: {duration: 120}}   # a shorter attitude episode, if 12,000 steps do not fit
controllers: [open-loop, pid, geometric, geometric-tuned]
evaluate:
  episodes: 20
  seed: 1000
  worlds: [nominal, ocean]
n_evals: 10
resources:
  cpus: 1
retries: 2
