"""References, missions and the geometric controller: the thesis' claims checked on this package."""

import numpy as np
import pytest

from auv_gym import ODIN, so3
from auv_gym.missions import MISSIONS, InitialErrors, Mission, state_from_errors, tracking_errors
from auv_gym.references import EulerLinearAttitude, Rotation, SegmentPath, Translation
from baselines import GeometricGains, feedback_law, open_loop_law, run_mission

ZERO_ERRORS = InitialErrors()


@pytest.mark.parametrize("name", ["heave", "surge", "survey", "attitude"])
def test_lyapunov_never_increases_under_the_digital_controller(name):
    """V' = -v^T L_nu v - omega^T L_Omega omega <= 0 for the continuous law; under a 100 Hz zero-order
    hold V may rise only by sampling and integration error. Measured max per-step rise: <= 0 for the
    SE(3) missions and 1.3e-10 for the attitude mission, against the issue's 1e-9 budget."""
    mission = MISSIONS[name]
    rollout = run_mission(mission, feedback_law(mission))
    V = rollout.lyapunov()[:, 0]
    assert np.diff(V).max() <= 1e-9
    assert V[-1] < 0.05 * V[0]  # and it does decrease: the errors converge


@pytest.mark.parametrize("name", ["heave", "surge", "survey", "attitude"])
def test_reference_rates_match_finite_differences(name):
    """Central differences at h = 1e-4 have error O(h^2 * third derivative) ~ 1e-8 here; the 1e-6
    tolerance is far above that and far below any wrong formula (errors of order the rates, 1e-2)."""
    ref = MISSIONS[name].reference
    t = np.linspace(0.3, ref.duration - 0.3, 97)
    h = 1e-4
    r0, rp, rm = ref(t), ref(t + h), ref(t - h)
    db = (rp["b"] - rm["b"]) / (2 * h)
    assert np.allclose(np.einsum("nji,nj->ni", r0["R"], db), r0["nu"], atol=1e-6)  # nu = R^T b'
    Omega_fd = so3.vee(np.swapaxes(r0["R"], 1, 2) @ (rp["R"] - rm["R"]) / (2 * h))  # R^T R' = hat(Omega)
    assert np.allclose(Omega_fd, r0["Omega"], atol=1e-6)
    assert np.allclose((rp["nu"] - rm["nu"]) / (2 * h), r0["dnu"], atol=1e-6)
    assert np.allclose((rp["Omega"] - rm["Omega"]) / (2 * h), r0["dOmega"], atol=1e-6)
    assert np.all(so3.orthogonality_error(r0["R"]) < 1e-14)


def test_segment_joints_are_continuous_and_at_rest():
    path = MISSIONS["survey"].reference
    for t_joint in (0.0, 5.0, 35.0, 47.0):
        a, b = path(t_joint - 1e-9), path(t_joint + 1e-9)
        for key in ("b", "R"):
            assert np.allclose(a[key], b[key], atol=1e-8)
        for key in ("nu", "Omega"):
            assert np.allclose(a[key], 0, atol=1e-8) and np.allclose(b[key], 0, atol=1e-8)
        for key in ("dnu", "dOmega"):  # the quintic also starts and ends at zero acceleration
            assert np.allclose(a[key], 0, atol=1e-6) and np.allclose(b[key], 0, atol=1e-6)
    assert np.allclose(path(100.0)["b"], [5, 2, 0]) and np.allclose(path(-1.0)["b"], 0)


def test_survey_holds_pitch_and_depth():
    ref = MISSIONS["survey"].reference(np.linspace(5, 47, 200))
    euler = so3.euler_123(ref["R"])
    assert np.allclose(euler[:, 1], np.radians(-20), atol=1e-12)
    assert np.allclose(euler[:, [0, 2]], 0, atol=1e-12)
    assert np.allclose(ref["b"][:, 2], 0, atol=1e-12)  # constant depth


def test_mission_table():
    assert [MISSIONS[m].duration for m in ("attitude", "heave", "surge", "survey")] == [600, 8, 30, 47]
    assert MISSIONS["survey"].params.buoyancy == pytest.approx(ODIN.weight + 0.82)
    assert np.allclose(MISSIONS["heave"].reference(8.0)["b"], [0, 0, 2.5])
    assert np.allclose(MISSIONS["surge"].reference(30.0)["b"], [5, 0, 0])
    Q0 = MISSIONS["heave"].thesis_errors.Q
    assert so3.orthogonality_error(Q0) < 1e-14
    assert np.abs(Q0 - [[0.9567, -0.2863, 0.0524], [0.1063, 0.5115, 0.8527], [-0.2709, -0.8102, 0.5198]]).max() < 1e-3


def test_errors_roundtrip():
    ref = MISSIONS["survey"].reference(np.array([3.0, 20.0]))
    rng = np.random.default_rng(0)
    x, v, w = rng.normal(size=(3, 2, 3))
    Q = so3.exp(rng.normal(size=(2, 3)))
    err = tracking_errors(state_from_errors(ref, x, Q, v, w), ref)
    for key, value in (("x", x), ("Q", Q), ("v", v), ("omega", w)):
        assert np.allclose(err[key], value, atol=1e-13)


