# The comparison's second edition (issue 27), navigation (docs/sensors.md): every policy flies on the
# navigation filter's estimate (observation="estimated": IMU, DVL, depth, compass and acoustic fixes
# through the invariant EKF), trained in the nominal world, evaluated in the nominal and the ocean worlds
# on the same 50 seeds; reward and success are scored on the true state.
#   auv-gym sweep sweeps/edition2/estimated.yml --out runs/edition2/estimated
description: PPO (direct, residual) and the controllers on the estimated state, 10 seeds on the survey, 5 on heave
algos: [ppo]
envs: [AUVHeave-v0, AUVSurvey-v0]
modes: [direct, residual]
worlds: [nominal]
seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
# 10 training seeds where a run is about 3 minutes (issue 27 item 3): the survey's seeds 5-9 took 118-207 s
# a run here, two at a time with nothing else running; the heave runs (238-1218 s recorded, most starved
# beside other jobs) stay at 5 seeds until their own unstarved times are measured.
exclude:
  - {env: AUVHeave-v0, seed: [5, 6, 7, 8, 9]}
timesteps:
  ppo: 1000000
hyperparams:
  ppo: ../tuned/ppo.yml
  ppo/residual: ../tuned/ppo-residual.yml
env_options:
  AUVHeave-v0: {observation: estimated}
  AUVSurvey-v0: {observation: estimated}
controllers: [open-loop, pid, geometric, geometric-tuned, geometric-integral, nmpc-tuned]
evaluate:
  episodes: 50
  seed: 1000
  worlds: [nominal, ocean]
n_evals: 10
resources:
  cpus: 1
retries: 2
