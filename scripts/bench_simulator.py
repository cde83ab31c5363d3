"""Benchmark of the physics core: step cost, batched throughput, and speed against solve_ivp.

Run: ``python scripts/bench_simulator.py`` (about a minute on a 2-core machine). Prints a markdown table.
"""

from __future__ import annotations

import os
import sys
import time

import numpy as np
from scipy.integrate import solve_ivp

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))
from auv_gym import ODIN, Simulator, so3  # noqa: E402
from tests.reference_model import R_to_quat, quat_to_R, quaternion_rhs  # noqa: E402

FORCE = np.array([40.0, -20.0, 30.0])
TORQUE = np.array([5.0, -3.0, 4.0])
R0 = so3.exp([0.4, -0.3, 0.6])
START = dict(b=[0.1, -0.2, 0.3], R=R0, nu=[0.5, 0.2, -0.1], Omega=[0.5, -0.4, 0.3])


def best_of(fn, repeats=5):
    """Smallest wall time of ``repeats`` calls (the least disturbed by the machine)."""
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def single_step_cost(calls=100_000):
    sim = Simulator(ODIN, dt=0.01)
    f, tq = np.zeros((1, 3)), np.zeros((1, 3))
    sim.step(f, tq)

    def loop():
        for _ in range(calls):
            sim.step(f, tq)

    return best_of(loop, 3) / calls


def throughput(n, calls, parallel=None):
    rng = np.random.default_rng(0)
    sim = Simulator(ODIN, dt=0.01, num_envs=n, parallel=parallel)
    sim.reset(R=so3.exp(rng.normal(size=(n, 3))), Omega=0.3 * rng.normal(size=(n, 3)))
    f, tq = 30 * rng.normal(size=(n, 3)), 5 * rng.normal(size=(n, 3))
    sim.step(f, tq)

    def loop():
        for _ in range(calls):
            sim.step(f, tq)

    return n * calls / best_of(loop, 3)


def trajectory_error_and_time(T=8.0, dt=0.01):
    """rkcg4 at dt on the held-input run, its error against a tight DOP853 solution, and the time."""
    y0 = np.concatenate([START["b"], R_to_quat(R0), START["nu"], START["Omega"]])
    rhs = quaternion_rhs(ODIN, FORCE, TORQUE)
    ref = solve_ivp(rhs, (0, T), y0, method="DOP853", rtol=1e-13, atol=1e-13).y[:, -1]

    def error(b, R):
        return max(np.linalg.norm(b - ref[0:3]), np.linalg.norm(R - quat_to_R(ref[3:7])))

    sim = Simulator(ODIN, dt=dt)
    n = int(round(T / dt))

    def run_sim():
        sim.reset(**START)
        for _ in range(n):  # one call per step: what a control loop pays
            sim.step(FORCE, TORQUE)

    def run_sim_one_call():
        sim.reset(**START)
        sim.step(FORCE, TORQUE, n_steps=n)

    t_sim_one = best_of(run_sim_one_call)
    t_sim = best_of(run_sim)
    err_sim = error(sim.b[0], sim.R[0])
    # The loosest DOP853 tolerance that is at least as accurate as rkcg4.
    for tol in 10.0 ** -np.arange(4, 14, 0.25):
        sol = solve_ivp(rhs, (0, T), y0, method="DOP853", rtol=tol, atol=tol)
        y = sol.y[:, -1]
        err_ivp = error(y[0:3], quat_to_R(y[3:7]))
        if err_ivp <= err_sim:
            break
    t_ivp = best_of(lambda: solve_ivp(rhs, (0, T), y0, method="DOP853", rtol=tol, atol=tol), 3)
    return err_sim, t_sim, t_sim_one, err_ivp, tol, t_ivp


def main():
    print(f"numba threads: {__import__('numba').get_num_threads()}, cores: {os.cpu_count()}\n")
    print("| measurement | value | target |")
    print("|---|---|---|")
    print(f"| rkcg4 step, N = 1, call overhead included | {single_step_cost() * 1e6:.2f} us | <= 5 us |")
    for n, calls in ((64, 5000), (1024, 500), (4096, 150), (8192, 80)):
        target = ">= 2,000,000" if n == 4096 else ""
        print(f"| throughput N = {n} (1 step per call) | {throughput(n, calls):,.0f} vehicle-steps/s | {target} |")
    for parallel in (False, True):
        kind = "multi-threaded" if parallel else "single-threaded"
        print(f"| N = 4096, {kind} kernel | {throughput(4096, 150, parallel):,.0f} vehicle-steps/s | |")
    err_sim, t_sim, t_sim_one, err_ivp, tol, t_ivp = trajectory_error_and_time()
    print(f"| 8 s trajectory, rkcg4 dt = 0.01, 800 calls | {t_sim * 1e3:.2f} ms, error {err_sim:.1e} | |")
    print(f"| the same in one call (n_steps = 800) | {t_sim_one * 1e3:.3f} ms | |")
    print(f"| same by solve_ivp DOP853, rtol = atol = {tol:.1e} | {t_ivp * 1e3:.1f} ms, error {err_ivp:.1e} | |")
    print(f"| speed-up at equal accuracy, 800 calls | {t_ivp / t_sim:.0f}x | >= 100x |")
    print(f"| speed-up at equal accuracy, one call | {t_ivp / t_sim_one:.0f}x | |")


if __name__ == "__main__":
    main()
