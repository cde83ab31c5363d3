"""Publish the comparison's second edition: ``baselines.studies.publish_edition2`` (``--help``)."""

import sys

from baselines.studies.publish_edition2 import main

if __name__ == "__main__":
    sys.exit(main())
