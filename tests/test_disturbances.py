"""Disturbances, model mismatch, sensor noise and actuator dynamics."""

import gymnasium as gym
import numpy as np
import pytest

import auv_gym  # noqa: F401
from auv_gym import ODIN, Simulator
from auv_gym.disturbances import PRESETS, Current, Disturbances, ExternalDisturbance, ModelMismatch, resolve
from baselines import GeometricController


def run(env, seed, steps=None, options=None):
    policy = GeometricController.for_env(env)
    obs, info = env.reset(seed=seed, options=options)
    out, infos = [obs], [info]
    for _ in range(steps or 10**9):
        obs, reward, terminated, truncated, info = env.step(policy.predict(obs)[0])
        out.append(obs)
        infos.append(info)
        if terminated or truncated:
            break
    return np.array(out), infos


def test_nominal_is_bit_identical_to_no_disturbances():
    a, ia = run(gym.make("AUVSurvey-v0"), 3)
    b, ib = run(gym.make("AUVSurvey-v0", disturbances="nominal"), 3)
    assert np.array_equal(a, b)
    assert all(np.array_equal(x["control"], y["control"]) for x, y in zip(ia, ib, strict=True))


def test_same_seed_same_disturbed_episode_and_seeds_differ():
    env = gym.make("AUVHeave-v0", disturbances="ocean")
    a, b, c = run(env, 5)[0], run(env, 5)[0], run(env, 6)[0]
    assert np.array_equal(a, b) and not np.allclose(a, c)


def test_current_drags_the_resting_vehicle_along():
    """No control, neutral buoyancy, a constant current: drag acts on the velocity relative to the
    water, so the ground velocity tends to the current. From rest (R = I, Omega = 0, isotropic M: the
    axes decouple) each axis' gap g = c - nu obeys M g' = -|D| g |g|, so g(t) = c / (1 + |D| c t / M)
    exactly; rkcg4 at dt = 0.05 matches it to 1e-9 m/s, and the gap shrinks like 1/t."""
    current = np.array([0.3, -0.2, 0.1])
    body = ODIN.replace(buoyancy=ODIN.weight, r_cb=(0, 0, 0))
    sim = Simulator(body, dt=0.05)
    sim.current = current
    for t in (10.0, 120.0):
        sim.step(np.zeros(3), np.zeros(3), n_steps=int(round((t - sim.t) / 0.05)))
        D, M = np.abs(body.D_nu), body.M[0, 0]
        gap = current / (1 + D * np.abs(current) * t / M)
        assert np.allclose(current - sim.R[0] @ sim.nu[0], gap, atol=1e-9)
    assert np.all(np.abs(gap) < 0.15 * np.abs(current))


def test_env_current_moves_the_uncontrolled_vehicle_horizontally():
    """Through the env (ODIN 1.3 N buoyant, so the vertical differs), zero thrust, a constant drawn
    current: the horizontal gap follows the same exact law as above (axes decoupled, R = I)."""
    config = Disturbances(current=Current(mean_speed=0.25, vertical=0.0, sigma=0.0, bound=0.3))
    env = gym.make("AUVHeave-v0", disturbances=config, duration=15.0)
    _, info = env.reset(seed=1, options={"initial_error": {}})
    c = np.array(info["disturbance"]["current_mean"])[:2]
    for _ in range(300):
        env.step(np.zeros(6, np.float32))
    state = env.unwrapped.state
    gap = c / (1 + np.abs(ODIN.D_nu[:2]) * np.abs(c) * 15.0 / ODIN.M[0, 0])
    assert np.allclose(c - (state["R"] @ state["nu"])[:2], gap, atol=1e-6)
    assert np.linalg.norm(gap) < 0.25 * np.linalg.norm(c)


def test_external_disturbance_and_current_stay_within_bounds():
    config = Disturbances(current=Current(mean_speed=0.3, sigma=0.2, bound=0.35), external=ExternalDisturbance())
    venv = gym.make_vec("AUVHeave-v0", num_envs=16, disturbances=config)
    venv.reset(seed=0)
    dist = venv.unwrapped.core.dist if hasattr(venv.unwrapped, "core") else venv.core.dist
    e = config.external
    for _ in range(200):
        venv.step(np.zeros((16, 6), np.float32))
        assert np.all(np.linalg.norm(dist.current, axis=1) <= config.current.bound + 1e-12)
        assert np.all(np.abs(dist.force) <= e.force_bound) and np.all(np.abs(dist.torque) <= e.torque_bound)
    assert np.abs(dist.force).max() > 1.0  # and they are not trivially zero


