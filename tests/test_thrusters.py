"""Thrusters (auv_gym/thrusters.py, docs/thrusters.md): allocation matrix, thrust curve and deadband, lag,
saturation, allocator, failure, bad data, and the numba twins against the numpy functions."""

import math

import numpy as np
import pytest

from auv_gym import thrusters as T
from auv_gym.params import BLUEROV2_HEAVY, BLUEROV2_HEAVY_LINEAR_DAMPING
from auv_gym.thrusters import BLUEROV2_HEAVY_THRUSTERS as ROV
from auv_gym.thrusters import ODIN_THRUSTERS as ODIN_T
from auv_gym.thrusters import ThrusterFailure, ThrusterSet

RNG = np.random.default_rng(23)

# A square set: three of ODIN's horizontal and three of its vertical thrusters (B is 6 x 6 and invertible),
# with the T200 curves and deadband so that the allocator's inverse curve is exercised.
SQUARE = ThrusterSet(
    positions=ODIN_T.positions[:3] + ODIN_T.positions[4:7],
    directions=ODIN_T.directions[:3] + ODIN_T.directions[4:7],
    forward_curve=T.T200_16V_FORWARD,
    reverse_curve=T.T200_16V_REVERSE,
    deadband=T.T200_DEADBAND,
    time_constant=0.05,
)

# Blue Robotics T200 public performance data at 16 V (September 2019): thrust (N) at command (PWM - 1500)/400,
# read at 0.1 steps (docs/thrusters.md lists them with the source).
T200_DATA_COMMAND = np.array([0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0])
T200_DATA_FORWARD = np.array([0.756, 3.914, 8.007, 12.544, 17.882, 23.842, 30.470, 37.454, 45.594, 51.436])
T200_DATA_REVERSE = np.array([0.667, 3.158, 6.361, 10.009, 14.101, 19.038, 24.065, 29.358, 35.853, 39.908])


def test_allocation_matrix_columns_are_direction_and_moment_about_cg():
    """Column i of B is (d_i, r_i x d_i): checked by hand for a BlueROV2 horizontal and vertical thruster;
    sliding a thruster along its own line of action leaves its column unchanged ((r + s d) x d = r x d)."""
    h = math.sqrt(0.5)
    expected_1 = [h, -h, 0.0, 0.085 * h, 0.085 * h, -(0.156 + 0.111) * h]  # at (0.156, 0.111, 0.085)
    expected_5 = [0.0, 0.0, -1.0, -0.218, 0.120, 0.0]  # at (0.120, 0.218, 0), pushing up (-z)
    np.testing.assert_allclose(ROV.B[:, 0], expected_1, rtol=0, atol=1e-15)
    np.testing.assert_allclose(ROV.B[:, 4], expected_5, rtol=0, atol=1e-15)
    pos, dirs = np.array(ROV.positions), np.array(ROV.directions)
    np.testing.assert_allclose(T.allocation_matrix(pos + 0.37 * dirs, dirs), ROV.B, rtol=0, atol=1e-15)
    for thrusters in (ROV, ODIN_T, SQUARE):
        assert np.linalg.matrix_rank(thrusters.B) == 6  # every set controls all six axes
    assert np.linalg.cond(SQUARE.B) < 10


def test_square_invertible_allocator_inverts_exactly():
    """With B square and invertible and no thruster saturated, wrench -> commands -> steady thrust ->
    B t returns the wrench to round-off on 200 random wrenches, each scaled to need at most 95 % of a
    thruster's limit; bound 1e-12 relative to the largest component (measured: 8e-16, i.e. 3e-14 N)."""
    w = RNG.uniform(-1, 1, (200, 6)) * [40, 40, 40, 10, 10, 10]
    lower, upper = SQUARE.limits
    need = w @ SQUARE.B_pinv.T
    w *= np.minimum(1.0, 0.95 / np.max(np.maximum(need / upper, need / lower), axis=1))[:, None]
    for mode in T.SATURATION_MODES:
        alloc = T.allocate(SQUARE, w, saturation=mode)
        assert not alloc.saturated.any()
        delivered = T.wrench(SQUARE, T.steady_thrust(SQUARE, alloc.commands))
        assert np.max(np.abs(delivered - w)) <= 1e-12 * np.max(np.abs(w))
        np.testing.assert_allclose(alloc.wrench, w, rtol=0, atol=1e-12 * np.max(np.abs(w)))


