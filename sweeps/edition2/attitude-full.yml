# The comparison's second edition (issue 27; issue 22 part 2): the thesis' full attitude mission, 600 s
# (12,000 steps), where the first edition flew its first 60 s. PPO (settings and their reasons in
# ppo-attitude-full.yml), 5 training seeds of 2M steps (167 episodes), against the controllers, every
# policy on the same 50 evaluation seeds; the learning curves show whether the budget is enough.
#   auv-gym sweep sweeps/edition2/attitude-full.yml --out runs/edition2/attitude-full
description: PPO and the controllers on the full 600 s attitude mission, 5 seeds
algos: [ppo]
envs: [AUVAttitude-v0]
modes: [direct]
worlds: [nominal]
seeds: [0, 1, 2, 3, 4]
hyperparams:
  ppo: ppo-attitude-full.yml
controllers: [open-loop, pid, geometric, geometric-tuned, geometric-integral]
evaluate:
  episodes: 50
  seed: 1000
  worlds: [nominal, ocean]
n_evals: 10
resources:
  cpus: 1
retries: 2
