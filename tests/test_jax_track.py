"""AUVTrack-v0 as a functional env (auv_gym.jax.TrackEnv) against the Gymnasium env, episode by episode.

Both play the same episode (the Gymnasium env's seeded or test-split reset, copied with reset_like: its
state and its drawn reference) under the same actions, to the episode's end (the reference's end, where
both truncate). Tolerances as tests/test_jax_envs.py: rewards and error norms to 1e-12 absolute (float64
round-off of the same formulas), observations (float32, the preview included) to 1e-6 relative,
terminations and truncations equal.
"""

import numpy as np
import pytest

jax = pytest.importorskip("jax")
jax.config.update("jax_enable_x64", True)
import gymnasium as gym  # noqa: E402
import jax.numpy as jnp  # noqa: E402

import auv_gym  # noqa: E402, F401  (registers the Gymnasium envs)
from auv_gym import jax as aj  # noqa: E402

NORMS = ("position_error", "attitude_error", "velocity_error", "angular_velocity_error")


@pytest.fixture(scope="module")
def track():
    """One functional env and one compiled rollout, shared by the tests: the
    reference rides in the state, so every episode reuses the compilation."""
    env, params = aj.make("AUVTrack-v0", bank_size=4)

    def body(state, action):
        obs, state, reward, done, info = env.step_env(None, state, action, params)
        return state, (obs, reward, done, info["truncated"], jnp.stack([info[k] for k in NORMS]))

    return env, params, jax.jit(lambda state, actions: jax.lax.scan(body, state, actions)[1])


def _play(track, reset_kwargs):
    env, _, rollout = track
    genv = gym.make("AUVTrack-v0")
    obs_g, info = genv.reset(**reset_kwargs)
    obs_j, state = env.reset_like(genv)
    np.testing.assert_allclose(np.asarray(obs_j), obs_g, rtol=1e-6, atol=1e-7)
    actions = np.random.default_rng(0).uniform(-0.3, 0.3, (800, 6))
    O, Rw, D, T, N = (np.asarray(a) for a in rollout(state, jnp.asarray(actions)))
    for k, a in enumerate(actions):
        obs, r, terminated, truncated, step_info = genv.step(a)
        np.testing.assert_allclose(O[k], obs, rtol=1e-6, atol=1e-7, err_msg=f"step {k}")
        assert abs(Rw[k] - r) <= 1e-12, k
        assert np.abs(N[k] - [step_info[key] for key in NORMS]).max() <= 1e-12, k
        assert (bool(D[k]), bool(T[k])) == (terminated or truncated, truncated), k
        if terminated or truncated:
            return info["reference"], k, truncated
    raise AssertionError("the Gymnasium episode did not end")


@pytest.mark.parametrize(
    ("reset_kwargs", "kind"),
    [({"seed": 0}, "smooth"), ({"seed": 1, "options": {"split": "test", "test_episode": 2}}, "segments")],
)
def test_matches_gymnasium_track_env(track, reset_kwargs, kind):
    """A train-split episode (seed 0: a smooth curve) and a test-split episode (2: a segment chain), so that both
    reference evaluations are compared, played to their truncation at the reference's end."""
    reference, last, truncated = _play(track, reset_kwargs)
    assert reference["kind"] == kind
    assert truncated and last + 1 == int(np.ceil(reference["duration"] / 0.05 - 1e-9))


@pytest.mark.slow  # ~7 s of CPU: XLA compiles the vmapped reset (both reference families, the preview)
def test_bank_resets(track):
    """Resets draw the bank's references (vmapped over keys), with observations inside the bounds."""
    env, params, _ = track
    obs, state = jax.jit(jax.vmap(env.reset, in_axes=(0, None)))(jax.random.split(jax.random.PRNGKey(0), 16), params)
    assert obs.shape == (16, env.obs_dim) == (16, 70)
    assert np.all(np.asarray(obs) <= env.obs_high) and np.all(np.asarray(obs) >= env.obs_low)
    durations = set(np.asarray(state.reference.duration).tolist())
    assert durations <= set(np.asarray(params.references.duration).tolist()) and len(durations) > 1


def test_track_bad_arguments():
    with pytest.raises(ValueError, match="duration"):
        aj.make("AUVTrack-v0", duration=30.0)
    with pytest.raises(ValueError, match="difficulty"):
        aj.make("AUVTrack-v0", difficulty="hard")
    with pytest.raises(ValueError, match="bank_size"):
        aj.make("AUVTrack-v0", bank_size=0)
    with pytest.raises(ValueError, match="TrackEnv"):
        aj.TrackingEnv("AUVTrack-v0")
