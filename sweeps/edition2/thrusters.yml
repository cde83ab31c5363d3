# The comparison's second edition (issue 27), thrusters (docs/thrusters.md): PPO commanding the eight
# thrusters of ODIN and of the BlueROV2 Heavy directly, and as a residual on the allocated geometric law,
# trained in the nominal world and in the thruster-failure world (one thruster, drawn per episode, fails
# at 1-6 s), evaluated in both on the same 50 seeds beside the controllers through the allocator (nmpc+alloc:
# the wrench NMPC through it, docs/nmpc.md, its default settings; its prediction model knows no failure).
#   auv-gym sweep sweeps/edition2/thrusters.yml --out runs/edition2/thrusters
description: PPO on thrusters (ODIN and BlueROV2 Heavy), with and without a thruster failure, 10 seeds on the survey, 5 on heave
algos: [ppo]
envs: [AUVHeave-v0, BlueROV2Heave-v0, AUVSurvey-v0, BlueROV2Survey-v0]
modes: [thrusters, residual-thrusters]
worlds: [nominal, thruster-failure]
seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
# 10 training seeds where a run is about 3 minutes (issue 27 item 3): the survey's seeds 5-9 took 116-228 s
# a run here, two at a time with nothing else running; the heave runs stay at 5 seeds until their own
# unstarved times are measured (their recorded 192-2020 s were mostly of runs starved beside other jobs).
exclude:
  - {env: [AUVHeave-v0, BlueROV2Heave-v0], seed: [5, 6, 7, 8, 9]}
timesteps:
  ppo: 1000000
hyperparams:
  ppo: ../tuned/ppo.yml
  ppo/residual-thrusters: ../tuned/ppo-residual.yml
controllers: [open-loop+alloc, pid+alloc, geometric+alloc, geometric-tuned+alloc, geometric-integral+alloc, nmpc+alloc]
evaluate:
  episodes: 50
  seed: 1000
  worlds: [nominal, thruster-failure]
n_evals: 10
resources:
  cpus: 1
retries: 2
