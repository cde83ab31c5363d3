"""The almost-global tasks' initial errors (issue 22): Haar-uniform attitude errors, the same starts in
every front end per seed, the default's draws unchanged, the registered ids."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils import seeding
from scipy import stats

import auv_gym  # noqa: F401  (registers the envs)
from auv_gym import so3
from auv_gym.envs import initial_errors as draws
from auv_gym.envs.initial_errors import InitialErrorSampler
from auv_gym.envs.registry import ENV_IDS, ENVS, env_id_of, make_core, mission_for
from auv_gym.envs.sb3 import AUVSB3VecEnv

GLOBAL_IDS = ("AUVAttitudeGlobal-v0", "AUVHeaveGlobal-v0")
KS_DRAWS = 20_000
KS_LEVEL = 1e-3
"""The KS tests reject at p < 1e-3: with fixed seeds the p-values are fixed numbers (measured 0.091 for the
angle, 0.95 for the axis); the default's angle law and a uniform angle on [0, pi] are rejected far below
it (p < 1e-100 and < 1e-10 on 2,000 draws, asserted in the test)."""


def haar_angle_cdf(t):
    """P(angle <= t) under Haar measure on SO(3): the integral of (1 - cos s) / pi from 0 to t."""
    return (t - np.sin(t)) / np.pi


def global_draw(n, attitude_only=True, first_seed=0):
    sampler = InitialErrorSampler(attitude_only, "global")
    return sampler.draw([seeding.np_random(s)[0] for s in range(first_seed, first_seed + n)])[0]


def test_haar_angles_follow_the_density_1_minus_cos_over_pi():
    """Kolmogorov-Smirnov: the angles of 20,000 draws against (t - sin t) / pi; the rotation axis
    (isotropic under Haar, independent of the angle) has a z component uniform on [-1, 1]."""
    Q = global_draw(KS_DRAWS)["Q"]
    assert np.max(so3.orthogonality_error(Q)) < 1e-14 and np.all(np.linalg.det(Q) > 0)
    angles = so3.angle(Q)
    assert stats.kstest(angles, haar_angle_cdf).pvalue > KS_LEVEL
    axes = so3.log(Q) / angles[:, None]
    assert stats.kstest(axes[:, 2], stats.uniform(-1, 2).cdf).pvalue > KS_LEVEL
    assert np.mean(angles > np.radians(150)) > 0.25  # (measured 0.33; the default draws none over 75 deg)
    # The test has power: the default's angle law (uniform on [0, 75 deg]) and a uniform angle on [0, pi] fail it.
    default = so3.angle(InitialErrorSampler(True).draw([seeding.np_random(s)[0] for s in range(2000)])[0]["Q"])
    assert stats.kstest(default, haar_angle_cdf).pvalue < 1e-100
    assert stats.kstest(np.random.default_rng(0).uniform(0, np.pi, 2000), haar_angle_cdf).pvalue < 1e-10


@pytest.mark.parametrize("attitude_only", [False, True])
def test_global_batched_draw_is_numpys_calls_bit_for_bit(attitude_only):
    """draw() decodes raw words; each vehicle's errors equal the sampler's numpy calls on its generator,
    and every generator ends where numpy's draw leaves it (PCG64 as the envs seed them, and MT19937,
    which takes numpy's calls)."""
    sampler = InitialErrorSampler(attitude_only, "global")
    make = lambda: [seeding.np_random(s)[0] for s in range(2000)] + [np.random.Generator(np.random.MT19937(s))
                                                                      for s in range(20)]  # noqa: E731  # fmt: skip
    batch, alone = make(), make()
    errors, after = sampler.draw(batch, extra=8)
    for j, rng in enumerate(alone):
        one = sampler(rng)
        for key in ("x", "Q", "v", "omega"):
            assert errors[key][j].tobytes() == one[key].tobytes(), (j, key)
        assert np.array_equal(after[j], rng.bit_generator.random_raw(8)), j


def legacy_default_draw(rng, attitude_only):
    """The default sampler's numpy calls as they were before ``"global"`` existed (commit 9094d4c), but for
    the norm: ``np.linalg.norm`` then, the same sum in order now (``initial_errors._norm3``). Where BLAS's
    ddot sums in that order (the AMD machines the published numbers were made on) the two are the same
    bits; on an AVX-512 OpenBLAS kernel (an Intel Xeon here) ``np.linalg.norm`` changed the last bit."""
    angular_velocity = 0.03 if attitude_only else 0.3
    axis = rng.normal(size=3)
    axis /= draws._norm3(axis)
    Q = so3.exp(axis * rng.uniform(0.0, np.radians(75.0)))
    direction = rng.normal(size=3)
    direction /= draws._norm3(direction)
    x = direction * 0.15 * rng.uniform() ** (1 / 3)
    v = rng.uniform(-0.05, 0.05, size=3)
    omega = rng.uniform(-angular_velocity, angular_velocity, size=3)
    if attitude_only:
        x, v = np.zeros(3), np.zeros(3)
    return {"x": x, "Q": Q, "v": v, "omega": omega}


@pytest.mark.parametrize("attitude_only", [False, True])
def test_default_draws_are_unchanged_bit_for_bit(attitude_only):
    """The published numbers' starts: the default ("random") batched draw equals the former sampler's."""
    errors, _ = InitialErrorSampler(attitude_only).draw([seeding.np_random(s)[0] for s in range(2000)])
    for s in range(2000):
        old = legacy_default_draw(seeding.np_random(s)[0], attitude_only)
        assert all(errors[key][s].tobytes() == old[key].tobytes() for key in old), s


