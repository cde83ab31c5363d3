"""The tuning world (gains scored nominal or in ocean-train): ``baselines.studies.tuning_world`` (``--help``)."""

import sys

from baselines.studies.tuning_world import main

if __name__ == "__main__":
    sys.exit(main())
