"""Lag margins of the tuned attitude laws: ``baselines.studies.lag_margin`` (``--help``)."""

import sys

from baselines.studies.lag_margin import main

if __name__ == "__main__":
    sys.exit(main())
