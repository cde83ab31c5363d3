"""Relative-velocity hydrodynamics: which terms act on the velocity relative to the water.

In the standard marine-craft model (Fossen 2011, Sec. 10.3) the drag and the added-mass Coriolis /
centripetal terms act on nu_r = nu - R^T v_c, the rigid-body terms on nu (docs/model.md). For a
current constant in the inertial frame the model is then Galilean invariant: the motion relative to
the water does not depend on the current.
"""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from auv_gym import ODIN, Simulator, so3

from .reference_model import R_to_quat, quat_to_R

R0 = so3.exp([0.4, -0.3, 0.6])
CURRENT = np.array([0.3, -0.2, 0.1])  # m/s, inertial
# Anisotropic, non-diagonal added mass and added inertia: the Munk moment (M nu) x nu of the
# still-water model is then non-zero for a vehicle drifting with the water.
ANISOTROPIC = ODIN.replace(
    added_mass=[[60.0, 8.0, -5.0], [8.0, 95.0, 4.0], [-5.0, 4.0, 130.0]], added_inertia=(0.6, 0.3, 0.9)
)
NEUTRAL = ANISOTROPIC.replace(buoyancy=ANISOTROPIC.weight, r_cb=(0.0, 0.0, 0.0))


def added_mass_matrix(params):
    a = np.asarray(params.added_mass, dtype=float)
    return np.diag(a) if a.ndim == 1 else a


@pytest.mark.parametrize("params", [NEUTRAL, NEUTRAL.replace(added_mass=(70.0, 70.0, 70.0))])
@pytest.mark.parametrize("simd", [True, False])
def test_vehicle_at_rest_in_the_water_drifts_with_it(params, simd):
    """W = B, r_CB = 0, nu = R^T v_c, Omega = 0, no input: no hydrodynamic force or torque, so the
    vehicle keeps its attitude and drifts with the current, whatever its added mass. 100 s at
    dt = 0.01 (1e4 steps); measured: |Omega| ~ 1e-20 rad/s, |nu_r| ~ 1e-17 m/s, position error ~ 1e-14 m
    (round-off of nu_r = nu - R^T v_c only). Bounds: 1e-12 on rates, 1e-9 m on the 36 m drift."""
    n = 3
    sim = Simulator(params, num_envs=n, simd=simd)
    R = so3.exp([[0.4, -0.3, 0.6], [0.0, 0.0, 0.0], [-1.0, 2.0, 0.5]])
    sim.reset(b=np.zeros((n, 3)), R=R, nu=np.einsum("nji,j->ni", R, CURRENT))
    sim.current = CURRENT
    sim.step(np.zeros(3), np.zeros(3), n_steps=10_000)
    nu_r = sim.nu - np.einsum("nji,j->ni", sim.R, CURRENT)
    assert np.abs(sim.Omega).max() < 1e-12
    assert np.abs(nu_r).max() < 1e-12
    assert np.abs(sim.R - R).max() < 1e-12
    assert np.abs(sim.b - 100.0 * CURRENT).max() < 1e-9


def test_the_still_water_model_would_turn_the_drifting_vehicle():
    """The check above can tell the models apart: with the Munk moment on nu instead of nu_r, the
    drifting anisotropic vehicle of that test would feel (M nu) x nu, here about 2 N m."""
    M = NEUTRAL.M
    nu = R0.T @ CURRENT
    assert np.linalg.norm(np.cross(M @ nu, nu)) > 1.0


def test_motion_relative_to_the_water_does_not_depend_on_the_current():
    """Galilean invariance: a forced, turning vehicle in a constant current follows, relative to the
    water, the path it follows in still water (same R, Omega and nu_r; b shifted by v_c t). The two
    runs integrate different ODEs (nu = nu_r + R^T v_c mixes in the attitude), so they agree to the
    integrator's truncation error only: rkcg4 at dt = 0.01 over 4 s, measured 1.8e-10; bound 1e-9."""
    force, torque = np.array([40.0, -20.0, 30.0]), np.array([5.0, -3.0, 4.0])
    nu0, Om0 = np.array([0.5, 0.2, -0.1]), np.array([0.5, -0.4, 0.3])
    still, moving = Simulator(ANISOTROPIC), Simulator(ANISOTROPIC)
    still.reset(R=R0, nu=nu0, Omega=Om0)
    moving.reset(R=R0, nu=nu0 + R0.T @ CURRENT, Omega=Om0)
    moving.current = CURRENT
    for sim in (still, moving):
        sim.step(force, torque, n_steps=400)
    gap = [
        np.abs(moving.R - still.R).max(),
        np.abs(moving.Omega - still.Omega).max(),
        np.abs(moving.nu[0] - moving.R[0].T @ CURRENT - still.nu[0]).max(),
        np.abs(moving.b - 4.0 * CURRENT - still.b).max(),
    ]
    print("relative-motion gap (R, Omega, nu_r, b):", gap)
    assert max(gap) < 1e-9
    assert np.abs(moving.b - still.b).max() > 1.0  # the current did carry the vehicle


