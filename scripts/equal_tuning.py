"""PPO tuned by its equal-budget search against the first edition's: ``baselines.studies.equal_tuning`` (``--help``)."""

import sys

from baselines.studies.equal_tuning import main

if __name__ == "__main__":
    sys.exit(main())