def test_mismatch_parameters_within_ranges_and_reported():
    m = ModelMismatch()
    env = gym.make("AUVHeave-v0", disturbances=Disturbances(mismatch=m))
    for seed in range(20):
        _, info = env.reset(seed=seed)
        p = info["disturbance"]["params"]
        assert abs(p["mass"] / ODIN.mass - 1) <= m.mass
        assert abs(p["buoyancy"] / ODIN.buoyancy - 1) <= m.buoyancy
        assert np.all(np.abs(np.array(p["inertia"]) / np.array(ODIN.inertia) - 1) <= m.inertia)
        assert np.all(np.abs(np.array(p["drag"]) / np.array(ODIN.drag) - 1) <= m.drag)
        assert np.all(np.abs(np.array(p["r_cb"]) - np.array(ODIN.r_cb)) <= m.r_cb_offset)
        assert p["weight"] / p["mass"] == pytest.approx(ODIN.weight / ODIN.mass)
        simulated = env.unwrapped.core.sim.params_array()[0]
        assert simulated[0] == pytest.approx(p["mass"] + p["added_mass"][0])  # the simulated M[0, 0]
        assert np.all(np.abs(np.array(p["added_mass"]) / 70.0 - 1) <= m.added_mass)


def test_sensor_noise_perturbs_observations_not_the_truth():
    clean = gym.make("AUVHeave-v0")
    noisy = gym.make("AUVHeave-v0", disturbances=Disturbances(sensor_noise=PRESETS["ocean"].sensor_noise))
    o1, i1 = clean.reset(seed=2)
    o2, i2 = noisy.reset(seed=2)
    assert i1["position_error"] == i2["position_error"]  # same initial state (noise drawn afterwards)
    assert not np.allclose(o1, o2)
    Q = o2[3:12].reshape(3, 3).astype(float)
    assert np.allclose(Q.T @ Q, np.eye(3), atol=1e-6)  # noisy Q is still a rotation


def test_actuator_lag_and_saturation():
    from auv_gym.disturbances import Actuators

    config = Disturbances(actuators=Actuators(tau=0.2, limits=(50, 50, 50, 10, 10, 10)))
    env = gym.make("AUVHeave-v0", disturbances=config)
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.ones(6, np.float32))
    assert np.allclose(info["control"][:3], 150 * (1 - np.exp(-0.05 / 0.2)))  # first-order response
    for _ in range(20):
        _, _, _, _, info = env.step(np.ones(6, np.float32))
    assert np.allclose(info["control"], [50, 50, 50, 10, 10, 10])  # saturated


@pytest.mark.parametrize(
    "value, message",
    [
        ("storm", "unknown disturbances preset"),
        ({"waves": 1}, "unknown parts"),
        (3, "must be None, a preset name"),
        (Disturbances(current=Current()).__class__(current=None, mismatch=None), None),
    ],
)
def test_resolve(value, message):
    if message is None:
        assert resolve(value) is None  # nothing active: the nominal world
        return
    with pytest.raises(ValueError, match=message):
        resolve(value)


@pytest.mark.parametrize(
    "build, message",
    [
        (lambda: Current(tau=0), "tau"),
        (lambda: Current(bound=-1), "bound"),
        (lambda: ModelMismatch(mass=1.5), "relative range"),
        (lambda: ExternalDisturbance(period_min=0), "period_min"),
    ],
)
def test_invalid_parts(build, message):
    with pytest.raises(ValueError, match=message):
        build()


def test_ocean_degrades_the_geometric_law_but_it_still_tracks():
    """The thesis' law, designed on the nominal model, loses accuracy in the ocean preset yet
    neither diverges nor loses its attitude on Mission 1 (numbers in docs/results.md)."""
    nominal = run(gym.make("AUVHeave-v0"), 0, options={"initial_error": "thesis"})[1][-1]
    ocean = run(gym.make("AUVHeave-v0", disturbances="ocean"), 0, options={"initial_error": "thesis"})[1][-1]
    assert ocean["position_error"] > nominal["position_error"]
    assert ocean["position_error"] < 0.2 and ocean["attitude_error"] < 0.2
