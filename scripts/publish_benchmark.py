"""Publish a run of the benchmark sweep: ``baselines.studies.publish_benchmark`` (``--help``)."""

import sys

from baselines.studies.publish_benchmark import main

if __name__ == "__main__":
    sys.exit(main())
