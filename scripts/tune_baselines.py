"""Tune the controllers' gains on the missions: the same as ``auv-gym tune`` (see ``auv-gym tune --help``;
the procedure is documented in baselines/harness/tuning.py and docs/tuning.md). The second edition's:
``python scripts/tune_baselines.py --method optuna --controllers geometric,pid,geometric-integral
--out sweeps/edition2/tuned_gains.json``; the BlueROV2's, ``--vehicle bluerov2-heavy``."""

import sys

from baselines.cli import main

if __name__ == "__main__":
    sys.exit(main(["tune", *sys.argv[1:]]))
