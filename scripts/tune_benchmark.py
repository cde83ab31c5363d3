"""Tune the benchmark's RL hyperparameters: ``baselines.studies.tune_benchmark`` (``--help``)."""

import sys

from baselines.studies.tune_benchmark import main

if __name__ == "__main__":
    sys.exit(main())
