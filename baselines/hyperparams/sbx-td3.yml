# Default TD3 hyperparameters for SBX (`--algo sbx-td3`: stable-baselines3 in JAX, the sbx extra), rl-zoo3 format.
# The second edition's off-policy entry (issue 27; docs/edition2.md, "Off-policy backend"): SB3's td3.yml entry
# (the first edition's, which stays as it was) with two changes.
# - Update-to-data 0.5: 8 gradient steps per 16 transitions (4 envs x train_freq 4); the first edition's 0.25.
# - n_timesteps fills 10 minutes of one core of the 2-core development machine at that ratio (measured by
#   scripts/bench_offpolicy.py, docs/results/edition2/offpolicy.json), the buffer keeps all of it.
# Networks 128 x 128 (actor, two critics), as the first edition: see docs/edition2.md for the argument.
AUVHeave-v0: &se3
  n_envs: 4
  n_timesteps: !!float 3e5
  policy: 'MlpPolicy'
  normalize: "dict(norm_obs=True, norm_reward=False)"
  learning_rate: !!float 1e-3
  buffer_size: 300000
  batch_size: 256
  gamma: 0.99
  learning_starts: 2000
  train_freq: 4
  gradient_steps: 8
  noise_type: 'normal'
  noise_std: 0.1
  policy_kwargs: "dict(net_arch=[128, 128])"
AUVSurge-v0:
  <<: *se3
AUVSurvey-v0:
  <<: *se3
AUVAttitude-v0:
  <<: *se3
AUVTrack-v0:
  <<: *se3
AUVAttitudeGlobal-v0:
  <<: *se3
AUVHeaveGlobal-v0:
  <<: *se3
# The BlueROV2 ids (thruster commands, issue 23): not tuned on their own yet; the SE(3) entry.
BlueROV2Attitude-v0:
  <<: *se3
BlueROV2Heave-v0:
  <<: *se3
BlueROV2Surge-v0:
  <<: *se3
BlueROV2Survey-v0:
  <<: *se3
