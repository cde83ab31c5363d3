# ppo (residual) hyperparameters of the second edition's equal-budget searches, rl-zoo3 format:
# 32 trials x 3 training seeds per mission (scripts/tune_edition2.py); each entry
# is the best of its search's top 3 re-scored at the benchmark's run length; the runs in the _ENV_rescore.json beside it.
AUVHeave-v0:
  n_envs: 16
  n_timesteps: 300000.0
  policy: MlpPolicy
  normalize: true
  n_steps: 256
  batch_size: 128
  gamma: 0.99
  gae_lambda: 0.95
  n_epochs: 20
  ent_coef: 0.00019246185722912755
  learning_rate: 0.00021473988352793387
  clip_range: 0.1
  policy_kwargs: dict(log_std_init=-0.6005035793889786, net_arch=dict(pi=[64, 64], vf=[64, 64]))
AUVHeaveGlobal-v0:
  n_envs: 16
  n_timesteps: 300000.0
  policy: MlpPolicy
  normalize: true
  n_steps: 256
  batch_size: 128
  gamma: 0.99
  gae_lambda: 0.95
  n_epochs: 20
  ent_coef: 0.00019246185722912755
  learning_rate: 0.00021473988352793387
  clip_range: 0.1
  policy_kwargs: dict(log_std_init=-0.6005035793889786, net_arch=dict(pi=[64, 64], vf=[64, 64]))
BlueROV2Heave-v0:
  n_envs: 16
  n_timesteps: 300000.0
  policy: MlpPolicy
  normalize: true
  n_steps: 256
  batch_size: 128
  gamma: 0.99
  gae_lambda: 0.95
  n_epochs: 20
  ent_coef: 0.00019246185722912755
  learning_rate: 0.00021473988352793387
  clip_range: 0.1
  policy_kwargs: dict(log_std_init=-0.6005035793889786, net_arch=dict(pi=[64, 64], vf=[64, 64]))
