# The reward, examined (issue 27 part 5): PPO on the survey mission with the attitude term weighted as
# much as the position term (0.325 each, from 0.4 and 0.25; velocity, angular velocity and effort keep
# 0.1, 0.1, 0.15), 10 seeds, evaluated on the same 50 seeds as its other arm, reward-ablation-default.yml
# (the default weights; seeds 0-4 of both were the first sweep, with the first edition's five survey
# agents as the default arm). Whether an agent trades attitude for position shows in its attitude error
# and in the success rate, which needs both errors small; neither depends on the weights
# (scripts/reward_ablation_errors.py). Seeds 5-9 added when a run was measured at 164-178 s here.
#   auv-gym sweep sweeps/edition2/reward-ablation.yml --out runs/edition2/reward-ablation
description: PPO on the survey with attitude weighted as position, 10 seeds
algos: [ppo]
envs: [AUVSurvey-v0]
modes: [direct]
worlds: [nominal]
seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
timesteps:
  ppo: 1000000
hyperparams:
  ppo: ../tuned/ppo.yml
env_options:
  AUVSurvey-v0: {reward_weights: {position: 0.325, attitude: 0.325}}
evaluate:
  episodes: 50
  seed: 1000
  worlds: [nominal]
n_evals: 10
resources:
  cpus: 1
retries: 2
