"""Where the estimated env's control step goes, against the true-state env's (issue 25's throughput).

Both native vector envs (``gym.make_vec(ENV, num_envs=N)``, zero actions, autoresets included) are
stepped in alternation, ``--rounds`` blocks of ``--steps`` control steps each; inside the estimated env
the parts are timed by wrapping, for the measurement only, the calls the env makes: the physics
(``TrackingCore._integrate`` less its sensors and filter), the sensors' sampling kernel
(``auv_gym.sensors._sample``), the filter's update kernel (``auv_gym.estimator._update_all``), the
state rows, the observation (``TrackingCore.observe``) and the rest (the vector env's step: actions,
rewards, terminations, autoresets, infos). Printed in us per vehicle and control step (CPU time of the
one thread, medians over the rounds), with the load average; and the ratios the env would keep were
the filter, or the sensors and the filter, free (the bounds on what work on them alone can reach). The
wrappers' own cost (a few process_time calls per instant) is counted in the parts they wrap.

Usage: ``python scripts/profile_estimated_env.py [--env AUVHeave-v0] [--num-envs 1024] [--steps 30] [--rounds 5]``
"""

from __future__ import annotations

import argparse
import os
import time
from collections import defaultdict

import gymnasium as gym
import numpy as np

import auv_gym  # noqa: F401
from auv_gym import estimator as est_module
from auv_gym import sensors as sn_module


def _timed(fn, clock, name):
    def wrapper(*args, **kwargs):
        t0 = time.process_time()
        out = fn(*args, **kwargs)
        clock[name] += time.process_time() - t0
        return out

    return wrapper


def main(argv=None) -> dict:
    """Run the profile (see the module docstring); returns the medians (us per vehicle-step)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env", default="AUVHeave-v0")
    parser.add_argument("--num-envs", type=int, default=1024)
    parser.add_argument("--steps", type=int, default=30)
    parser.add_argument("--rounds", type=int, default=5)
    args = parser.parse_args(argv)
    n = args.num_envs
    envs = {mode: gym.make_vec(args.env, num_envs=n, observation=mode) for mode in ("true", "estimated")}
    actions = np.zeros((n, envs["true"].single_action_space.shape[0]), np.float32)
    clock = defaultdict(float)
    core = envs["estimated"].unwrapped.core
    core._integrate = _timed(core._integrate, clock, "integrate")
    core.observe = _timed(core.observe, clock, "observe")
    est_module._update_all = _timed(est_module._update_all, clock, "filter")
    sn_module._sample = _timed(sn_module._sample, clock, "sensors")
    est_module._state_rows = _timed(est_module._state_rows, clock, "state rows")
    for venv in envs.values():
        venv.reset(seed=0)
        for _ in range(5):
            venv.step(actions)
    load = os.getloadavg()
    rows = defaultdict(list)
    for _ in range(args.rounds):
        clock.clear()
        for mode, venv in envs.items():
            t0 = time.process_time()
            for _ in range(args.steps):
                venv.step(actions)
            clock[mode] = time.process_time() - t0
        scale = 1e6 / (args.steps * n)
        c = {key: value * scale for key, value in clock.items()}
        rows["true env step"].append(c["true"])
        rows["estimated env step"].append(c["estimated"])
        rows["physics (one fused call)"].append(c["integrate"] - c["sensors"] - c["filter"] - c["state rows"])
        rows["sensors (_sample)"].append(c["sensors"])
        rows["filter (_update_all)"].append(c["filter"])
        rows["state rows"].append(c["state rows"])
        rows["observation"].append(c["observe"])
        rows["rest of the step"].append(c["estimated"] - c["integrate"] - c["observe"])
        rows["ratio"].append(c["true"] / c["estimated"])
        rows["ratio, filter free"].append(c["true"] / (c["estimated"] - c["filter"]))
        rows["ratio, sensors and filter free"].append(c["true"] / (c["estimated"] - c["filter"] - c["sensors"]))
    after = os.getloadavg()
    print(f"{args.env}, N = {n}, {args.rounds} rounds of {args.steps} control steps; load average {load[0]:.2f} "
          f"before, {after[0]:.2f} after, {os.cpu_count()} CPUs")  # fmt: skip
    medians = {}
    for key, values in rows.items():
        medians[key] = float(np.median(values))
        unit = "" if key.startswith("ratio") else " us per vehicle-step"
        print(f"{key:32s} {medians[key]:7.3f}{unit}  (min {min(values):.3f}, max {max(values):.3f})")
    return medians


if __name__ == "__main__":
    main()
