"""SO(3) helpers: exp/log as inverse maps (property tests), robust branches near 0 and pi."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from auv_gym import so3

# Round-off budget: exp and log each cost a few ulps of |w| <= pi; 1e-12 leaves a wide margin
# while catching any branch error (which would be >= 1e-8 near the switches).
TOL = 1e-12

unit = st.tuples(*[st.floats(-1, 1, allow_nan=False)] * 3).map(np.array).filter(lambda v: np.linalg.norm(v) > 1e-3)
near_zero = st.floats(0.0, 1e-9)
near_pi = st.floats(np.pi - 1e-9, np.pi - 1e-15)
anywhere = st.floats(0.0, np.pi - 1e-9)


def rotvec(axis, angle):
    return axis / np.linalg.norm(axis) * angle


@settings(max_examples=300, deadline=None)
@given(unit, st.one_of(near_zero, near_pi, anywhere, st.floats(0.99e-4, 1.01e-4)))
def test_log_exp_roundtrip(axis, angle):
    w = rotvec(axis, angle)
    assert np.allclose(so3.log(so3.exp(w)), w, rtol=0, atol=TOL)


@settings(max_examples=300, deadline=None)
@given(unit, st.one_of(near_zero, near_pi, anywhere, st.just(np.pi)))
def test_exp_log_roundtrip(axis, angle):
    R = so3.exp(rotvec(axis, angle))
    assert np.allclose(so3.exp(so3.log(R)), R, rtol=0, atol=TOL)


@settings(max_examples=200, deadline=None)
@given(unit, anywhere)
def test_exp_is_a_rotation(axis, angle):
    R = so3.exp(rotvec(axis, angle))
    assert so3.orthogonality_error(R) < 1e-14
    assert abs(np.linalg.det(R) - 1) < 1e-14


def test_exp_matches_series_definition():
    """exp(hat w) against the matrix exponential series (scipy.linalg.expm)."""
    from scipy.linalg import expm

    rng = np.random.default_rng(0)
    for w in rng.normal(size=(20, 3)) * 2:
        assert np.allclose(so3.exp(w), expm(so3.hat(w)), atol=1e-13)


def test_log_at_exactly_pi_gives_a_valid_axis():
    for R in (np.diag([-1.0, 1, -1]), np.diag([1.0, -1, -1]), np.diag([-1.0, -1, 1])):
        w = so3.log(R)
        assert abs(np.linalg.norm(w) - np.pi) < 1e-15
        assert np.allclose(so3.exp(w), R, atol=1e-15)


def test_hat_vee_and_batching():
    w = np.arange(12.0).reshape(2, 2, 3)
    assert np.allclose(so3.vee(so3.hat(w)), w)
    z = np.array([0.3, -1.0, 2.0])
    assert np.allclose(so3.hat(w[0, 1]) @ z, np.cross(w[0, 1], z))
    assert so3.exp(w).shape == (2, 2, 3, 3)
    assert so3.log(so3.exp(w * 0.01)).shape == (2, 2, 3)


def test_project_gives_nearest_rotation():
    rng = np.random.default_rng(1)
    R = so3.exp(rng.normal(size=(5, 3)))
    noisy = R + 1e-4 * rng.normal(size=R.shape)
    P = so3.project(noisy)
    assert np.all(so3.orthogonality_error(P) < 1e-14)
    assert np.all(np.linalg.det(P) > 0)
    assert np.all(np.linalg.norm(P - R, axis=(1, 2)) < 1e-3)
    reflected = -np.eye(3)
    assert np.linalg.det(so3.project(reflected)) > 0


def test_euler_roundtrip():
    angles = np.array([[0.3, -0.5, 1.2], [-2.0, 1.0, 0.1]])
    assert np.allclose(so3.euler_123(so3.from_euler_123(angles)), angles)
    # R = Rz(psi) Ry(theta) Rx(phi)
    phi, theta, psi = angles[0]
    Rx = so3.exp([phi, 0, 0])
    Ry = so3.exp([0, theta, 0])
    Rz = so3.exp([0, 0, psi])
    assert np.allclose(so3.from_euler_123(angles[0]), Rz @ Ry @ Rx)


@pytest.mark.parametrize("bad", [np.zeros(2), np.zeros((3, 2))])
def test_shape_errors(bad):
    with pytest.raises(ValueError, match="shape"):
        so3.exp(bad) if bad.ndim == 1 else so3.log(bad)
