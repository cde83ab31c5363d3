"""Replay every shipped agent on this CPU: ``baselines.studies.replay`` (``--help`` for its options)."""

import sys

from baselines.studies.replay import main

if __name__ == "__main__":
    sys.exit(main())
