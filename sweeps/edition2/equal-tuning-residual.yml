# The comparison's second edition (issue 27 part 1), equal tuning for residual PPO: PPO on top of the
# geometric law, with the entry its own search's rescore chose (tuned-rl/ppo-residual-rescored.yml: 32 trials
# x 3 seeds at 300,000 steps, the best 3 re-scored at 1M; scripts/tune_edition2.py --mode residual), 10
# training seeds, on the same 50 seeds and worlds as equal-tuning-rescored.yml. The base law is the one its
# search trained on: the shipped table's tuned geometric gains (auv_gym/tuned_gains.json, the first
# edition's CEM at 257 x 8), so this spec names no tuned_gains and its controllers are the shipped laws; the
# controllers tuned at 32 x 3 and direct PPO fly the same episodes in equal-tuning-rescored, and
# `python scripts/equal_tuning.py` pairs the residual with them and with the first edition's residual agents.
#   auv-gym sweep sweeps/edition2/equal-tuning-residual.yml --out runs/edition2/equal-tuning-residual
description: residual PPO on its search's entry re-scored at 1M steps, on the shipped geometric law, 10 seeds
algos: [ppo]
envs: [AUVHeave-v0]
modes: [residual]
worlds: [nominal]
seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
timesteps:
  ppo: 1000000
hyperparams:
  ppo/residual: tuned-rl/ppo-residual-rescored.yml
controllers: [geometric, geometric-tuned, geometric-integral, pid]
evaluate:
  episodes: 50
  seed: 1000
  worlds: [nominal, ocean]
n_evals: 10
resources:
  cpus: 1
retries: 2
