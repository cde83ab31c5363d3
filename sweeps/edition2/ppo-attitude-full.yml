# PPO for the full attitude mission (600 s, 12,000 steps per episode; issue 22 part 2): the first
# edition's tuned AUVAttitude-v0 entry (sweeps/tuned/ppo.yml) with a longer rollout. The discount stays
# 0.995 (a 200-step, 10 s horizon: the closed loop settles in seconds and the reference ramps over
# minutes, so credit need not reach further); 512 steps per env and update (16 envs: 8,192 steps, a
# quarter of a minute of each episode, 2.5 horizons for GAE) instead of 128, so that an update sees
# more than the first seconds of the episodes it cuts.
AUVAttitude-v0:
  n_envs: 16
  n_timesteps: 2000000
  policy: MlpPolicy
  normalize: true
  n_steps: 512
  batch_size: 512
  gamma: 0.995
  gae_lambda: 0.98
  n_epochs: 10
  ent_coef: 4.256700735530985e-05
  learning_rate: 0.0002024028628133283
  clip_range: 0.3
  policy_kwargs: dict(log_std_init=-0.7822092618050949, net_arch=dict(pi=[64, 64], vf=[64, 64]))
