# ppo (direct) hyperparameters of the second edition's equal-budget searches, rl-zoo3 format:
# 32 trials x 3 training seeds per mission (scripts/tune_edition2.py); each entry
# is the best of its search's top 3 re-scored at the benchmark's run length; the runs in the _ENV_rescore.json beside it.
AUVAttitude-v0:
  n_envs: 16
  n_timesteps: 300000.0
  policy: MlpPolicy
  normalize: true
  n_steps: 64
  batch_size: 128
  gamma: 0.995
  gae_lambda: 0.98
  n_epochs: 10
  ent_coef: 1.6443305789688755e-05
  learning_rate: 0.00011087678393687211
  clip_range: 0.3
  policy_kwargs: dict(log_std_init=-0.14207257375188337, net_arch=dict(pi=[64, 64], vf=[64, 64]))
AUVHeave-v0:
  n_envs: 16
  n_timesteps: 300000.0
  policy: MlpPolicy
  normalize: true
  n_steps: 128
  batch_size: 256
  gamma: 0.98
  gae_lambda: 0.95
  n_epochs: 10
  ent_coef: 1.6356690397993522e-05
  learning_rate: 0.00046726551354677435
  clip_range: 0.3
  policy_kwargs: dict(log_std_init=-0.25659708490815125, net_arch=dict(pi=[64, 64], vf=[64, 64]))
AUVSurge-v0:
  n_envs: 16
  n_timesteps: 300000.0
  policy: MlpPolicy
  normalize: true
  n_steps: 128
  batch_size: 256
  gamma: 0.98
  gae_lambda: 0.98
  n_epochs: 10
  ent_coef: 3.134608917499108e-05
  learning_rate: 0.00025886528802248807
  clip_range: 0.1
  policy_kwargs: dict(log_std_init=-0.041784921631370986, net_arch=dict(pi=[128, 128], vf=[128, 128]))
AUVSurvey-v0:
  n_envs: 16
  n_timesteps: 300000.0
  policy: MlpPolicy
  normalize: true
  n_steps: 512
  batch_size: 128
  gamma: 0.99
  gae_lambda: 0.95
  n_epochs: 20
  ent_coef: 2.874033804165172e-07
  learning_rate: 0.0001010212715610786
  clip_range: 0.1
  policy_kwargs: dict(log_std_init=-0.3230417852635833, net_arch=dict(pi=[128, 128], vf=[128, 128]))
AUVTrack-v0:
  n_envs: 16
  n_timesteps: 300000.0
  policy: MlpPolicy
  normalize: true
  n_steps: 128
  batch_size: 256
  gamma: 0.98
  gae_lambda: 0.98
  n_epochs: 10
  ent_coef: 3.134608917499108e-05
  learning_rate: 0.00025886528802248807
  clip_range: 0.1
  policy_kwargs: dict(log_std_init=-0.041784921631370986, net_arch=dict(pi=[128, 128], vf=[128, 128]))
AUVAttitudeGlobal-v0:
  n_envs: 16
  n_timesteps: 300000.0
  policy: MlpPolicy
  normalize: true
  n_steps: 64
  batch_size: 128
  gamma: 0.995
  gae_lambda: 0.98
  n_epochs: 10
  ent_coef: 1.6443305789688755e-05
  learning_rate: 0.00011087678393687211
  clip_range: 0.3
  policy_kwargs: dict(log_std_init=-0.14207257375188337, net_arch=dict(pi=[64, 64], vf=[64, 64]))
AUVHeaveGlobal-v0:
  n_envs: 16
  n_timesteps: 300000.0
  policy: MlpPolicy
  normalize: true
  n_steps: 128
  batch_size: 256
  gamma: 0.98
  gae_lambda: 0.95
  n_epochs: 10
  ent_coef: 1.6356690397993522e-05
  learning_rate: 0.00046726551354677435
  clip_range: 0.3
  policy_kwargs: dict(log_std_init=-0.25659708490815125, net_arch=dict(pi=[64, 64], vf=[64, 64]))
BlueROV2Attitude-v0:
  n_envs: 16
  n_timesteps: 300000.0
  policy: MlpPolicy
  normalize: true
  n_steps: 64
  batch_size: 128
  gamma: 0.995
  gae_lambda: 0.98
  n_epochs: 10
  ent_coef: 1.6443305789688755e-05
  learning_rate: 0.00011087678393687211
  clip_range: 0.3
  policy_kwargs: dict(log_std_init=-0.14207257375188337, net_arch=dict(pi=[64, 64], vf=[64, 64]))
BlueROV2Heave-v0:
  n_envs: 16
  n_timesteps: 300000.0
  policy: MlpPolicy
  normalize: true
  n_steps: 128
  batch_size: 256
  gamma: 0.98
  gae_lambda: 0.95
  n_epochs: 10
  ent_coef: 1.6356690397993522e-05
  learning_rate: 0.00046726551354677435
  clip_range: 0.3
  policy_kwargs: dict(log_std_init=-0.25659708490815125, net_arch=dict(pi=[64, 64], vf=[64, 64]))
BlueROV2Surge-v0:
  n_envs: 16
  n_timesteps: 300000.0
  policy: MlpPolicy
  normalize: true
  n_steps: 128
  batch_size: 256
  gamma: 0.98
  gae_lambda: 0.98
  n_epochs: 10
  ent_coef: 3.134608917499108e-05
  learning_rate: 0.00025886528802248807
  clip_range: 0.1
  policy_kwargs: dict(log_std_init=-0.041784921631370986, net_arch=dict(pi=[128, 128], vf=[128, 128]))
BlueROV2Survey-v0:
  n_envs: 16
  n_timesteps: 300000.0
  policy: MlpPolicy
  normalize: true
  n_steps: 512
  batch_size: 128
  gamma: 0.99
  gae_lambda: 0.95
  n_epochs: 20
  ent_coef: 2.874033804165172e-07
  learning_rate: 0.0001010212715610786
  clip_range: 0.1
  policy_kwargs: dict(log_std_init=-0.3230417852635833, net_arch=dict(pi=[128, 128], vf=[128, 128]))
