# The comparison's second edition (issue 27), the almost-global tasks (docs/results.md, "Almost-global"):
# PPO in direct, residual and certified mode against the controllers, from Haar-uniform initial attitudes,
# 5 training seeds, every policy evaluated on the same 50 seeds (1000-1049: paired statistics).
#   auv-gym sweep sweeps/edition2/global.yml --out runs/edition2/global      # resumable: re-run to resume
description: PPO (direct, residual, certified) against the controllers from almost-global starts, 5 seeds
algos: [ppo]
envs: [AUVAttitudeGlobal-v0, AUVHeaveGlobal-v0]
modes: [direct, residual, certified]
worlds: [nominal]
seeds: [0, 1, 2, 3, 4]
timesteps:
  ppo: 1000000
# The first edition's tuned PPO entries (an almost-global task takes its mission's entry); the second
# edition's equal-budget search (issue 27, part 1) replaces them when it has run.
hyperparams:
  ppo: ../tuned/ppo.yml
  ppo/residual: ../tuned/ppo-residual.yml
  ppo/certified: ../tuned/ppo-residual.yml
controllers: [open-loop, pid, geometric, geometric-tuned, geometric-integral, nmpc-tuned]
evaluate:
  episodes: 50
  seed: 1000
  worlds: [nominal]
n_evals: 10
resources:
  cpus: 1
retries: 2
