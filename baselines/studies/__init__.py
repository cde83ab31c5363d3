"""The studies behind the published results, one module each, with its command line:

- :mod:`.reproduction`: the thesis' figures and the almost-global study (``auv-gym reproduce``);
- :mod:`.robustness`: every policy against the disturbances' severity (``scripts/robustness.py``);
- :mod:`.ablation`: which part of the ocean world a policy's score depends on
  (``scripts/ablate_disturbances.py``);
- :mod:`.track_generalisation`: AUVTrack-v0 on seen, fresh and test references
  (``scripts/track_generalisation.py``);
- :mod:`.tune_benchmark`: the benchmark's RL hyperparameter searches (``scripts/tune_benchmark.py``);
- :mod:`.tune_edition2`: the second edition's equal-budget RL searches (``scripts/tune_edition2.py``);
- :mod:`.equal_tuning`: PPO tuned by its equal-budget search against the first edition's
  (``scripts/equal_tuning.py``);
- :mod:`.publish_benchmark`: a benchmark sweep's agents, summary, tables and figures
  (``scripts/publish_benchmark.py``);
- :mod:`.publish_edition2`: the same for the second edition's sweeps, ``sweeps/edition2/``
  (``scripts/publish_edition2.py``, docs/edition2.md);
- :mod:`.replay`: the shipped agents replayed on this CPU, against their published returns
  (``scripts/replay_agents.py``).

They stand on :mod:`baselines.harness` (evaluation, specifications, tuning, sweeps), which never
imports them. The ablation and the benchmark's tuning and publishing read and write the repository's
``agents/``, ``sweeps/`` and ``docs/`` (:data:`REPO_ROOT`): run them from a source checkout.
"""

from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parents[2]
"""The repository this package is checked out in (a source checkout: ``agents/``, ``sweeps/``, ``docs/``)."""
