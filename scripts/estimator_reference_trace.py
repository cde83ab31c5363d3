"""Write the navigation filter's reference trace, tests/data/estimator_reference.npz, which
tests/test_estimator.py::test_filter_matches_its_reference_trace compares the filter with.

Two runs of 60 s, each from a fixed seed:

- ``env_*``: ``gym.make_vec("AUVHeave-v0", num_envs=64, observation="estimated")`` under uniform
  random actions (autoresets included): the estimate (N, 18) at 30 s and 60 s, the covariance's
  upper triangles (k, 120) of vehicles 0-7 at 30 s and of all 64 at 60 s, the biases and counters at
  60 s, and the sensors' last readings and true biases (which must match bit for bit);
- ``api_*``: 16 vehicles driven through ``SensorSuite.sample`` and ``Estimator.update`` directly under
  sinusoidal inputs, with a harsher suite (30 % outlier fixes with 0.8 s latency, a 20 s DVL outage,
  no magnetometer): the estimate, biases, covariance upper triangles and counters at 60 s.

The file was written from the filter as committed before its lane-blocked rewrite (git 10fa7e2), so
the test pins the rewrite to the model the PPO agents were trained on. Rerun only to change the model
on purpose: ``python scripts/estimator_reference_trace.py [--out PATH]``.
"""

from __future__ import annotations

import argparse
import os

import gymnasium as gym
import numpy as np

import auv_gym  # noqa: F401
from auv_gym.estimator import Estimator
from auv_gym.sensors import DVL, SEED_WORDS, AcousticFix, Sensors, SensorSuite
from auv_gym.simulator import Simulator

ENV_SEED, API_SEED, DURATION, ENV_N, API_N, DT = 2512, 2513, 60.0, 64, 16, 0.01
UPPER = np.triu_indices(15)


def api_config() -> Sensors:
    """The direct run's suite: many delayed outliers, a DVL outage, no magnetometer."""
    return Sensors(dvl=DVL(outages=((20.0, 40.0),)), magnetometer=None,
                   fix=AcousticFix(latency=0.8, outlier_probability=0.3))  # fmt: skip


def env_trace() -> dict:
    """The vector env's run (see the module docstring)."""
    venv = gym.make_vec("AUVHeave-v0", num_envs=ENV_N, observation="estimated")
    venv.reset(seed=ENV_SEED)
    rng = np.random.default_rng(ENV_SEED)
    core = venv.unwrapped.core if hasattr(venv, "unwrapped") else venv.core
    steps = int(round(DURATION / core.control_dt))
    result = {}
    for k in range(1, steps + 1):
        venv.step(rng.uniform(-1, 1, (ENV_N, venv.single_action_space.shape[0])).astype(np.float32))
        if 2 * k == steps:
            result["env_state_30s"] = core.estimator.state.copy()
            result["env_cov_30s"] = core.estimator.covariance()[:8][:, UPPER[0], UPPER[1]]
    result["env_state"] = core.estimator.state.copy()
    result["env_cov"] = core.estimator.covariance()[:, UPPER[0], UPPER[1]]
    result["env_biases"] = core.estimator.biases
    result["env_counts"] = core.estimator.counts.copy()
    result["env_readings"] = core.suite.readings.copy()
    result["env_true_biases"] = core.suite.biases
    return result


def api_trace() -> dict:
    """The direct run (see the module docstring)."""
    config, n, rng = api_config(), API_N, np.random.default_rng(API_SEED)
    sim = Simulator(dt=DT, num_envs=n)
    sim.reset()
    suite, est = SensorSuite(config, n, DT), Estimator(config, n)
    suite.reset_vehicles(np.arange(n), rng.bit_generator.random_raw((n, SEED_WORDS)))
    est.reset(np.arange(n), sim.state_array, suite.initial_errors(np.arange(n)))
    amp, tamp = rng.uniform(10, 40, (n, 3)), rng.uniform(1, 5, (n, 3))
    omega, phase = 2 * np.pi / rng.uniform(8, 30, (n, 6)), rng.uniform(0, 2 * np.pi, (n, 6))
    suite.sample(0.0, sim.state_array)
    est.update(suite)
    for k in range(1, int(round(DURATION / DT)) + 1):
        t = (k - 1) * DT
        sim.step(amp * np.sin(omega[:, :3] * t + phase[:, :3]), tamp * np.sin(omega[:, 3:] * t + phase[:, 3:]))
        suite.sample(k * DT, sim.state_array)
        est.update(suite)
    return {"api_state": est.state.copy(), "api_biases": est.biases, "api_cov": est.covariance()[:, UPPER[0], UPPER[1]],
            "api_counts": est.counts.copy(), "api_readings": suite.readings.copy()}  # fmt: skip


def main(argv=None) -> None:
    """Write the trace (see the module docstring)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    here = os.path.dirname(os.path.abspath(__file__))
    parser.add_argument("--out", default=os.path.join(here, "..", "tests", "data", "estimator_reference.npz"))
    args = parser.parse_args(argv)
    trace = {**env_trace(), **api_trace()}
    tmp = args.out + ".tmp.npz"
    np.savez_compressed(tmp, **trace)
    os.replace(tmp, args.out)
    print(f"wrote {args.out}: " + ", ".join(f"{k} {v.shape}" for k, v in trace.items()))


if __name__ == "__main__":
    main()
