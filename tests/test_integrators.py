"""The integrators against themselves and against an independent integration.

Tolerances are stated where they are used; each says why it is what it is.
"""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from auv_gym import INTEGRATORS, ODIN, Simulator, so3

from .reference_model import R_to_quat, quat_to_R, quaternion_rhs

R0 = so3.exp([0.4, -0.3, 0.6])  # tilted start
FORCE = np.array([40.0, -20.0, 30.0])
TORQUE = np.array([5.0, -3.0, 4.0])
GEOMETRIC = ["rkcg4", "cg3", "cg4", "lgvi", "lgvi-thesis"]


def forced_run(name, h, T, attitude_only=False, params=ODIN):
    """A held force/torque run from a tilted, spinning, moving state; returns the packed state."""
    sim = Simulator(params, integrator=name, dt=h, num_envs=1, attitude_only=attitude_only)
    sim.reset(b=[0.1, -0.2, 0.3], R=R0, nu=None if attitude_only else [0.5, 0.2, -0.1], Omega=[0.5, -0.4, 0.3])
    sim.step(FORCE, TORQUE, n_steps=int(round(T / h)))
    return sim.get_state()[0]


def observed_order(name, steps, T, attitude_only):
    """Slope of log(global error) against log(h), the reference being rkcg4 at h_min / 16."""
    ref = forced_run("rkcg4", steps[-1] / 16, T, attitude_only)
    errors = [np.linalg.norm(forced_run(name, h, T, attitude_only) - ref) for h in steps]
    return np.polyfit(np.log(steps), np.log(errors), 1)[0], errors


@pytest.mark.parametrize(
    "name, low, high",
    [("rkcg4", 3.8, 4.6), ("cg4", 3.8, 4.6), ("rk4", 3.8, 4.6), ("cg3", 2.8, 3.4)],
)
def test_order_6dof(name, low, high):
    """6-DOF with drag, restoring forces and a held force/torque, 4 s, h = 0.2 ... 0.025."""
    slope, errors = observed_order(name, [0.2, 0.1, 0.05, 0.025], 4.0, attitude_only=False)
    assert low <= slope <= high, (slope, errors)


@pytest.mark.parametrize("name, low, high", [("lgvi", 1.8, 2.2), ("lgvi-thesis", 0.8, 1.2), ("rkcg4", 3.8, 4.6)])
def test_order_attitude_plant(name, low, high):
    slope, errors = observed_order(name, [0.1, 0.05, 0.025, 0.0125], 4.0, attitude_only=True)
    assert low <= slope <= high, (slope, errors)


@pytest.mark.slow
def test_reversed_exponentials_lose_the_fourth_order():
    """docs/model.md: applying L before E in rkcg4's update drops the order to 2. Checks the test can
    tell the two apart (so that the order tests above would catch such a bug)."""
    from dataclasses import replace

    good = INTEGRATORS["rkcg4"]
    T = good.T.copy()
    T[-1, 1], T[-1, 2] = good.T[-1, 2], good.T[-1, 1]
    INTEGRATORS["rkcg4-swapped"] = replace(good, name="rkcg4-swapped", T=T)
    try:
        slope, _ = observed_order("rkcg4-swapped", [0.2, 0.1, 0.05, 0.025], 4.0, attitude_only=True)
    finally:
        del INTEGRATORS["rkcg4-swapped"]
    assert 1.7 < slope < 2.5


@pytest.mark.parametrize("name", GEOMETRIC)
def test_stays_on_so3_for_100k_steps(name):
    """Geometric methods build R from exponentials / Cayley maps only, so R^T R - I grows by
    round-off alone. Measured for rkcg4: 1.6e-14 after 1e3 steps, 4.9e-13 after 1e4, 1.0e-11 after
    1e5, i.e. about linear growth of n * eps / 2 (each step's products round the same way on
    average). The 1e-10 bound (the issue's) is 4-10x above what every method reaches."""
    attitude_only = name.startswith("lgvi")
    sim = Simulator(ODIN, integrator=name, dt=0.01, num_envs=1, attitude_only=attitude_only)
    sim.reset(R=R0, Omega=[0.5, -0.4, 0.3])
    sim.step(np.zeros(3), 0.5 * TORQUE, n_steps=100_000)
    err = so3.orthogonality_error(sim.R)[0]
    assert err <= 1e-10, err
    assert np.isfinite(sim.Omega).all()


