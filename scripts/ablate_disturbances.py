"""Ablation of the ocean world, one part at a time: ``baselines.studies.ablation`` (``--help`` for its options)."""

import sys

from baselines.studies.ablation import main

if __name__ == "__main__":
    sys.exit(main())
