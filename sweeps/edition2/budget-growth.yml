# The comparison's second edition (issue 27 part 2): PPO's budget grows where its learning curves still
# rise. The first edition's PPO survey curves rise through their last evaluation at 1M steps; here the
# same entry (sweeps/tuned/ppo.yml) trains 3M steps, what fills the 10-minute cap of one core (a 1M survey
# run took 127 s on a free core and 164-177 s two at a time here), with 15 evaluations on the way, so the
# curve shows whether and where it levels off. Evaluated beside the controllers on the same 50 seeds.
#   auv-gym sweep sweeps/edition2/budget-growth.yml --out runs/edition2/budget-growth
description: PPO on the survey at 3M steps (the first edition's entry), 5 seeds
algos: [ppo]
envs: [AUVSurvey-v0]
modes: [direct]
worlds: [nominal]
seeds: [0, 1, 2, 3, 4]
timesteps:
  ppo: 3000000
hyperparams:
  ppo: ../tuned/ppo.yml
controllers: [open-loop, pid, geometric, geometric-tuned, geometric-integral]
evaluate:
  episodes: 50
  seed: 1000
  worlds: [nominal, ocean]
n_evals: 15
resources:
  cpus: 1
retries: 2