@pytest.mark.slow
def test_rk4_drifts_off_so3():
    """Classical RK4 on the entries of R leaves SO(3) by a truncation-error amount every step (no
    projection). On the drag-free attitude plant the body keeps spinning, so the drift keeps growing:
    measured 1.6e-8 after 1e5 steps against rkcg4's 1e-13, five orders of magnitude."""
    errs = {}
    for name in ("rk4", "rkcg4"):
        sim = Simulator(ODIN, integrator=name, dt=0.01, num_envs=1, attitude_only=True)
        sim.reset(R=R0, Omega=[1.0, -0.8, 0.6])
        sim.step(np.zeros(3), np.zeros(3), n_steps=100_000)
        errs[name] = so3.orthogonality_error(sim.R)[0]
    print(f"||R^T R - I|| after 1e5 steps: rk4 {errs['rk4']:.2e}, rkcg4 {errs['rkcg4']:.2e}")
    assert errs["rk4"] > 1e-8
    assert errs["rk4"] > 1e4 * errs["rkcg4"]


def free_body_invariants(sim):
    """Kinetic energy and spatial angular momentum R J Omega of a free rigid body."""
    J = ODIN.J
    Om, R = sim.Omega[0], sim.R[0]
    return 0.5 * Om @ J @ Om, R @ J @ Om


def test_lgvi_free_rigid_body_invariants():
    """No drag, B = W, r_CB = 0, no input: a free rigid body. The LGVI conserves the spatial angular
    momentum exactly (it is a discrete Noether quantity) and keeps the energy error bounded with no
    drift; here both stay at round-off level. 50,000 steps at h = 0.1 (5000 s); measured relative
    errors 3.8e-12 (energy) and 1.9e-12 (momentum), round-off accumulating about linearly
    (n * eps = 1.1e-11). The bound 1e-10 is 10x that: any truncation-level drift (>= 1e-6 at this h)
    fails it. rkcg4, printed for comparison, drifts in momentum (5e-10) but not measurably in energy."""
    free = ODIN.replace(buoyancy=ODIN.weight, r_cb=(0, 0, 0), drag=(0,) * 6)
    report = {}
    for name in ("lgvi", "rkcg4"):
        sim = Simulator(free, integrator=name, dt=0.1, num_envs=1, attitude_only=True)
        sim.reset(R=R0, Omega=[0.5, -0.4, 0.3])
        E0, L0 = free_body_invariants(sim)
        dE, dL = 0.0, 0.0
        for _ in range(50):
            sim.step(np.zeros(3), np.zeros(3), n_steps=1000)
            E, L = free_body_invariants(sim)
            dE = max(dE, abs(E - E0) / E0)
            dL = max(dL, np.linalg.norm(L - L0) / np.linalg.norm(L0))
        report[name] = (dE, dL)
    print("max relative energy / momentum error over 5e4 steps:", report)
    dE, dL = report["lgvi"]
    assert dL < 1e-10
    assert dE < 1e-10


def test_agrees_with_solve_ivp_quaternions():
    """rkcg4 at dt = 0.01 against DOP853 (rtol = atol = 1e-13) on an independent quaternion model,
    4 s of held force/torque from a tilted, spinning state. rkcg4's own error is ~1e-10 here (order
    4, error constant ~1e-2), so 1e-8 m and 1e-8 in ||R - R_ref||_F leave a margin of ~100."""
    y0 = np.concatenate([[0.1, -0.2, 0.3], R_to_quat(R0), [0.5, 0.2, -0.1], [0.5, -0.4, 0.3]])
    sol = solve_ivp(quaternion_rhs(ODIN, FORCE, TORQUE), (0, 4), y0, method="DOP853", rtol=1e-13, atol=1e-13)
    ref = sol.y[:, -1]
    x = forced_run("rkcg4", 0.01, 4.0)
    pos_err = np.linalg.norm(x[0:3] - ref[0:3])
    rot_err = np.linalg.norm(x[3:12].reshape(3, 3) - quat_to_R(ref[3:7]))
    print(f"vs DOP853: position {pos_err:.2e} m, attitude {rot_err:.2e}")
    assert pos_err < 1e-8
    assert rot_err < 1e-8
    assert np.linalg.norm(x[12:15] - ref[7:10]) < 1e-8
    assert np.linalg.norm(x[15:18] - ref[10:13]) < 1e-8
