"""Runs that pin the physics kernel's results: every integrator, a batch with per-vehicle parameters,
held inputs and inputs as functions of time and state. ``tests/data/kernel_reference.npz`` holds their
final states as computed by the scalar per-vehicle kernel of commit 57a4d6b (before the SIMD kernel
and the relative-velocity added-mass terms), so that later kernels are checked against it.

Regenerate (only for a deliberate change of the dynamics): ``python -m tests.kernel_cases OUT.npz``.
Only public API is used, so the same file runs against older commits.
"""

from __future__ import annotations

import sys

import numpy as np

from auv_gym import INTEGRATORS, ODIN, Simulator, so3

N = 37  # full blocks of dynamics.LANES vehicles and a partial one
DT = 0.01


def param_variants():
    """Five vehicles that exercise every parameter: ODIN, heavy, anisotropic full added mass, full
    inertia with added inertia, and a neutrally buoyant one with r_cb = 0."""
    return [
        ODIN,
        ODIN.replace(mass=140.0, weight=140.0 * 9.81),
        ODIN.replace(added_mass=[[60.0, 5.0, -3.0], [5.0, 90.0, 2.0], [-3.0, 2.0, 120.0]]),
        ODIN.replace(inertia=[[5.0, 0.2, 0.1], [0.2, 5.5, -0.1], [0.1, -0.1, 6.0]], added_inertia=(0.5, 0.4, 0.3)),
        ODIN.replace(buoyancy=ODIN.weight, r_cb=(0.0, 0.0, 0.0)),
    ]


def initial_batch(seed=0, attitude_only=False):
    """Random states; every 5th vehicle spins at ~7 rad/s so that h |Omega| > 0.05 (the trigonometric
    branch of the SO(3) exponential)."""
    rng = np.random.default_rng(seed)
    b = rng.normal(size=(N, 3))
    R = so3.exp(rng.normal(size=(N, 3)))
    nu = np.zeros((N, 3)) if attitude_only else 0.4 * rng.normal(size=(N, 3))
    Om = 0.5 * rng.normal(size=(N, 3))
    Om[::5] *= 7.0 / np.linalg.norm(Om[::5], axis=1, keepdims=True)
    return b, R, nu, Om, 30.0 * rng.normal(size=(N, 3)), 5.0 * rng.normal(size=(N, 3))


def run_cases(**simulator_options) -> dict[str, np.ndarray]:
    """Final packed states (N, 18) of each case, by name (options: extra Simulator arguments)."""
    variants = param_variants()
    params = [variants[i % len(variants)] for i in range(N)]
    out = {}
    plants = [(name, INTEGRATORS[name].attitude_only) for name in INTEGRATORS] + [("rkcg4", True)]
    for name, attitude_only in plants:
        key = name + ("-attitude" if attitude_only and not INTEGRATORS[name].attitude_only else "")
        b, R, nu, Om, f, tq = initial_batch(attitude_only=attitude_only)
        sim = Simulator(params, integrator=name, dt=DT, num_envs=N, attitude_only=attitude_only, **simulator_options)
        sim.reset(b, R, nu, Om)
        sim.step(f, tq, n_steps=25)  # per-vehicle held inputs
        sim.step(f[0], tq[0], n_steps=5)  # one input shared by all vehicles
        out[key + "/held"] = sim.get_state()

        def control(t, b, R, nu, Om, f=f, tq=tq):
            # state- and time-dependent, so every stage sees a different input
            return f - 20.0 * nu + 3.0 * np.sin(t), tq - 4.0 * Om

        sim.reset(b, R, nu, Om)
        sim.step_control(control, n_steps=15)
        out[key + "/control"] = sim.get_state()
    return out


if __name__ == "__main__":
    np.savez(sys.argv[1], **run_cases())
