# ppo (residual) hyperparameters of the second edition's equal-budget searches, rl-zoo3 format:
# 32 trials x 3 training seeds per mission (scripts/tune_edition2.py); each entry
# is its mission's search's best; every trial and the budget in the _ENV_trials.json beside it.
AUVHeave-v0:
  n_envs: 16
  n_timesteps: 300000.0
  policy: MlpPolicy
  normalize: true
  n_steps: 512
  batch_size: 128
  gamma: 0.99
  gae_lambda: 0.9
  n_epochs: 20
  ent_coef: 5.586914960516581e-08
  learning_rate: 0.0007092185295054981
  clip_range: 0.1
  policy_kwargs: dict(log_std_init=-0.25639765381435314, net_arch=dict(pi=[128, 128], vf=[128, 128]))
AUVHeaveGlobal-v0:
  n_envs: 16
  n_timesteps: 300000.0
  policy: MlpPolicy
  normalize: true
  n_steps: 512
  batch_size: 128
  gamma: 0.99
  gae_lambda: 0.9
  n_epochs: 20
  ent_coef: 5.586914960516581e-08
  learning_rate: 0.0007092185295054981
  clip_range: 0.1
  policy_kwargs: dict(log_std_init=-0.25639765381435314, net_arch=dict(pi=[128, 128], vf=[128, 128]))
BlueROV2Heave-v0:
  n_envs: 16
  n_timesteps: 300000.0
  policy: MlpPolicy
  normalize: true
  n_steps: 512
  batch_size: 128
  gamma: 0.99
  gae_lambda: 0.9
  n_epochs: 20
  ent_coef: 5.586914960516581e-08
  learning_rate: 0.0007092185295054981
  clip_range: 0.1
  policy_kwargs: dict(log_std_init=-0.25639765381435314, net_arch=dict(pi=[128, 128], vf=[128, 128]))
