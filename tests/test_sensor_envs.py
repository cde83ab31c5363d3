"""observation="estimated": the envs fly on the navigation filter's estimate (docs/sensors.md, "In the envs").

The observation's tracking errors come from the estimate, reward, termination and the info's errors
from the truth; the sensors' streams are per vehicle, so the single env, the native vector env and the
SB3 VecEnv give the same readings for a seed; observation="true" (the default) and the sensors
presets under it are the worlds without sensors, bit for bit.
"""

import gymnasium as gym
import numpy as np
import pytest

import auv_gym  # noqa: F401
from auv_gym.disturbances import PRESETS, Disturbances, ExternalDisturbance, SensorNoise, resolve, sensors_of
from auv_gym.envs.core import ESTIMATION_INFO_KEYS, TrackingCore, field_slices
from auv_gym.envs.sb3 import AUVSB3VecEnv
from auv_gym.sensors import DVL, Sensors
from baselines import GeometricController
from tests.test_disturbances import _episodes_sb3, _episodes_single, _episodes_vector, feedback

SHORT = dict(duration=0.5, max_episode_steps=10)


@pytest.mark.parametrize("preset", [None, "ocean-sensors"])
def test_single_vector_and_sb3_give_the_same_estimated_episodes(preset):
    """Every episode, across autoresets, bit for bit in the three front ends: observations (from the
    estimate, so from each vehicle's readings) and rewards. 3 envs, 3 episodes of 10 steps."""
    kw = dict(observation="estimated", disturbances=preset, **SHORT)
    n, seed, count = 3, 21, 3
    vector = _episodes_vector("AUVHeave-v0", seed, n, count, kw)
    sb3 = _episodes_sb3("AUVHeave-v0", seed, n, count, kw)
    for i in range(n):
        single = _episodes_single("AUVHeave-v0", seed + i, count, kw)
        for k in range(count):
            for other in (vector[i][k], sb3[i][k]):
                assert np.array_equal(single[k][0], other[0]), (i, k)
                assert np.array_equal(single[k][1].astype(np.float32), other[1].astype(np.float32)), (i, k)


def test_readings_and_estimates_do_not_depend_on_the_front_end():
    """The sensors' readings, the true state and the estimate of vehicle i of a vector env seeded s are
    those of a single env seeded s + i, at every step through an autoreset (bit for bit)."""
    kw = dict(observation="estimated", disturbances="ocean-sensors", **SHORT)
    n, seed = 3, 5
    venv = gym.make_vec("AUVHeave-v0", num_envs=n, **kw)
    singles = [gym.make("AUVHeave-v0", **kw) for _ in range(n)]
    obs_v, _ = venv.reset(seed=seed)
    obs_s = [env.reset(seed=seed + i)[0] for i, env in enumerate(singles)]
    vcore = venv.unwrapped.core
    for step in range(14):  # the autoreset after step 10
        obs_v = venv.step(feedback(obs_v))[0]
        for i, env in enumerate(singles):
            if step == 10:
                obs_s[i], _ = env.reset()
            else:
                obs_s[i], *_ = env.step(feedback(obs_s[i]))
            core = env.unwrapped.core
            assert np.array_equal(obs_v[i], obs_s[i]), (step, i)
            assert np.array_equal(vcore.suite.readings[i], core.suite.readings[0]), (step, i)
            assert np.array_equal(vcore.estimator.state[i], core.estimator.state[0]), (step, i)
            assert np.array_equal(vcore.sim.state_array[i], core.sim.state_array[0]), (step, i)


@pytest.mark.parametrize("world, without", [("sensors", None), ("ocean-sensors", "ocean")])
def test_the_sensors_presets_under_the_true_observation_are_their_worlds_without_sensors(world, without):
    """With observation="true" the sensors part is inert: "sensors" is the nominal world and
    "ocean-sensors" is "ocean", bit for bit (observations, rewards, infos), and "ocean" itself has no
    sensors (its published numbers stand)."""
    assert PRESETS["ocean"].sensors is None and sensors_of("ocean") is None
    assert sensors_of(world) == Sensors() and (resolve(world) is None) == (without is None)
    runs = []
    for d in (world, without):
        env = gym.make("AUVSurvey-v0", disturbances=d, duration=1.0, max_episode_steps=20)
        obs, info = env.reset(seed=8)
        out = [obs]
        for _ in range(20):
            obs, r, *_, info = env.step(feedback(obs))
            out += [obs, np.float32(r), info["position_error"]]
        assert "position_estimation_error" not in info
        runs.append(out)
    assert all(np.array_equal(a, b) for a, b in zip(*runs, strict=True))


