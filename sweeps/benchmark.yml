# The comparison of issue 14 (docs/results.md): PPO, SAC and TD3 in direct mode on the four thesis
# missions, PPO and SAC in residual mode on the three SE(3) missions, 5 training seeds each, trained in the
# nominal world and then in the ocean-train world (jobs run world by world), every agent evaluated on
# seeds 1000-1019 in the nominal and the ocean worlds beside five controllers.
#   auv-gym sweep sweeps/benchmark.yml --out runs/benchmark --dry-run     # the grid (180 runs + 20 evaluations)
#   auv-gym sweep sweeps/benchmark.yml --out runs/benchmark               # here (resumable: re-run to resume)
#   auv-gym sweep sweeps/benchmark.yml --out runs/benchmark --address auto   # on a Ray cluster (docs/sweeps.md)
#   python scripts/publish_benchmark.py runs/benchmark   # ship agents/, docs/results/summary.json and the tables
description: PPO, SAC and TD3 against the controllers, 5 seeds, nominal and ocean-train training worlds
algos: [ppo, td3, sac]    # this order runs the cheaper TD3 before SAC
envs: [AUVHeave-v0, AUVSurge-v0, AUVSurvey-v0, AUVAttitude-v0]
modes: [direct, residual]
worlds: [nominal, ocean-train]
seeds: [0, 1, 2, 3, 4]
exclude:
  - {mode: residual, algo: td3}                # residual mode: PPO and SAC only
  - {mode: residual, env: AUVAttitude-v0}      # residual mode: the SE(3) missions only
# Env steps per run, sized so that one run takes at most 10 minutes on one core here (measured with two
# runs side by side: PPO ~9,000 steps/s; SAC ~550 and TD3 ~850 steps/s at their update-to-data ratio
# of 0.25, 4 envs x train_freq 4 per 4 gradient steps, 128x128 networks). SAC and TD3 get far fewer
# steps than PPO: their cost is in the gradient steps, and this budget is what one core allows.
timesteps:
  ppo: 1000000
  sac: 80000
  td3: 80000
# Hyperparameters tuned by `python scripts/tune_benchmark.py` (auv-gym tune-rl, Optuna + ASHA, validation
# seeds 500-509); paths relative to this file.
hyperparams:
  ppo: tuned/ppo.yml
  ppo/residual: tuned/ppo-residual.yml
  sac: tuned/sac.yml
  sac/residual: tuned/sac-residual.yml
  td3: tuned/td3.yml
# The attitude mission's first 60 s (1,200 steps; the thesis' 600 s are 12,000 steps, too long for the
# budget): the initial-error convergence and the start of the slow tracking. The controllers' gains
# are CEM-tuned on the same 60 s (baselines/harness/tuning.py).
env_options: {AUVAttitude-v0: {duration: 60}}
controllers: [open-loop, pid, geometric, geometric-tuned, geometric-integral]
evaluate:
  episodes: 20
  seed: 1000
  worlds: [nominal, ocean]
n_evals: 10
resources:
  cpus: 1
retries: 2