def test_overactuated_allocator_reproduces_feasible_wrenches():
    """Eight thrusters, requests within reach: the pseudo-inverse delivers them (both modes agree)."""
    w = RNG.uniform(-1, 1, (50, 6)) * [30, 30, 30, 5, 3, 5]
    for thrusters in (ROV, ODIN_T):
        a = T.allocate(thrusters, w, "scale")
        b = T.allocate(thrusters, w, "redistribute")
        assert not a.saturated.any()
        np.testing.assert_allclose(a.wrench, w, rtol=0, atol=1e-11)
        np.testing.assert_array_equal(a.thrust, b.thrust)


def test_scaling_keeps_the_direction_and_the_limits():
    """Beyond reach, uniform scaling delivers lambda w with lambda < 1: parallel to the request (the
    part orthogonal to it below 1e-12 of its norm), every thrust within its limit, the binding ones
    flagged saturated and sitting exactly on their limit."""
    w = RNG.normal(0, 150, (100, 6))
    alloc = T.allocate(ROV, w, "scale")
    lower, upper = ROV.limits
    assert np.all(alloc.thrust >= lower) and np.all(alloc.thrust <= upper)
    lam = np.sum(alloc.wrench * w, axis=1) / np.sum(w * w, axis=1)
    assert np.all(lam < 1) and np.all(lam > 0)
    orthogonal = alloc.wrench - lam[:, None] * w
    assert np.max(np.linalg.norm(orthogonal, axis=1) / np.linalg.norm(w, axis=1)) < 1e-12
    assert np.all(alloc.saturated.any(axis=1))
    at_limit = (alloc.thrust == upper) | (alloc.thrust == lower)
    np.testing.assert_array_equal(alloc.saturated, at_limit)
    np.testing.assert_array_equal(alloc.saturated, T.saturated(ROV, alloc.commands))


def test_redistribution_delivers_more_when_some_thrusters_saturate():
    """ODIN at full surge (every horizontal thruster at 53 N by the pseudo-inverse) plus 20 N m of yaw:
    scaling shrinks the whole request (surge and yaw together); redistribution holds the two saturated
    thrusters at their limit and gives the yaw to the other two, so it misses the request by less.
    Measured: error 28.9 N (scaling: 121 N, 16 N m) against 17.4 N (redistribution: 141 N, 4.8 N m);
    both within the limits."""
    w = np.array([[150.0, 0.0, 0.0, 0.0, 0.0, 20.0]])
    scaled, redist = T.allocate(ODIN_T, w, "scale"), T.allocate(ODIN_T, w, "redistribute")
    lower, upper = ODIN_T.limits
    for a in (scaled, redist):
        assert np.all(a.thrust >= lower) and np.all(a.thrust <= upper)
        assert a.saturated.any()
    err_scaled = np.linalg.norm(scaled.wrench - w)
    err_redist = np.linalg.norm(redist.wrench - w)
    assert err_redist < 0.8 * err_scaled
    np.testing.assert_allclose(redist.wrench[0, 1:5], 0.0, atol=1e-12)  # no sway, heave, roll, pitch leak