def test_the_observation_reads_the_estimate_and_the_rest_the_truth():
    """The observation's position and velocity errors are those of the estimate (b_hat, nu_hat); the
    info's tracking errors, the reward and the termination those of the truth; the info's estimation
    errors are |b - b_hat|, the angle between R and R_hat, |nu - nu_hat|, |Omega - Omega_hat|, and its
    standard deviations sqrt(trace P_pp), sqrt(trace P_RR) those of the filter's covariance at the step's
    end (its chunks end with the control steps: reading the covariance propagates nothing more)."""
    kw = dict(observation="estimated", duration=2.0, max_episode_steps=40)
    env = gym.make("AUVSurvey-v0", **kw)
    true_env = gym.make("AUVSurvey-v0", duration=2.0, max_episode_steps=40)
    obs, info = env.reset(seed=3)
    true_env.reset(seed=3)
    core = env.unwrapped.core
    x = field_slices(core.fields)["x"]
    for _ in range(10):
        obs, reward, *_, info = env.step(np.zeros(6, np.float32))
        _, true_reward, *_, true_info = true_env.step(np.zeros(6, np.float32))
    ref = env.unwrapped.reference(info["t"])
    X, X_hat = core.sim.state_array[0], core.estimator.state[0]
    # the truth: a zero action from the same start gives the true-state env's trajectory and reward
    assert np.array_equal(X, true_env.unwrapped.core.sim.state_array[0])
    assert reward == true_reward and info["position_error"] == true_info["position_error"]
    # the observation: the estimate's position error, R_r^T (b_hat - b_r) (float32)
    np.testing.assert_allclose(obs[x], ref["R"].T @ (X_hat[0:3] - ref["b"]), rtol=0, atol=1e-6)
    assert np.linalg.norm(obs[x] - ref["R"].T @ (X[0:3] - ref["b"])) > 1e-3  # (the estimate is not the truth)
    R, R_hat = X[3:12].reshape(3, 3), X_hat[3:12].reshape(3, 3)
    angle = np.arccos(np.clip((np.trace(R_hat.T @ R) - 1) / 2, -1, 1))
    expected = [np.linalg.norm(X[0:3] - X_hat[0:3]), angle, np.linalg.norm(X[12:15] - X_hat[12:15]),
                np.linalg.norm(X[15:18] - X_hat[15:18])]  # fmt: skip
    P = core.estimator.covariance()[0]
    expected += [np.sqrt(np.trace(P[6:9, 6:9])), np.sqrt(np.trace(P[0:3, 0:3]))]
    assert ESTIMATION_INFO_KEYS[4:] == ("position_estimation_sd", "attitude_estimation_sd")
    np.testing.assert_allclose([info[k] for k in ESTIMATION_INFO_KEYS], expected, rtol=1e-9, atol=1e-9)
    assert 0.1 < info["position_estimation_sd"] < 3.0 and 1e-3 < info["attitude_estimation_sd"] < 0.2


def test_info_columns_and_sb3_infos_carry_the_estimation_errors():
    """The vector env's info columns (with their masks) and the SB3 VecEnv's terminal infos hold the
    estimation errors, equal to the core's array."""
    kw = dict(observation="estimated", **SHORT)
    venv = gym.make_vec("AUVHeave-v0", num_envs=2, **kw)
    _, infos = venv.reset(seed=1)
    _, *_, infos = venv.step(np.zeros((2, 6), np.float32))
    for k, key in enumerate(ESTIMATION_INFO_KEYS):
        assert np.array_equal(infos[key], venv.unwrapped.core.estimation_err[:, k]) and infos[f"_{key}"].all()
    sb3 = AUVSB3VecEnv("AUVHeave-v0", 2, **kw)
    sb3.seed(1)
    sb3.reset()
    for _ in range(10):
        *_, dones, step_infos = sb3.step(np.zeros((2, 6), np.float32))
    assert dones.all() and all(np.isfinite(step_infos[0][key]) for key in ESTIMATION_INFO_KEYS)


def test_the_residual_law_acts_on_the_estimate():
    """In residual mode the base law reads the estimate: geometric_actions() is the law at est.state."""
    from auv_gym.control import geometric_control
    from auv_gym.references import unpack

    core = TrackingCore("survey", observation="estimated", action_mode="residual", duration=1.0)
    core.reset_one(0)
    core.step(np.zeros((1, 6)))
    X = core.estimator.state
    state = {"b": X[:, 0:3], "R": X[:, 3:12].reshape(-1, 3, 3), "nu": X[:, 12:15], "Omega": X[:, 15:18]}
    force, torque = geometric_control(state, unpack(core._ref), core.mission.params, core.residual_gains, False)
    law = np.clip(np.concatenate([force, torque], axis=1) / core.action_scale, -1, 1)
    assert np.array_equal(core.geometric_actions(), law)
    assert core.observed_state is core.estimator.state


