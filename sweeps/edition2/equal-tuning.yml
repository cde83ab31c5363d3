# The comparison's second edition (issue 27 part 1), equal tuning: every method tuned by Optuna at the same
# budget, 32 trials x 3 training seeds on the mission itself. PPO takes the hyperparameters of its own
# search (scripts/tune_edition2.py), 10 training seeds (a run takes under 3 minutes here); the tuned
# controllers take the gains of theirs (tuned_gains.json: auv-gym tune --method optuna, docs/tuning.md),
# NMPC its settings (baselines/policies/nmpc_tuned.json, the same budget). All on the same 50 seeds in the
# nominal and ocean worlds. `python scripts/equal_tuning.py` sets these agents beside the first edition's
# PPO (tuned by 8 trials x 1 seed on AUVSurge-v0) on the same episodes.
#   auv-gym sweep sweeps/edition2/equal-tuning.yml --out runs/edition2/equal-tuning
description: PPO and the controllers, each tuned by Optuna at 32 trials x 3 seeds on the mission, 10 PPO seeds
algos: [ppo]
envs: [AUVHeave-v0]
modes: [direct]
worlds: [nominal]
seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
timesteps:
  ppo: 1000000
hyperparams:
  ppo: tuned-rl/ppo.yml
tuned_gains: tuned_gains.json
controllers: [open-loop, pid, geometric, geometric-tuned, geometric-integral, nmpc-tuned]
evaluate:
  episodes: 50
  seed: 1000
  worlds: [nominal, ocean]
n_evals: 10
resources:
  cpus: 1
retries: 2
