"""The experiment harness above the policies: evaluation (:mod:`.evaluation`), policy specifications
(:mod:`.specs`), comparison tables and figures (:mod:`.compare`), gain tuning (:mod:`.tuning`), RL
training (:mod:`.training`), closed-loop rollouts and the thesis reproduction (:mod:`.rollout`,
:mod:`.reproduction`). The command line (:mod:`baselines.cli`) is a thin front end over these."""
