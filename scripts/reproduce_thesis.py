"""Regenerate the thesis' Figures 1-23, docs/thesis_reproduction.md and .json (a few minutes): the same
as ``auv-gym reproduce`` (``baselines.studies.reproduction``; ``--out docs --samples 1000 --seed 0``)."""

import sys

from baselines.cli import main

if __name__ == "__main__":
    sys.exit(main(["reproduce", *sys.argv[1:]]))