def test_axis_capacity_matches_the_documented_reach():
    """The pure-axis reach of ODIN's judgement layout (docs/thrusters.md): 150 N surge and sway, 212.1 N
    heave, 60.0 N m roll and pitch, 84.9 N m yaw, the same by the linear program and by the allocator;
    for the BlueROV2 Heavy, scaling reaches less than the LP where forward and reverse limits differ."""
    lp = T.axis_capacity(ODIN_T)
    expected = [150.0, 150.0, 150.0 * math.sqrt(2), 60.0, 60.0, 60.0 * math.sqrt(2)]
    np.testing.assert_allclose(lp[:, 1], expected, rtol=1e-9)
    np.testing.assert_allclose(lp[:, 0], -np.array(expected), rtol=1e-9)
    np.testing.assert_allclose(T.allocator_axis_capacity(ODIN_T), lp, rtol=1e-9)
    rov_lp, rov_alloc = T.axis_capacity(ROV), T.allocator_axis_capacity(ROV)
    assert np.all(rov_alloc[:, 1] <= rov_lp[:, 1] + 1e-9) and np.all(rov_alloc[:, 0] >= rov_lp[:, 0] - 1e-9)
    np.testing.assert_allclose(rov_lp[2], [-4 * T.T200_16V_FORWARD[0] - 4 * T.T200_16V_FORWARD[1],
                                           4 * sum(T.T200_16V_REVERSE)], rtol=1e-9)  # fmt: skip


def test_lag_reaches_63_percent_at_one_time_constant():
    """A step of the target from 0 to 10 N: after t = tau the thrust is 10 (1 - e^-1) = 6.3212 N,
    whatever the step size (the update is exact under a held target: 1, 10 or 100 steps agree to
    1e-13 N, the round-off of 100 products; measured 2.4e-14 N); tau = 0 follows the target at once."""
    tau = ROV.packed()[0, T.T_TAU]
    target = np.full((1, ROV.n), 10.0)
    for steps in (1, 10, 100):
        t = np.zeros((1, ROV.n))
        factors = ROV.lag_factors(tau / steps)
        for _ in range(steps):
            t = T.advance_thrust(t, target, factors)
        np.testing.assert_allclose(t, 10.0 * (1.0 - math.exp(-1.0)), rtol=0, atol=1e-13)
    instant = ThrusterSet(ROV.positions, ROV.directions, T.T200_16V_FORWARD, T.T200_16V_REVERSE, time_constant=0.0)
    np.testing.assert_array_equal(instant.lag_factors(0.01), 0.0)
    np.testing.assert_array_equal(T.advance_thrust(np.zeros((1, 8)), target, instant.lag_factors(0.01)), target)


def test_mean_thrust_is_the_lag_trajectory_average():
    """The thrust held over a step is the exact lag's mean over it: the average of the closed-form
    trajectory T + (t0 - T) exp(-s / tau) at 20,000 midpoints of a 0.05 s step equals mean_thrust to
    1e-8 N (the midpoint rule's error, (dt/n)^2 / 24 times the curvature: ~1e-9 N here), for the BlueROV2
    (tau = 0.03 s, shorter than the step) and ODIN (tau = 0.1 s); tau = 0 holds the target itself."""
    dt, n = 0.05, 20_000
    s = (np.arange(n) + 0.5) * dt / n
    t0 = np.linspace(-20.0, 30.0, 8)[None, :]
    target = np.full((1, 8), 12.0)
    for thrusters in (ROV, ODIN_T):
        tau = thrusters.packed()[:, T.T_TAU]
        trajectory = target + (t0 - target) * np.exp(-s[:, None] / tau[None, :])
        mean = T.mean_thrust(t0, target, thrusters.mean_lag_factors(dt))
        np.testing.assert_allclose(mean[0], trajectory.mean(axis=0), rtol=0, atol=1e-8)
    instant = ThrusterSet(ROV.positions, ROV.directions, T.T200_16V_FORWARD, T.T200_16V_REVERSE, time_constant=0.0)
    np.testing.assert_array_equal(T.mean_thrust(t0, target, instant.mean_lag_factors(dt)), target)


def test_deadband():
    """|u| <= 0.075 gives no thrust; the curve starts from 0 at the deadband's edge (a thrust of
    a s, s = (u - d)/(1 - d), just beyond it) and the inverse maps a tiny thrust just outside it."""
    d = T.T200_DEADBAND
    u = np.array([[0.0, d, -d, 0.5 * d, -0.9 * d, d + 1e-6, -(d + 1e-6), 1.0]])
    t = T.steady_thrust(ROV, u)
    np.testing.assert_array_equal(t[0, :5], 0.0)
    a_fwd, a_rev = T.T200_16V_FORWARD[0], T.T200_16V_REVERSE[0]
    np.testing.assert_allclose(t[0, 5], a_fwd * 1e-6 / (1 - d), rtol=1e-5)
    np.testing.assert_allclose(t[0, 6], -a_rev * 1e-6 / (1 - d), rtol=1e-5)
    back = T.command_for_thrust(ROV, np.array([[1e-9, -1e-9, 0, 0, 0, 0, 0, 0]]))
    assert d < back[0, 0] < d + 1e-9 and -d - 1e-9 < back[0, 1] < -d and back[0, 2] == 0.0


