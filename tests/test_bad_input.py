"""Property-based checks of bad input (hypothesis): for every invalid value of each argument, the
error is a ValueError whose message names the argument, nothing has changed, and the next valid call
works. One strategy per class of bad input: wrong types (strings, booleans, complex numbers, None,
containers), non-finite numbers, out-of-range numbers, and finite but absurd magnitudes."""

import gymnasium as gym
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import auv_gym  # noqa: F401
from auv_gym import ODIN, Simulator, VehicleParams

SETTINGS = settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])

not_a_number = st.one_of(
    st.text(max_size=5), st.booleans(), st.complex_numbers(allow_nan=False, allow_infinity=False, min_magnitude=1e-3),
    st.none(), st.lists(st.floats(), max_size=2), st.dictionaries(st.text(max_size=2), st.integers(), max_size=1),
)  # fmt: skip
non_finite = st.sampled_from([float("nan"), float("inf"), -float("inf")])
non_positive = st.floats(max_value=0.0, allow_nan=False, allow_infinity=False)


def bad_positive():
    """Anything that is not a finite number > 0."""
    return st.one_of(not_a_number, non_finite, non_positive)


@SETTINGS
@given(name=st.sampled_from(["control_dt", "sim_dt", "duration", "residual_scale"]), value=bad_positive())
def test_env_rejects_bad_positive_numbers(name, value):
    if name == "duration" and value is None:  # None is the default: the mission's duration
        return
    with pytest.raises(ValueError, match=name):
        gym.make("AUVHeave-v0", **{name: value})


@SETTINGS
@given(name=st.sampled_from(["integrator", "action_mode"]), value=st.one_of(not_a_number, st.text(min_size=1)))
def test_env_rejects_unknown_names(name, value):
    if value in ("rkcg4", "cg3", "cg4", "rk4", "direct", "residual"):
        return
    with pytest.raises(ValueError, match=name):
        gym.make("AUVHeave-v0", **{name: value})


def _state_and_time(env):
    return {k: v.copy() for k, v in env.state.items()}, float(env.core.t[0])


def _same(before, env):
    state, t = _state_and_time(env)
    return t == before[1] and all(np.array_equal(before[0][k], state[k]) for k in state)


@SETTINGS
@given(
    key=st.sampled_from(["x", "v", "omega"]),
    value=st.one_of(
        st.lists(st.floats(min_value=11.0, max_value=1e300), min_size=3, max_size=3),  # absurd but finite
        st.lists(st.sampled_from([np.nan, np.inf]), min_size=3, max_size=3),
        st.lists(st.floats(allow_nan=False), min_size=0, max_size=2),  # wrong shape
        st.text(min_size=1, max_size=3),
        st.lists(st.complex_numbers(min_magnitude=1.0, allow_nan=False, allow_infinity=False), min_size=3, max_size=3),
    ),
)
def test_reset_rejects_bad_initial_errors_and_keeps_the_episode(key, value):
    env = gym.make("AUVHeave-v0").unwrapped
    env.reset(seed=0)
    env.step(np.zeros(6, np.float32))
    before = _state_and_time(env)
    with pytest.raises(ValueError, match=f"initial_error\\['{key}'\\]"):
        env.reset(seed=1, options={"initial_error": {key: value}})
    assert _same(before, env)
    env.step(np.zeros(6, np.float32))  # the episode goes on


@SETTINGS
@given(options=st.one_of(st.text(max_size=8), st.integers(), st.lists(st.integers(), max_size=2)))
def test_reset_rejects_options_that_are_not_a_dict(options):
    env = gym.make("AUVHeave-v0").unwrapped
    env.reset(seed=0)
    before = _state_and_time(env)
    with pytest.raises(ValueError, match="options must be a dict"):
        env.reset(options=options)
    assert _same(before, env)


@SETTINGS
@given(
    action=st.one_of(
        st.lists(st.complex_numbers(min_magnitude=1e-3, allow_nan=False, allow_infinity=False), min_size=6,
                 max_size=6),
        st.lists(st.sampled_from([np.nan, np.inf, -np.inf]), min_size=6, max_size=6),
        st.lists(st.floats(allow_nan=False, allow_infinity=False), min_size=0, max_size=5),
        st.text(max_size=6),
    )
)  # fmt: skip
def test_step_rejects_bad_actions_and_keeps_the_state(action):
    env = gym.make("AUVHeave-v0").unwrapped
    env.reset(seed=0)
    before = _state_and_time(env)
    with pytest.raises(ValueError, match="action"):
        env.step(action)
    assert _same(before, env)
    env.step(np.zeros(6, np.float32))


