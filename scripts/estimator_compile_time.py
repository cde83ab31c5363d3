"""Cold compilation of the sensors' and the filter's kernels, in CPU seconds (the test suite pays it once).

Runs in a fresh ``NUMBA_CACHE_DIR`` (a temporary folder, so nothing cached is reused or left behind) and
compiles, in turn, what a first estimated env step compiles for them: the estimator's reset helpers,
``auv_gym.sensors._sample``, ``auv_gym.estimator._update_all`` (with ``_state_rows``) and
``_flush_all``, for ``Sensors()`` and N = 4. Prints each part's CPU time and the total.

Usage: ``python scripts/estimator_compile_time.py``
"""

from __future__ import annotations

import os
import tempfile
import time


def main() -> dict:
    """Compile and time (see the module docstring); returns {part: CPU s}."""
    os.environ["NUMBA_CACHE_DIR"] = tempfile.mkdtemp()  # before numba is imported
    t0 = time.process_time()
    import numpy as np

    from auv_gym.estimator import Estimator
    from auv_gym.sensors import SEED_WORDS, Sensors, SensorSuite

    n, config = 4, Sensors()
    suite, est = SensorSuite(config, n, 0.01), Estimator(config, n)
    suite.reset_vehicles(np.arange(n), np.random.default_rng(0).integers(0, 2**63, (n, SEED_WORDS), dtype=np.uint64))
    X = np.zeros((n, 18))
    X[:, 3] = X[:, 7] = X[:, 11] = 1.0
    times = {"import": time.process_time() - t0}
    steps = (("reset helpers", lambda: est.reset(np.arange(n), X, suite.initial_errors(np.arange(n)))),
             ("_sample", lambda: suite.sample(0.0, X)), ("_update_all + _state_rows", lambda: est.update(suite)),
             ("_flush_all", est.covariance))  # fmt: skip
    for name, call in steps:
        t1 = time.process_time()
        call()
        times[name] = time.process_time() - t1
    times["total"] = time.process_time() - t0
    for name, seconds in times.items():
        print(f"{name:28s} {seconds:5.1f} s CPU")
    return times


if __name__ == "__main__":
    main()
