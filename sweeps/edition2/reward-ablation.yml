# The reward, examined (issue 27 part 5): PPO on the survey mission with the attitude term weighted as
# much as the position term (0.325 each, from 0.4 and 0.25; velocity, angular velocity and effort keep
# 0.1, 0.1, 0.15), against the first edition's weights, 5 seeds each, evaluated on the same 50 seeds.
# Whether an agent trades attitude for position under the default weights shows in its attitude error
# and in the success rate, which needs both errors small; neither depends on the weights.
#   auv-gym sweep sweeps/edition2/reward-ablation.yml --out runs/edition2/reward-ablation
description: PPO on the survey with the default reward and with attitude weighted as position, 5 seeds
algos: [ppo]
envs: [AUVSurvey-v0]
modes: [direct]
worlds: [nominal]
seeds: [0, 1, 2, 3, 4]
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
