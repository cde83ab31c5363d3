# The reward ablation's default arm (issue 27 part 5): PPO on the survey mission with the default reward
# weights (position 0.4, attitude 0.25, velocity 0.1, angular velocity 0.1, effort 0.15), trained and
# evaluated exactly as reward-ablation.yml's arm with attitude weighted as position, 10 seeds, so that both
# arms have the same seeds, the same run length and the same 50 evaluation seeds. (The first sweep's
# default arm was the first edition's five survey agents, trained by sweeps/benchmark.yml.)
#   auv-gym sweep sweeps/edition2/reward-ablation-default.yml --out runs/edition2/reward-ablation-default
description: PPO on the survey with the default reward weights (the ablation's other arm), 10 seeds
algos: [ppo]
envs: [AUVSurvey-v0]
modes: [direct]
worlds: [nominal]
seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
timesteps:
  ppo: 1000000
hyperparams:
  ppo: ../tuned/ppo.yml
evaluate:
  episodes: 50
  seed: 1000
  worlds: [nominal]
n_evals: 10
resources:
  cpus: 1
retries: 2
