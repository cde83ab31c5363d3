"""The thrusters sweep's failure episodes split by which thruster failed: ``baselines.studies.failure_by_thruster``."""

import sys

from baselines.studies.failure_by_thruster import main

if __name__ == "__main__":
    sys.exit(main())