def starts(core) -> bytes:
    return core.sim.state_array.tobytes()


@pytest.mark.parametrize("env_id", GLOBAL_IDS)
def test_single_vector_and_sb3_envs_draw_the_same_starts(env_id):
    """Seeds 5..12: 8 single envs (reset(seed=5 + i)), the native vector env (reset(seed=5)) and the SB3
    VecEnv (seed(5)) start every vehicle in the same state, bit for bit, as make_core seeded alike."""
    n, seed = 8, 5
    single = []
    for i in range(n):
        env = gym.make(env_id)
        env.reset(seed=seed + i)
        single.append(env.unwrapped.core.sim.state_array[0].tobytes())
    venv = gym.make_vec(env_id, num_envs=n)
    venv.reset(seed=seed)
    sb3 = AUVSB3VecEnv(env_id, n)
    sb3.seed(seed)
    sb3.reset()
    core = make_core(env_id, n)
    for i in range(n):
        core.rngs[i], _ = seeding.np_random(seed + i)
    core.reset_vehicles(np.arange(n))
    assert b"".join(single) == starts(venv.unwrapped.core) == starts(sb3.core) == starts(core)
    assert so3.angle(core.state(0)["R"]) > 0  # a rotation was drawn (reference starts at R = I)


def test_registered_tasks():
    """Two ids, their episode lengths, their own classes, and the thesis envs' ids untouched."""
    assert ENV_IDS == {"attitude": "AUVAttitude-v0", "heave": "AUVHeave-v0", "surge": "AUVSurge-v0",
                       "survey": "AUVSurvey-v0"}  # fmt: skip
    assert env_id_of("attitude") == "AUVAttitude-v0" and mission_for("AUVHeaveGlobal-v0") == "heave"
    for env_id, steps, duration in (("AUVAttitudeGlobal-v0", 1200, 60.0), ("AUVHeaveGlobal-v0", 800, 40.0)):
        env = gym.make(env_id)
        assert env.spec.max_episode_steps == ENVS[env_id].max_episode_steps == steps
        assert env.unwrapped.core.duration == make_core(env_id).duration == duration
        assert env.unwrapped.core.sampler.kind == make_core(env_id).sampler.kind == "global"
        assert "Haar" in type(env.unwrapped).__doc__
    assert make_core("AUVHeave-v0").sampler.kind == "random"


def test_larger_angular_velocity_errors_option():
    """angular_velocity_error=W draws each component in [-W, W] (and reaches near W); bad values raise."""
    core = make_core("AUVAttitudeGlobal-v0", 500, angular_velocity_error=2.0)
    omega = core.sampler.draw([seeding.np_random(s)[0] for s in range(500)])[0]["omega"]
    assert np.abs(omega).max() <= 2.0 and np.abs(omega).max() > 1.9
    for i in range(500):
        core.rngs[i], _ = seeding.np_random(i)
    core.reset_vehicles(np.arange(500))  # the env's starts are those draws (float32 observations)
    assert np.allclose(core.obs[:, core.slices["omega"]], omega, atol=1e-6)
    env = gym.make("AUVHeaveGlobal-v0", angular_velocity_error=1.0)
    assert env.unwrapped.core.sampler.angular_velocity == 1.0
    for bad in (0.0, 6.0, "fast", np.nan):
        with pytest.raises(ValueError, match="angular_velocity must be a number in"):
            make_core("AUVAttitudeGlobal-v0", angular_velocity_error=bad)
    with pytest.raises(ValueError, match="kind must be one of"):
        InitialErrorSampler(True, "everywhere")


def test_the_other_errors_keep_the_defaults_ranges():
    """Position, velocity and angular-velocity errors of the global draw stay within the default's bounds."""
    e = global_draw(5000, attitude_only=False)
    assert np.linalg.norm(e["x"], axis=1).max() <= 0.15 and np.abs(e["v"]).max() <= 0.05
    assert np.abs(e["omega"]).max() <= 0.3 and np.abs(global_draw(500)["omega"]).max() <= 0.03
    assert draws.word_draws()  # the raw-word path was the one tested


@pytest.mark.parametrize("default_id, global_id", [("AUVAttitude-v0", "AUVAttitudeGlobal-v0"),
                                                    ("AUVHeave-v0", "AUVHeaveGlobal-v0")])  # fmt: skip
def test_reset_option_global_on_a_default_env_is_the_global_tasks_start(default_id, global_id):
    """``reset(options={"initial_error": "global"})`` on a default env draws the almost-global task's
    start for that seed, bit for bit (single and vector env); the next autoreset draws the default's."""
    for seed in (0, 7):
        start = gym.make(default_id).unwrapped
        start.reset(seed=seed, options={"initial_error": "global"})
        task = gym.make(global_id).unwrapped
        task.reset(seed=seed)
        np.testing.assert_array_equal(start.core.sim.state_array, task.core.sim.state_array)
    vec = gym.make_vec(default_id, num_envs=3, vectorization_mode="vector_entry_point")
    vec.reset(seed=5, options={"initial_error": "global"})
    task_vec = gym.make_vec(global_id, num_envs=3, vectorization_mode="vector_entry_point")
    task_vec.reset(seed=5)
    np.testing.assert_array_equal(vec.unwrapped.core.sim.state_array, task_vec.unwrapped.core.sim.state_array)
    plain = gym.make(default_id).unwrapped
    plain.reset(seed=3, options={"initial_error": "global"})
    plain.core.reset_one(0)  # an autoreset: the env's own draw, at most 75 deg
    assert plain.core.err[0, 1] <= np.deg2rad(75) + 1e-12  # the attitude error |log Q| of the new start