def test_forward_reverse_asymmetry_and_the_fit_to_the_t200_data():
    """The T200 curve at 16 V: 51.44 N forward and 39.91 N reverse at full command (ratio 0.776, as the
    published 5.25 / 4.1 kgf); the quadratic fit stays within 2.0 N of the published data at every
    0.1 of the command (its measured largest residual over the 0.05-step table is 1.81 N)."""
    full = T.steady_thrust(ROV, np.array([[1.0, -1.0, 0.5, -0.5, 0, 0, 0, 0]]))[0]
    np.testing.assert_allclose(full[:2], [51.436, -39.908], rtol=0, atol=1e-9)
    assert -full[1] / full[0] == pytest.approx(0.776, abs=1e-3)
    assert full[2] > -full[3]  # asymmetric at half command too
    u = np.zeros((len(T200_DATA_COMMAND), 8))
    u[:, 0], u[:, 1] = T200_DATA_COMMAND, -T200_DATA_COMMAND
    t = T.steady_thrust(ROV, u)
    assert np.max(np.abs(t[:, 0] - T200_DATA_FORWARD)) < 2.0
    assert np.max(np.abs(-t[:, 1] - T200_DATA_REVERSE)) < 2.0
    # The inverse curve undoes the curve to round-off over the whole range.
    cmd = RNG.uniform(-1, 1, (100, 8))
    cmd[np.abs(cmd) <= T.T200_DEADBAND] = 0.5
    np.testing.assert_allclose(T.command_for_thrust(ROV, T.steady_thrust(ROV, cmd)), cmd, rtol=0, atol=1e-13)


def test_thrust_limit_below_the_curve_end_saturates_earlier():
    """A limit below the curve's end caps the thrust and flags saturation before |u| = 1."""
    capped = ThrusterSet(ROV.positions, ROV.directions, T.T200_16V_FORWARD, T.T200_16V_REVERSE,
                         deadband=T.T200_DEADBAND, max_forward=30.0, max_reverse=25.0)  # fmt: skip
    u = np.array([[0.9, -0.9, 0.5, -0.5, 0, 0, 0, 0]])
    np.testing.assert_allclose(T.steady_thrust(capped, u)[0, :2], [30.0, -25.0])
    np.testing.assert_array_equal(T.saturated(capped, u)[0, :4], [True, True, False, False])


def test_failure_zeroes_or_weakens_a_thruster_from_its_onset():
    """Thruster 2 dead from t = 3 s, thruster 5 at 40 % from t = 1 s: the health factors, and the wrench
    they leave, before and after each onset."""
    onset, factor = T.failure_table([ThrusterFailure(2, 0.0, 3.0), ThrusterFailure(5, 0.4, 1.0)], ROV.n)
    times = np.array([0.0, 1.0, 2.999, 3.0, 10.0])
    h = T.health(times, onset, factor)
    expected = np.ones((5, ROV.n))
    expected[1:, 5] = 0.4
    expected[3:, 2] = 0.0
    np.testing.assert_array_equal(h, expected)
    thrust = np.tile(T.steady_thrust(ROV, np.full((1, 8), 0.6)), (5, 1))
    np.testing.assert_allclose(T.wrench(ROV, h * thrust), (h * thrust) @ ROV.B.T)
    np.testing.assert_allclose(T.wrench(ROV, h * thrust)[4] - T.wrench(ROV, thrust)[4],
                               -ROV.B[:, 2] * thrust[4, 2] - 0.6 * ROV.B[:, 5] * thrust[4, 5], atol=1e-12)  # fmt: skip
    with pytest.raises(ValueError, match="fails twice"):
        T.failure_table([ThrusterFailure(1), ThrusterFailure(1, 0.5)], 8)
    with pytest.raises(ValueError, match="ThrusterFailure.thruster must be < 8"):
        T.failure_table([ThrusterFailure(8)], 8)


