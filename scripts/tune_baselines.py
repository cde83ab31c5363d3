"""Tune the geometric and PID gains on the SE(3) missions: the same as ``auv-gym tune`` (see
``auv-gym tune --help``; the procedure is documented in baselines/harness/tuning.py)."""

import sys

from baselines.cli import main

if __name__ == "__main__":
    sys.exit(main(["tune", *sys.argv[1:]]))