@SETTINGS
@given(
    name=st.sampled_from(["mass", "weight", "buoyancy"]),
    value=st.one_of(not_a_number, non_finite, non_positive),
)
def test_vehicle_params_name_the_bad_field(name, value):
    with pytest.raises(ValueError, match=name):
        ODIN.replace(**{name: value})


@SETTINGS
@given(value=bad_positive())
def test_simulator_rejects_bad_dt(value):
    with pytest.raises(ValueError, match="dt"):
        Simulator(ODIN, dt=value)


@SETTINGS
@given(value=st.one_of(st.text(max_size=3), st.booleans(), st.floats(), st.integers(max_value=0)))
def test_simulator_rejects_bad_num_envs(value):
    with pytest.raises(ValueError, match="num_envs"):
        Simulator(ODIN, num_envs=value)


def test_simulator_rejects_an_empty_parameter_list():
    with pytest.raises(ValueError, match="params"):
        Simulator([], num_envs=1)


def test_vehicle_params_is_still_valid_after_bad_replacements():
    assert isinstance(ODIN.replace(mass=100.0), VehicleParams)


def _simulator():
    sim = Simulator(ODIN, num_envs=2)
    sim.reset(np.zeros((2, 3)), np.eye(3), np.zeros((2, 3)), np.zeros((2, 3)))
    sim.step(np.ones((2, 3)), np.zeros((2, 3)))
    return sim


@SETTINGS
@given(
    which=st.sampled_from(["force", "torque"]),
    value=st.one_of(
        st.floats(min_value=1.0001e4, max_value=1e300).map(lambda f: np.full(3, f)),  # finite but absurd
        st.sampled_from([np.nan, np.inf]).map(lambda f: np.full(3, f)),  # non-finite, shape (3,)
        st.lists(st.complex_numbers(min_magnitude=1.0, allow_nan=False, allow_infinity=False), min_size=3,
                 max_size=3),
        st.text(min_size=1, max_size=3),
    ),
)  # fmt: skip
def test_simulator_step_rejects_bad_inputs_before_anything_changes(which, value):
    sim = _simulator()
    before, t = sim.get_state(), sim.t
    inputs = {"force": np.zeros((2, 3)), "torque": np.zeros((2, 3)), which: value}
    with pytest.raises(ValueError, match=which) as exc:
        sim.step(inputs["force"], inputs["torque"])
    if np.asarray(value).dtype.kind == "f" and not np.all(np.isfinite(value)):
        assert "finite" in str(exc.value)  # a NaN (3,) input is reported as non-finite, not as a shape error
    assert np.array_equal(sim.get_state(), before) and sim.t == t
    sim.step(np.zeros((2, 3)), np.zeros((2, 3)))


@SETTINGS
@given(
    part=st.sampled_from(["R", "nu", "Omega", "b"]),
    scale=st.floats(min_value=2.0, max_value=1e12),
)
def test_simulator_set_state_rejects_non_rotations_and_absurd_states(part, scale):
    sim = _simulator()
    before = sim.get_state()
    X = before.copy()
    columns = {"b": slice(0, 3), "R": slice(3, 12), "nu": slice(12, 15), "Omega": slice(15, 18)}[part]
    X[:, columns] = X[:, columns] * scale + (1e6 if part == "b" else 0.0) + (100.0 if part in ("nu", "Omega") else 0.0)
    with pytest.raises(ValueError, match=part):
        sim.set_state(X)
    assert np.array_equal(sim.get_state(), before)
    sim.set_state(before)


@pytest.mark.parametrize("integrator, control_dt", [("rk4", 0.03), ("rkcg4", 0.03), ("cg3", 0.07)])
def test_observations_stay_in_their_space(integrator, control_dt):
    """A duration that is not a whole number of control steps, an episode run past the mission's end
    (the reference holds, the phase stays 1) and rk4's additive drift of R off SO(3) (Q and g clipped
    to [-1, 1]): every observation lies in observation_space."""
    steps = int(1.5 * 8.0 / control_dt)  # 50 % past the heave mission's end
    env = gym.make("AUVHeave-v0", integrator=integrator, control_dt=control_dt, max_episode_steps=steps)
    obs, _ = env.reset(seed=3)
    rng = np.random.default_rng(0)
    for _ in range(steps):
        assert env.observation_space.contains(obs)
        obs, _, terminated, truncated, _ = env.step(rng.uniform(-1, 1, 6).astype(np.float32))
        if terminated:
            obs, _ = env.reset()
    assert env.observation_space.contains(obs) and truncated and obs[-1] == 1.0


def test_a_control_interval_longer_than_the_mission_is_rejected():
    with pytest.raises(ValueError, match="duration"):
        gym.make("AUVHeave-v0", control_dt=10.0, sim_dt=0.01)