GOOD = dict(positions=[(0.1, 0.0, 0.0)], directions=[(1.0, 0.0, 0.0)], forward_curve=(10.0, 5.0),
            reverse_curve=(8.0, 4.0))  # fmt: skip


@pytest.mark.parametrize(
    ("change", "field"),
    [
        ({"positions": [(0.1, 0.0)]}, "ThrusterSet.positions"),
        ({"positions": "front"}, "ThrusterSet.positions"),
        ({"positions": [(np.nan, 0.0, 0.0)]}, "ThrusterSet.positions"),
        ({"directions": [(0.9, 0.0, 0.0)]}, "ThrusterSet.directions"),
        ({"directions": [(1.0, 0.0, 0.0), (0.0, 1.0, 0.0)]}, "ThrusterSet.directions"),
        ({"forward_curve": (-1.0, 5.0)}, "ThrusterSet.forward_curve"),
        ({"forward_curve": (10.0, -6.0)}, "ThrusterSet.forward_curve"),
        ({"reverse_curve": (0.0, 0.0)}, "ThrusterSet.reverse_curve"),
        ({"reverse_curve": (1.0, 2.0, 3.0)}, "ThrusterSet.reverse_curve"),
        ({"deadband": 1.0}, "ThrusterSet.deadband"),
        ({"deadband": -0.1}, "ThrusterSet.deadband"),
        ({"time_constant": -0.01}, "ThrusterSet.time_constant"),
        ({"max_forward": 0.0}, "ThrusterSet.max_forward"),
        ({"max_reverse": 13.0}, "ThrusterSet.max_reverse"),  # above the curve's end 8 + 4
    ],
)
def test_bad_thruster_data_names_the_field(change, field):
    with pytest.raises(ValueError, match=field.replace(".", r"\.")):
        ThrusterSet(**{**GOOD, **change})


def test_bad_inputs_and_failures_name_the_parameter():
    ThrusterSet(**GOOD)  # the reference set is valid
    with pytest.raises(ValueError, match=r"ThrusterFailure\.factor"):
        ThrusterFailure(0, factor=1.0)
    with pytest.raises(ValueError, match=r"ThrusterFailure\.thruster"):
        ThrusterFailure(-1)
    with pytest.raises(ValueError, match=r"ThrusterFailure\.onset"):
        ThrusterFailure(0, onset=-1.0)
    with pytest.raises(ValueError, match="commands must be finite and lie in"):
        T.steady_thrust(ROV, np.full((1, 8), 1.5))
    with pytest.raises(ValueError, match=r"commands must have shape \(N, 8\)"):
        T.steady_thrust(ROV, np.zeros(8))
    with pytest.raises(ValueError, match="within each thruster's limits"):
        T.command_for_thrust(ROV, np.full((1, 8), 60.0))
    with pytest.raises(ValueError, match="saturation must be one of"):
        T.allocate(ROV, np.zeros((1, 6)), saturation="clip")
    with pytest.raises(ValueError, match="dt must be"):
        ROV.lag_factors(0.0)


