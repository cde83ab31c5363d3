"""The env options are declared once (auv_gym.envs.options), and no change of control_dt or duration
silently truncates an episode (issue 21, item 5)."""

import inspect

import gymnasium as gym
import numpy as np
import pytest

import auv_gym  # noqa: F401  (registers the envs)
from auv_gym.envs.options import DEFAULTS, OPTION_NAMES
from auv_gym.envs.sb3 import AUVSB3VecEnv
from auv_gym.envs.time_limits import episode_steps
from auv_gym.envs.track import AUVTrackEnv, AUVTrackVectorEnv
from auv_gym.envs.tracking import AUVHeaveEnv
from auv_gym.envs.vector import AUVHeaveVectorEnv


@pytest.mark.parametrize("cls", [AUVHeaveEnv, AUVHeaveVectorEnv, AUVTrackEnv, AUVTrackVectorEnv])
def test_every_front_end_shows_every_option_with_its_default(cls):
    parameters = inspect.signature(cls).parameters
    for name in OPTION_NAMES:
        assert parameters[name].default == DEFAULTS[name], (cls.__name__, name)


def test_an_unknown_option_names_the_options():
    with pytest.raises(TypeError, match=r"unexpected keyword argument 'contol_dt'.*'control_dt'"):
        gym.make("AUVHeave-v0", contol_dt=0.1)
    with pytest.raises(TypeError, match="'contol_dt'"):
        gym.make_vec("AUVHeave-v0", num_envs=2, contol_dt=0.1)


def test_the_loader_and_the_sweep_read_the_one_declaration():
    from baselines.harness import sweep_spec
    from baselines.policies import rl

    assert rl.ENV_OPTION_KEYS == OPTION_NAMES
    assert set(sweep_spec._ENV_OPTION_KEYS) == set(OPTION_NAMES) - {"action_mode", "disturbances", "severity"}


@pytest.mark.parametrize(("options", "steps"), [({"control_dt": 0.01}, 800), ({"duration": 4.0}, 80)])
def test_a_changed_episode_length_without_max_episode_steps_is_an_error(options, steps):
    for make in (lambda: gym.make("AUVHeave-v0", **options), lambda: gym.make_vec("AUVHeave-v0", 2, **options)):
        with pytest.raises(ValueError, match=rf"lasts {steps} control steps.*registered TimeLimit counts 160.*"
                                             rf"max_episode_steps={steps}"):  # fmt: skip
            make()
    assert episode_steps("AUVHeave-v0", **options) == steps


@pytest.mark.parametrize(("options", "steps"), [({"control_dt": 0.1}, 80), ({"duration": 4.0}, 80)])
def test_the_length_given_is_the_length_flown(options, steps):
    env = gym.make("AUVHeave-v0", max_episode_steps=steps, **options)
    env.reset(seed=0)
    n, done = 0, False
    while not done:
        *_, terminated, truncated, _ = env.step(np.zeros(6, np.float32))
        n, done = n + 1, terminated or truncated
    assert (n, truncated) == (steps, True)
    venv = gym.make_vec("AUVHeave-v0", 2, max_episode_steps=steps, **options)
    assert venv.core.truncate_at.tolist() == [steps, steps]


def test_no_time_limit_and_the_direct_classes_keep_the_mission():
    env = gym.make("AUVHeave-v0", control_dt=0.01, max_episode_steps=-1)
    assert not isinstance(env, gym.wrappers.TimeLimit)
    assert AUVHeaveVectorEnv(2, control_dt=0.01).core.truncate_at.tolist() == [800, 800]
    assert AUVSB3VecEnv("AUVHeave-v0", 2, duration=4.0).core.truncate_at.tolist() == [80, 80]


def test_auvtrack_needs_a_limit_only_below_its_longest_reference():
    gym.make("AUVTrack-v0", control_dt=0.1)  # the registered 1200 steps bound 600: the env ends each episode
    with pytest.raises(ValueError, match="max_episode_steps=2400"):
        gym.make("AUVTrack-v0", control_dt=0.025, sim_dt=0.005)


def test_reward_weights_reweigh_the_terms_and_keep_the_reward_in_0_1():
    """``reward_weights`` changes the weights given (the scales and the other weights stay the mission's),
    so a step's reward is 1 - sum w_k tanh(e_k / s_k) - w_u mean(a^2) with those weights; the default is
    the mission's reward bit for bit; weights that do not add up to 1, unknown terms or bad values raise."""
    import math

    plain = gym.make("AUVSurvey-v0").unwrapped
    weighted = gym.make("AUVSurvey-v0", reward_weights={"position": 0.3, "attitude": 0.35}).unwrapped
    action = np.full(6, 0.3)
    for env in (plain, weighted):
        env.reset(seed=4)
    _, r_plain, *_ = plain.step(action)
    _, r_weighted, *_ = weighted.step(action)
    err = weighted.core.err[0]
    w = {"position": 0.3, "attitude": 0.35, "velocity": 0.1, "angular_velocity": 0.1}
    scales = {"position": 0.1, "attitude": 0.2, "velocity": 0.1, "angular_velocity": 0.2}
    expected = 1 - sum(w[k] * math.tanh(e / scales[k]) for k, e in zip(w, err, strict=True)) - 0.15 * 0.09
    assert r_weighted == pytest.approx(expected, rel=1e-12)  # the formula, to round-off
    assert r_plain != r_weighted and 0.0 <= r_weighted <= 1.0
    default = gym.make("AUVSurvey-v0", reward_weights=None).unwrapped
    default.reset(seed=4)
    assert default.step(action)[1] == r_plain
    bad_weights = (({"attitude": 0.5}, "add up to 1"), ({"yaw": 0.1}, "unknown term 'yaw'"),
                   ({"attitude": -0.1}, "in \\[0, 1\\]"), ({"position": 0.4, "attitude": 0.0}, "add up"))  # fmt: skip
    for bad, says in bad_weights:
        with pytest.raises(ValueError, match=says):
            gym.make("AUVSurvey-v0", reward_weights=bad)
    with pytest.raises(ValueError, match="unknown term 'position'"):  # the attitude plant has no position term
        gym.make("AUVAttitude-v0", reward_weights={"position": 0.1})
