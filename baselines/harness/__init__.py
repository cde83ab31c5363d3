"""The experiment harness above the policies: evaluation (:mod:`.evaluation`), policy specifications
(:mod:`.specs`), the world a run is trained or evaluated in (:mod:`.worlds`), comparison tables and
figures (:mod:`.compare`), gain tuning (:mod:`.tuning`), RL training (:mod:`.training`) and its
hyperparameter search (:mod:`.tune_rl`), sweeps on Ray (:mod:`.sweep`, with :mod:`.sweep_spec`,
:mod:`.ray_runtime` and their results, :mod:`.aggregates`), closed-loop rollouts (:mod:`.rollout`). The
studies behind the published results (:mod:`baselines.studies`) and the command line
(:mod:`baselines.cli`, a thin front end) stand on these."""