def test_numba_twins_equal_the_numpy_functions():
    """Same arithmetic, so equal: curve, saturation, lag, health and inverse curve bit for bit; the
    wrench to 1e-12 N (numpy's matrix product sums in another order)."""
    table, N = ROV.packed(), 64
    u = RNG.uniform(-1, 1, (N, 8))
    u[:4] = [1.0, -1.0, 0.0, T.T200_DEADBAND, -T.T200_DEADBAND, 0.5, -0.5, 0.999]
    out, sat = np.empty((N, 8)), np.empty((N, 8), dtype=bool)
    T.steady_thrust_kernel(table, u, out, sat)
    np.testing.assert_array_equal(out, T.steady_thrust(ROV, u))
    np.testing.assert_array_equal(sat, T.saturated(ROV, u))
    cmd = np.empty((N, 8))
    T.command_for_thrust_kernel(table, out, cmd)
    np.testing.assert_array_equal(cmd, T.command_for_thrust(ROV, out))
    lagged, factors = np.zeros((N, 8)), ROV.lag_factors(0.01)
    T.advance_thrust_kernel(lagged, out, factors)
    np.testing.assert_array_equal(lagged, T.advance_thrust(np.zeros((N, 8)), out, factors))
    w = np.empty((N, 6))
    T.wrench_kernel(ROV.B, lagged, w)
    np.testing.assert_allclose(w, T.wrench(ROV, lagged), rtol=0, atol=1e-12)
    onset, factor = T.failure_table([ThrusterFailure(3, 0.25, 2.0)], 8)
    times = np.linspace(0, 4, N)
    h = np.empty((N, 8))
    T.health_kernel(times, np.tile(onset, (N, 1)), np.tile(factor, (N, 1)), h)
    np.testing.assert_array_equal(h, T.health(times, onset, factor))


@pytest.mark.slow
def test_numba_allocator_equals_the_numpy_allocator():
    """Both saturation modes, 64 random wrenches of which most saturate: thrusts to 1e-12 N (numba's and
    numpy's SVD round differently), saturation flags equal. Slow: about 30 s of compilation (the
    redistribution's pseudo-inverse) on a cold cache."""
    table, N = ROV.packed(), 64
    wrenches = RNG.normal(0, 80, (N, 6))
    for redistribute, mode in ((False, "scale"), (True, "redistribute")):
        thrust, flags = np.empty((N, 8)), np.empty((N, 8), dtype=bool)
        T.allocate_kernel(table, ROV.B, ROV.B_pinv, wrenches, redistribute, thrust, flags)
        ref = T.allocate(ROV, wrenches, mode)
        np.testing.assert_allclose(thrust, ref.thrust, rtol=0, atol=1e-12)
        np.testing.assert_array_equal(flags, ref.saturated)


def test_bluerov2_heavy_parameters():
    """The published set as stored: masses, inertia, centres, damping signs, and the net weight the
    source's fresh-water buoyancy leaves (0.98 N heavy)."""
    p = BLUEROV2_HEAVY
    np.testing.assert_allclose(np.diag(p.M), [13.5 + 6.36, 13.5 + 7.12, 13.5 + 18.68])
    np.testing.assert_allclose(np.diag(p.J), [0.26 + 0.189, 0.23 + 0.135, 0.37 + 0.222])
    assert p.weight - p.buoyancy == pytest.approx(0.9819, abs=1e-4)
    assert p.r_cb == (0.0, 0.0, -0.01)
    assert all(c < 0 for c in p.drag)
    assert len(BLUEROV2_HEAVY_LINEAR_DAMPING) == 6 and min(BLUEROV2_HEAVY_LINEAR_DAMPING) >= 0


def test_required_fraction():
    """The fraction of the limits a wrench needs: 1 at an axis' reach, 2 at a corner of the project's
    box (150 N surge and sway at once), the pseudo-inverse never below the linear program, and inf for
    a wrench outside the range of B (a set that cannot heave)."""
    reach = T.axis_capacity(ODIN_T)[:, 1]
    w = np.diag(reach)
    np.testing.assert_allclose(T.required_fraction(ODIN_T, w), 1.0, rtol=1e-9)
    np.testing.assert_allclose(T.allocator_required_fraction(ODIN_T, w), 1.0, rtol=1e-9)
    corner = np.array([[150.0, 150.0, 0, 0, 0, 0]])
    assert T.required_fraction(ODIN_T, corner)[0] == pytest.approx(2.0, rel=1e-9)
    wrenches = RNG.normal(0, 50, (20, 6))
    assert np.all(T.allocator_required_fraction(ROV, wrenches) >= T.required_fraction(ROV, wrenches) - 1e-9)
    flat = ThrusterSet(ODIN_T.positions[:4], ODIN_T.directions[:4], (50.0, 0.0), (50.0, 0.0))
    assert T.required_fraction(flat, np.array([[0, 0, 10.0, 0, 0, 0]]))[0] == np.inf