def test_the_sensors_come_from_the_disturbances_or_default():
    """The sensors part of the world configures them (a Sensors or a dict of its fields); without one
    every default; SensorNoise is not added to an estimated observation (the filter's error replaces it)."""
    assert TrackingCore("heave", observation="estimated").suite.config == Sensors()
    core = TrackingCore("heave", observation="estimated", disturbances=Disturbances(sensors={"fix": None}))
    assert core.suite.config.fix is None and core.dist is None
    custom = Sensors(dvl=DVL(rate=5.0))
    assert TrackingCore("heave", observation="estimated", disturbances={"sensors": custom}).suite.config == custom
    assert TrackingCore("heave", disturbances="ocean-sensors").suite is None  # observation="true": no filter
    still = ExternalDisturbance(amplitude=0.0, noise=0.0, force_bound=0.0)  # on, adding exactly 0 N
    runs = []
    for noise in (SensorNoise(), None):
        d = Disturbances(external=still, sensor_noise=noise, sensors=Sensors())
        core = TrackingCore("heave", observation="estimated", disturbances=d, duration=1.0)
        core.rngs[0] = np.random.default_rng(4)
        core.reset_one(0)
        for _ in range(5):
            core.step(np.zeros((1, 6)))
        runs.append(core.obs.copy())
    assert np.array_equal(*runs)


@pytest.mark.parametrize(
    "build, message",
    [
        (lambda: TrackingCore("heave", observation="estimate"), "observation"),
        (lambda: TrackingCore("heave", observation="estimated", action_mode="certified"), "certified"),
        (lambda: Disturbances(sensors=3), "part 'sensors' must be"),
        (lambda: TrackingCore("heave", observation="estimated", sim_dt=0.02, control_dt=0.04), "imu.rate"),
    ],
)
def test_bad_options_name_the_problem(build, message):
    """Each bad combination raises a ValueError naming it."""
    with pytest.raises(ValueError, match=message):
        build()


def test_the_geometric_law_on_the_estimate_still_tracks_heave():
    """The tuned law flying on the estimate over the whole heave mission (8 s, 2 seeds) ends with
    its true position error under 1.5 m (the fixes' noise is 1 m per axis: judgement, a bound the
    estimate's error dominates), never terminated, the estimate within 2 m of the truth."""
    env = gym.make("AUVHeave-v0", observation="estimated")
    policy = GeometricController.for_env(env)
    for seed in (0, 1):
        obs, info = env.reset(seed=seed)
        while True:
            obs, _, terminated, truncated, info = env.step(policy.predict(obs)[0])
            assert not terminated
            assert info["position_estimation_error"] < 2.0
            if truncated:
                break
        assert info["position_error"] < 1.5


def test_auvtrack_previews_from_the_estimate():
    """AUVTrack-v0 in estimated mode: the observation lies in its space and its preview fields are the
    reference ahead relative to the *estimated* pose, R_hat^T (b_r(t + h) - b_hat) (float32 rounding)."""
    env = gym.make("AUVTrack-v0", observation="estimated")
    obs, _ = env.reset(seed=2)
    for _ in range(20):
        obs, *_, info = env.step(np.zeros(6, np.float32))
    core = env.unwrapped.core
    assert env.observation_space.contains(obs)
    h = core.preview[0]
    X_hat = core.estimator.state[0]
    ahead = core.reference_rows(np.array([info["t"] + h]))[0]
    expected = X_hat[3:12].reshape(3, 3).T @ (ahead[0:3] - X_hat[0:3])
    np.testing.assert_allclose(obs[field_slices(core.fields)[f"b_r+{h:g}s"]], expected, rtol=0, atol=1e-5)


def test_thruster_mode_flies_on_the_estimate_too():
    """action_mode="thrusters" with observation="estimated": the thrusters' info and the estimation
    errors side by side (the vector env's columns with their masks), the observation from the estimate."""
    venv = gym.make_vec("AUVHeave-v0", num_envs=2, action_mode="thrusters", observation="estimated", **SHORT)
    venv.reset(seed=4)
    for _ in range(3):
        obs, *_, infos = venv.step(np.zeros(venv.action_space.shape, np.float32))
    core = venv.unwrapped.core
    for key in ("thrust", "saturated", *ESTIMATION_INFO_KEYS):
        assert key in infos and infos[f"_{key}"].all(), key
    x = field_slices(core.fields)["x"]
    ref = core.reference_rows(np.array([3 * core.control_dt]))[0]
    R_r = ref[3:12].reshape(3, 3)
    expected = (core.estimator.state[:, 0:3] - ref[0:3]) @ R_r  # R_r^T (b_hat - b_r), row by row
    np.testing.assert_allclose(obs[:, x], expected, rtol=0, atol=1e-5)