@pytest.mark.parametrize("name", ["heave", "surge", "survey", "attitude"])
def test_open_loop_tracks_its_own_reference(name):
    """Zero initial error, the open-loop control applied as a continuous-time input: the vehicle
    follows the reference up to the integrator's error (rkcg4, order 4, well below 1e-6). The same
    control under a 100 Hz zero-order hold lags by O(dt): printed, and checked to be far larger."""
    mission = MISSIONS[name]
    law = open_loop_law(mission)
    duration = min(mission.duration, 60.0)  # the attitude mission: the first 60 s suffice here
    exact = run_mission(mission, law, errors=ZERO_ERRORS, continuous=True, duration=duration).errors()
    held = run_mission(mission, law, errors=ZERO_ERRORS, duration=duration).errors()
    worst_exact = exact["position"].max(), exact["attitude"].max()
    worst_held = held["position"].max(), held["attitude"].max()
    print(
        f"{name}: continuous {worst_exact[0]:.1e} m / {worst_exact[1]:.1e} rad; "
        f"zero-order hold {worst_held[0]:.1e} m / {worst_held[1]:.1e} rad"
    )
    assert worst_exact[0] < 1e-6 and worst_exact[1] < 1e-6
    assert max(worst_held) > 10 * max(worst_exact)


def test_feedback_matches_thesis_peaks():
    """docs/model.md: the geometric law peaks at about 73 N (Mission 1) and 54 Nm (attitude, t = 0)."""
    heave = run_mission("heave", feedback_law(MISSIONS["heave"]))
    assert np.abs(heave.force).max() == pytest.approx(73, abs=1.5)
    att = run_mission("attitude", feedback_law(MISSIONS["attitude"]), duration=1.0)
    assert np.abs(att.torque[0]).max() == pytest.approx(54, abs=1.5)


def test_critical_points_are_equilibria_and_unstable():
    """Q in {diag(-1,1,-1), diag(1,-1,-1), diag(-1,-1,1)} with zero velocity errors is an equilibrium of
    the closed loop on a constant reference (S(Q) = 0); a 1e-6 perturbation leaves it for Q = I."""
    hold = Mission("hold", SegmentPath([Translation((0, 0, 0.0), 1.0)]), duration=60.0, gains="heave")
    law = feedback_law(hold)
    for diag in ((-1, 1, -1), (1, -1, -1), (-1, -1, 1)):
        Q = np.diag(np.array(diag, dtype=float))
        stay = run_mission(hold, law, errors=InitialErrors(Q=Q), duration=5.0).errors()["attitude"]
        assert np.allclose(stay, np.pi, atol=1e-12)
        Qp = Q @ so3.exp([1e-6, 1e-6, 1e-6])
        leave = run_mission(hold, law, errors=InitialErrors(Q=Qp)).errors()["attitude"]
        assert leave[-1, 0] < 1e-3


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"L_Omega": (1, 1, 1), "K": (1, 1, 2)}, "0 < k1 < k2 < k3"),
        ({"L_Omega": (1, 1, 1), "K": (3, 2, 1)}, "0 < k1 < k2 < k3"),
        ({"L_Omega": (1, 1, 1), "K": (0, 1, 2)}, "0 < k1 < k2 < k3"),
        ({"L_Omega": (1, -1, 1), "K": (1, 2, 3)}, "L_Omega must be positive definite"),
        ({"L_Omega": (1, 1, 1), "K": (1, 2, 3), "N": (0, 1, 1)}, "N must be positive definite"),
        ({"L_Omega": (1, 1, 1), "K": (1, 2, 3), "L_nu": [[1, 2, 0], [0, 1, 0], [0, 0, 1]]}, "L_nu must be symmetric"),
        ({"L_Omega": (1, 1, 1), "K": (1, 2, 3), "phi_slope": 0}, "phi_slope"),
        ({"L_Omega": (1, 1, 1), "K": (1, 2)}, "K must be 3 numbers"),
    ],
)
def test_invalid_gains(kwargs, message):
    with pytest.raises(ValueError, match=message):
        GeometricGains(**kwargs)


@pytest.mark.parametrize(
    "build, message",
    [
        (lambda: Translation((1, 0), 1.0), "displacement"),
        (lambda: Translation((1, 0, 0), 0.0), "duration"),
        (lambda: Translation((1, 0, 0), 1.0, frame="world"), "frame"),
        (lambda: Rotation(3, 1.0, 1.0), "axis must be 0, 1 or 2"),
        (lambda: Rotation((0, 0, 0), 1.0, 1.0), "axis must be non-zero"),
        (lambda: Rotation(1, np.nan, 1.0), "angle"),
        (lambda: SegmentPath([]), "at least one"),
        (lambda: SegmentPath(["up"]), r"segments\[0\]"),
        (lambda: EulerLinearAttitude(duration=-1), "duration"),
        (lambda: GeometricGains.thesis("loop"), "no thesis gains"),
    ],
)
def test_malformed_references(build, message):
    with pytest.raises(ValueError, match=message):
        build()


def test_user_defined_mission_from_segments():
    dive_turn = Mission(
        "dive_turn", SegmentPath([Translation((0, 0, 1), 6.0), Rotation(2, np.pi / 2, 8.0)]), gains="heave"
    )
    err = run_mission(dive_turn, feedback_law(dive_turn)).errors()
    assert dive_turn.duration == 14.0
    assert err["position"][-1, 0] < 0.05 and err["attitude"][-1, 0] < 0.01
