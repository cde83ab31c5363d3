# The comparison's second edition (issue 27 part 2): SAC and TD3 on SBX (stable-baselines3 in JAX), at an
# update-to-data ratio of 0.5 (4 envs x train_freq 4, 8 gradient steps) and budgets that fill the
# 10-minute cap of one core (SAC 250,000 steps, TD3 300,000: baselines/hyperparams/sbx-*.yml and
# docs/edition2.md, "Off-policy backend"), against the controllers on the same 50 evaluation seeds. The
# first edition's SB3 runs (80,000 steps at 0.25) stay in docs/results.md as the earlier edition.
#   auv-gym sweep sweeps/edition2/offpolicy.yml --out runs/edition2/offpolicy
description: SAC and TD3 on SBX at update-to-data 0.5, 5 seeds, nominal and ocean-train training worlds
algos: [sbx-td3, sbx-sac]
envs: [AUVHeave-v0, AUVSurge-v0, AUVSurvey-v0, AUVAttitude-v0]
modes: [direct]
worlds: [nominal, ocean-train]
seeds: [0, 1, 2, 3, 4]
env_options: {AUVAttitude-v0: {duration: 60}}
controllers: [open-loop, pid, geometric, geometric-tuned, geometric-integral, nmpc-tuned]
evaluate:
  episodes: 50
  seed: 1000
  worlds: [nominal, ocean]
n_evals: 10
resources:
  cpus: 1
retries: 2
