"""Robustness curves against the disturbances' severity: ``baselines.studies.robustness`` (``--help``)."""

import sys

from baselines.studies.robustness import main

if __name__ == "__main__":
    sys.exit(main())
