"""The AUVTrack-v0 generalisation study: ``baselines.studies.track_generalisation`` (``--help``)."""

import sys

from baselines.studies.track_generalisation import main

if __name__ == "__main__":
    sys.exit(main())