def split_form_rhs(params, force, torque, current):
    """The hydrodynamic model as stated, before any simplification, independently of the package:
    M_RB nu' + M_A nu_r' = -m Omega x nu + (M_A nu_r) x Omega + D(nu_r) nu_r + (W - B) R^T e3 + phi,
    J Omega' = (J Omega) x Omega + (M_A nu_r) x nu_r + D(Omega) Omega - r_CB x (B R^T e3) + tau,
    with nu_r = nu - R^T v_c and nu_r' = nu' + Omega x (R^T v_c); quaternion attitude."""
    m, MA, J = params.mass, added_mass_matrix(params), params.J
    Dn, Do = params.D_nu, params.D_Omega
    W, B, rcb = params.weight, params.buoyancy, params.r_cb_vector

    def rhs(t, y):
        q, nu, Om = y[3:7], y[7:10], y[10:13]
        R = quat_to_R(q)
        g = R.T @ np.array([0.0, 0.0, 1.0])
        nu_c = R.T @ current
        nu_r = nu - nu_c
        rhs_nu = -m * np.cross(Om, nu) + np.cross(MA @ nu_r, Om) + Dn * np.abs(nu_r) * nu_r + (W - B) * g + force
        # M_A nu_r' = M_A nu' + M_A (Omega x nu_c): move the known part to the right-hand side
        dnu = np.linalg.solve(m * np.eye(3) + MA, rhs_nu - MA @ np.cross(Om, nu_c))
        dOm = np.linalg.solve(
            J, np.cross(J @ Om, Om) + np.cross(MA @ nu_r, nu_r) + Do * np.abs(Om) * Om - np.cross(rcb, B * g) + torque
        )
        w, x, yq, z = q
        ox, oy, oz = Om
        dq = 0.5 * np.array(
            [-x * ox - yq * oy - z * oz, w * ox + yq * oz - z * oy, w * oy + z * ox - x * oz, w * oz + x * oy - yq * ox]
        )
        return np.concatenate([R @ nu, dq, dnu, dOm])

    return rhs


def test_kernel_agrees_with_the_unsimplified_model():
    """The kernel integrates M nu_r' = (M nu_r) x Omega + ..., nu' = nu_r' + (R^T v_c) x Omega; the
    reference integrates the split rigid-body / added-mass form above (DOP853, rtol = atol = 1e-13),
    with anisotropic added mass, a current and a held force and torque, 4 s. The gap shrinks with
    rkcg4's order (measured in R: 5.8e-8, 9.9e-9, 8.6e-10, 1.5e-10 at dt = 0.02 ... 0.0025, the last
    near the reference's own error), so it is the integrator's truncation, not a model difference:
    at dt = 0.0025 the bound 1e-9 is 7x the measured gap."""
    force, torque = np.array([40.0, -20.0, 30.0]), np.array([5.0, -3.0, 4.0])
    b0, nu0, Om0 = np.array([0.1, -0.2, 0.3]), np.array([0.5, 0.2, -0.1]), np.array([0.5, -0.4, 0.3])
    y0 = np.concatenate([b0, R_to_quat(R0), nu0, Om0])
    rhs = split_form_rhs(ANISOTROPIC, force, torque, CURRENT)
    ref = solve_ivp(rhs, (0, 4), y0, method="DOP853", rtol=1e-13, atol=1e-13).y[:, -1]
    sim = Simulator(ANISOTROPIC, dt=0.0025)
    sim.reset(b=b0, R=R0, nu=nu0, Omega=Om0)
    sim.current = CURRENT
    sim.step(force, torque, n_steps=1600)
    errors = [
        np.linalg.norm(sim.b[0] - ref[0:3]),
        np.linalg.norm(sim.R[0] - quat_to_R(ref[3:7])),
        np.linalg.norm(sim.nu[0] - ref[7:10]),
        np.linalg.norm(sim.Omega[0] - ref[10:13]),
    ]
    print("vs the split form (b, R, nu, Omega):", errors)
    assert max(errors) < 1e-9


def test_drag_alone_would_not_pass_the_reference():
    """Sanity of the reference test: the same run with the added-mass terms on nu (the previous
    model: only the drag on nu_r) differs from the reference by far more than its 1e-9 bound."""
    force, torque = np.array([40.0, -20.0, 30.0]), np.array([5.0, -3.0, 4.0])
    nu0, Om0 = np.array([0.5, 0.2, -0.1]), np.array([0.5, -0.4, 0.3])
    p = ANISOTROPIC
    M, J = p.M, p.J

    def previous(t, y):  # the previous kernel's model, quaternion form
        q, nu, Om = y[3:7], y[7:10], y[10:13]
        R = quat_to_R(q)
        g = R.T @ np.array([0.0, 0.0, 1.0])
        nu_r = nu - R.T @ CURRENT
        dnu = np.linalg.solve(
            M, np.cross(M @ nu, Om) + p.D_nu * np.abs(nu_r) * nu_r + (p.weight - p.buoyancy) * g + force
        )
        dOm = np.linalg.solve(
            J,
            np.cross(J @ Om, Om)
            + np.cross(M @ nu, nu)
            + p.D_Omega * np.abs(Om) * Om
            - np.cross(p.r_cb_vector, p.buoyancy * g)
            + torque,
        )
        dy = split_form_rhs(p, force, torque, CURRENT)(t, y)
        dy[7:10], dy[10:13] = dnu, dOm
        return dy

    y0 = np.concatenate([np.zeros(3), R_to_quat(R0), nu0, Om0])
    kw = dict(method="DOP853", rtol=1e-11, atol=1e-11)
    a = solve_ivp(previous, (0, 4), y0, **kw).y[:, -1]
    b = solve_ivp(split_form_rhs(p, force, torque, CURRENT), (0, 4), y0, **kw).y[:, -1]
    assert np.abs(a - b).max() > 1e-4
