# The comparison's second edition (issue 27 part 1), equal tuning with the rescore: as equal-tuning.yml, but
# PPO takes the entry its search's rescore chose (the search's best 3 trials trained again at 1M steps on
# the search's 3 training seeds, the best mean there; scripts/tune_edition2.py --rescore, docs/tuning.md,
# "Re-scored at the full length"), so that the choice is made at the benchmark's run length. 10 training
# seeds, the same 50 seeds and worlds; `python scripts/equal_tuning.py` sets the groups side by side.
#   auv-gym sweep sweeps/edition2/equal-tuning-rescored.yml --out runs/edition2/equal-tuning-rescored
description: PPO on its search's entry re-scored at 1M steps, beside the controllers tuned at 32 x 3, 10 PPO seeds
algos: [ppo]
envs: [AUVHeave-v0, AUVAttitude-v0, AUVSurge-v0, AUVSurvey-v0]
modes: [direct]
worlds: [nominal]
seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
env_options: {AUVAttitude-v0: {duration: 60}}
timesteps:
  ppo: 1000000
hyperparams:
  ppo: tuned-rl/ppo-rescored.yml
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
