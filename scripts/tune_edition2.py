"""The second edition's equal-budget RL searches: ``baselines.studies.tune_edition2`` (``--help``)."""

import sys

from baselines.studies.tune_edition2 import main

if __name__ == "__main__":
    sys.exit(main())
