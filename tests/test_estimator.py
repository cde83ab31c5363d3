"""The invariant EKF (auv_gym.estimator) on simulated data: consistency (NEES over 100 runs),
convergence from a wrong heading, a 30 s DVL dropout, the chi-square gate, latency, batch-position
independence, bad input.

The truth is the Simulator itself (ODIN's full model, rkcg4 at 0.01 s) under smooth open-loop
inputs: the motion the envs produce, and the state the env will hand the sensors, so the test
covers the whole chain. Each vehicle gets its own sinusoidal force and torque (amplitudes up to
40 N and 5 N m, periods 8-30 s), enough to turn it and move it at up to about 0.5 m/s."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.stats import chi2

from auv_gym.estimator import COUNTERS, ERROR_SIZE, Estimator
from auv_gym.sensors import DVL, SEED_WORDS, AcousticFix, InitialUncertainty, Sensors, SensorSuite
from auv_gym.simulator import Simulator

DT = 0.01


def simulate(config, n, duration, seed=0, every=1.0, heading_errors=None, gate_probability=0.999):
    """Run n vehicles for ``duration`` s; every ``every`` s record the error, its standard deviations
    and the NEES. ``heading_errors`` (n,) replaces the drawn initial heading errors (rad)."""
    rng = np.random.default_rng(seed)
    sim = Simulator(dt=DT, num_envs=n)
    sim.reset()
    suite, est = SensorSuite(config, n, DT), Estimator(config, n, gate_probability=gate_probability)
    suite.reset_vehicles(np.arange(n), rng.bit_generator.random_raw((n, SEED_WORDS)))
    errors = suite.initial_errors(np.arange(n))
    if heading_errors is not None:
        errors[:, 2] = heading_errors
    est.reset(np.arange(n), sim.state_array, errors)
    amp, tamp = rng.uniform(10, 40, (n, 3)), rng.uniform(1, 5, (n, 3))
    omega, phase = 2 * np.pi / rng.uniform(8, 30, (n, 6)), rng.uniform(0, 2 * np.pi, (n, 6))
    out = {"t": [], "err": [], "sd": [], "nees": []}
    suite.sample(0.0, sim.state_array)
    est.update(suite)
    stride = int(round(every / DT))
    for k in range(1, int(round(duration / DT)) + 1):
        t = (k - 1) * DT
        sim.step(amp * np.sin(omega[:, :3] * t + phase[:, :3]), tamp * np.sin(omega[:, 3:] * t + phase[:, 3:]))
        suite.sample(k * DT, sim.state_array)
        est.update(suite)
        if k % stride == 0:
            P = est.covariance()
            out["t"].append(k * DT)
            out["err"].append(est.errors(sim.state_array, suite.biases))
            out["sd"].append(np.sqrt(np.diagonal(P, axis1=1, axis2=2)))
            out["nees"].append(est.nees(sim.state_array, suite.biases))
    result = {key: np.array(v) for key, v in out.items()}
    result["est"], result["suite"], result["sim"] = est, suite, sim
    return result


def test_nees_within_its_95_percent_band_over_100_runs():
    """100 runs x 60 s with every default sensor: at each second the NEES averaged over the runs
    times 100 is chi-square(1500) for a consistent filter, inside [13.93, 16.09] with probability
    0.95. Consecutive seconds are correlated (the errors' time constants are seconds to minutes), so
    a run of them can leave the band together: the share of seconds inside is checked at >= 0.75
    rather than 0.95 (measured: 0.80, time-mean 15.49, range 14.6-16.6), and the time-mean must lie
    inside the band. Also no run diverges: a run's NEES exceeds the chi-square(15) 0.9999 quantile
    in under 1 % of its seconds."""
    res = simulate(Sensors(), 100, 60.0, seed=1)
    anees = res["nees"].mean(axis=1)
    low, high = chi2.ppf([0.025, 0.975], 100 * ERROR_SIZE) / 100
    inside = np.mean((anees >= low) & (anees <= high))
    assert inside >= 0.75, (inside, anees.round(2))
    assert low <= anees.mean() <= high, anees.mean()
    assert np.mean(res["nees"] > chi2.ppf(0.9999, ERROR_SIZE)) < 0.01


def test_converges_from_a_wrong_initial_heading():
    """No magnetometer (heading observable only through the DVL and the fixes as the vehicle moves),
    prior heading sd 60 deg, actual initial heading errors of +-90 deg and +-45 deg (the worst 1.5
    sigma): after 120 s every heading error is within 3 sigma and below 8 deg (their mean below 4
    deg), and every heading sigma below 8 deg. How far each falls depends on how far its vehicle
    travels against 1 m fixes (a vehicle that wanders 5 m keeps about 5 deg; one that covers 30 m
    reaches 1 deg), so the bounds are the slowest of eight vehicles, measured: 5.5 deg and 5.6 deg
    sigma. An EKF linearised at a 90 deg error is the case where the invariant error's
    trajectory-independent A pays (docs/sensors.md)."""
    config = Sensors(magnetometer=None, initial=InitialUncertainty(heading=np.radians(60)))
    start = np.radians([90, -90, 45, -45, 90, -90, 45, -45])
    res = simulate(config, 8, 120.0, seed=3, every=10.0, heading_errors=start)
    heading, sd = np.abs(res["err"][:, :, 2]), res["sd"][:, :, 2]
    assert heading[0].max() > np.radians(20)  # some still wrong after 10 s: the test is not trivial
    assert np.all(heading[-1] < 3 * sd[-1]), (np.degrees(heading[-1]), np.degrees(sd[-1]))
    assert np.all(heading[-1] < np.radians(8)) and heading[-1].mean() < np.radians(4), np.degrees(heading[-1])
    assert np.all(sd[-1] < np.radians(8)), np.degrees(sd[-1])


def test_thirty_second_dvl_dropout():
    """DVL lost from 20 s to 50 s (fixes, depth and magnetometer stay): the velocity and position
    sigmas grow through it (velocity sigma at 50 s over twice its value at 20 s), nothing becomes NaN,
    every error stays within 4 sigma, and after the DVL returns the velocity sigma falls back below
    1.5 times its pre-dropout value within 10 s."""
    config = Sensors(dvl=DVL(outages=((20.0, 50.0),)))
    res = simulate(config, 10, 60.0, seed=4, every=1.0)
    t, sd, err = res["t"], res["sd"], res["err"]
    assert np.isfinite(sd).all() and np.isfinite(err).all() and np.isfinite(res["est"].state).all()
    before, end, after = np.argmin(np.abs(t - 20)), np.argmin(np.abs(t - 50)), np.argmin(np.abs(t - 60))
    velocity_sd = sd[:, :, 3:6].max(axis=2)
    assert np.all(velocity_sd[end] > 2 * velocity_sd[before]), (velocity_sd[before], velocity_sd[end])
    assert np.all(np.diff(velocity_sd[before : end + 1], axis=0).mean(axis=0) > 0)
    assert np.all(sd[end, :, 6:8] > sd[before, :, 6:8])  # horizontal: the depth sensor holds the vertical
    assert np.all(velocity_sd[after] < 1.5 * velocity_sd[before])
    assert np.mean(np.abs(err) <= 4 * sd) > 0.999


def test_gate_rejects_outlier_fixes():
    """With a fix in three an outlier (10 m against 1 m), the gate rejects about as many fixes as
    there are outliers (an outlier passes a 0.999 gate with probability about 0.02, an inlier fails
    it with 0.001), and the position error stays within 3 sigma; without the gate, the same run's
    position errors are several times larger."""
    config = Sensors(fix=AcousticFix(outlier_probability=0.3))
    gated = simulate(config, 10, 30.0, seed=5, every=30.0)
    counts = gated["est"].counts
    rejected = counts[:, COUNTERS.index("fix_rejected")].sum() / counts[:, 3:5].sum()
    assert abs(rejected - 0.3) < 0.1, rejected
    assert np.all(np.abs(gated["err"][-1, :, 6:9]) < 3 * gated["sd"][-1, :, 6:9] + 1e-9)
    ungated = simulate(config, 10, 30.0, seed=5, every=30.0, gate_probability=1.0)
    assert np.abs(ungated["err"][-1, :, 6:9]).mean() > 3 * np.abs(gated["err"][-1, :, 6:9]).mean()


def test_latency_is_compensated():
    """Centimetre fixes arriving 0.5 s late, on vehicles moving at up to about 0.5 m/s: comparing a
    fix with the position at its arrival would be off by up to 0.25 m; compared with the position at
    its ping, the horizontal error stays at the centimetre level (below 5 cm)."""
    config = Sensors(fix=AcousticFix(noise=0.01, latency=0.5, outlier_probability=0.0))
    res = simulate(config, 6, 30.0, seed=6, every=1.0)
    assert np.abs(res["err"][10:, :, 6:8]).max() < 0.05, np.abs(res["err"][10:, :, 6:8]).max()


def test_estimate_independent_of_batch_position():
    """A vehicle's estimate depends on its own seed and truth only: vehicle 2 of 4 and the same vehicle
    alone give identical states and covariances, bit for bit."""
    words = np.random.default_rng(9).bit_generator.random_raw((4, SEED_WORDS))
    config = Sensors()
    sims = [Simulator(dt=DT, num_envs=m) for m in (4, 1)]
    suites = [SensorSuite(config, 4, DT), SensorSuite(config, 1, DT)]
    ests = [Estimator(config, 4), Estimator(config, 1)]
    suites[0].reset_vehicles(np.arange(4), words)
    suites[1].reset_vehicles([0], words[2:3])
    for sim, suite, est in zip(sims, suites, ests, strict=True):
        sim.reset(nu=np.full((sim.num_envs, 3), 0.2))
        est.reset(np.arange(sim.num_envs), sim.state_array, suite.initial_errors(np.arange(sim.num_envs)))
    for k in range(300):
        for sim, suite, est in zip(sims, suites, ests, strict=True):
            if k:
                sim.step(np.full((sim.num_envs, 3), 10.0), np.full((sim.num_envs, 3), 1.0))
            suite.sample(k * DT, sim.state_array)
            est.update(suite)
    assert np.array_equal(ests[0].state[2], ests[1].state[0])
    assert np.array_equal(ests[0].covariance()[2], ests[1].covariance()[0])


def test_bad_input():
    with pytest.raises(ValueError, match="with an IMU"):
        Estimator(Sensors(imu=None), 2)
    with pytest.raises(ValueError, match="gate_probability"):
        Estimator(Sensors(), 2, gate_probability=0.0)
    est, suite = Estimator(Sensors(), 2), SensorSuite(Sensors(), 3, DT)
    with pytest.raises(ValueError, match="3 vehicles"):
        est.update(suite)
    with pytest.raises(ValueError, match="errors"):
        est.reset([0, 1], np.zeros((2, 18)), np.zeros((2, 8)))
    suite2, states = SensorSuite(Sensors(), 2, DT), np.zeros((3, 2, 18))
    with pytest.raises(ValueError, match="read-only"):
        est.sense_and_update(suite2, states, np.zeros((3, 2)))
    states.flags.writeable = False
    with pytest.raises(ValueError, match="C-contiguous float64 array of shape"):
        est.sense_and_update(suite2, states, np.zeros((2, 3)))
    with pytest.raises(ValueError, match="finite"):
        est.sense_and_update(suite2, states, np.full((3, 2), np.nan))


def test_reset_applies_the_drawn_errors_exactly():
    """Estimator.reset puts X_hat = exp(-eps) X and Estimator.errors reads eps = log(X X_hat^-1) back:
    the round trip returns the drawn errors (large ones too: rotations up to 3 rad, inside the
    principal branch |eps_R| < pi of the logarithm) to round-off, 1e-12, and the bias errors are the
    true biases (the estimates start at zero)."""
    rng = np.random.default_rng(11)
    n = 50
    sim = Simulator(dt=DT, num_envs=n)
    sim.reset(b=rng.normal(0, 10, (n, 3)), nu=rng.uniform(-0.5, 0.5, (n, 3)))
    errors = rng.normal(0, 1, (n, 9)) * np.r_[0.3, 0.3, 2.0, [0.1] * 3, [2.0] * 3]
    angle = np.linalg.norm(errors[:, :3], axis=1)
    errors[:, :3] *= np.minimum(1.0, 3.0 / angle)[:, None]
    biases = rng.normal(0, 1e-3, (n, 6))
    est = Estimator(Sensors(), n)
    est.reset(np.arange(n), sim.state_array, errors)
    back = est.errors(sim.state_array, biases)
    assert np.abs(back[:, :9] - errors).max() < 1e-12
    assert np.array_equal(back[:, 9:], biases)


def test_filter_matches_its_reference_trace():
    """The filter equals the one the PPO agents were trained on (tests/data/estimator_reference.npz,
    written by scripts/estimator_reference_trace.py from the filter as committed before its
    lane-blocked rewrite): a 60 s run of the estimated vector env at N = 64 under random actions
    (autoresets included) and a 60 s run of 16 vehicles through the API with delayed outliers and a
    DVL outage. The sensors' readings and the counters (every gate decision) must match exactly. The
    estimates and covariances may differ by round-off only where the arithmetic was reordered:
    within 1e-9 relative (a covariance entry relative to its vehicle's largest variance, an estimate's
    entry to max(|entry|, 1)). A changed equation moves them by far more: a Kalman step's effect is
    of the order of the estimate's uncertainty, 1e-3 to 1 relative."""
    import importlib.util
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    spec = importlib.util.spec_from_file_location(
        "estimator_reference_trace", root / "scripts/estimator_reference_trace.py"
    )
    trace = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(trace)
    ref = np.load(root / "tests/data/estimator_reference.npz")
    got = {**trace.env_trace(), **trace.api_trace()}
    assert set(got) == set(ref.files)
    for key in ref.files:
        a, b = got[key], ref[key]
        assert a.shape == b.shape, key
        if key.endswith(("counts", "readings", "true_biases")):
            assert np.array_equal(a, b), key
        elif "cov" in key:
            scale = np.abs(b).max(axis=-1, keepdims=True)
            assert np.all(np.abs(a - b) <= 1e-9 * scale), (key, np.abs(a - b).max())
        else:
            assert np.all(np.abs(a - b) <= 1e-9 * np.maximum(np.abs(b), 1.0)), (key, np.abs(a - b).max())
