"""The Gymnasium environments, the native vector env, the SB3 VecEnv and the baseline policies."""

import sys
import warnings

import gymnasium as gym
import numpy as np
import pytest

import auv_gym  # noqa: F401  (registers the envs)
from auv_gym.envs.sb3 import AUVSB3VecEnv
from auv_gym.missions import MISSIONS
from baselines import GeometricController, OpenLoopController, feedback_law, run_mission

ENV_IDS = ["AUVHeave-v0", "AUVSurge-v0", "AUVSurvey-v0", "AUVAttitude-v0"]
MISSION_OF = {"AUVHeave-v0": "heave", "AUVSurge-v0": "surge", "AUVSurvey-v0": "survey", "AUVAttitude-v0": "attitude"}


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_gymnasium_env_checker(env_id):
    from gymnasium.utils.env_checker import check_env

    env = gym.make(env_id).unwrapped
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env, skip_render_check=True)
    # The observation space is unbounded (physical errors and rates have no hard bound); the checker
    # says nothing about that. Any warning at all is unexplained here:
    assert [str(w.message) for w in caught] == []


def test_gymnasium_env_checker_renders_without_a_spurious_warning(monkeypatch):
    """With its render check, on a machine without a display: check_env's own human-mode env warns of no
    window (it only checks the API); a human-mode env of the user's still does, outside the checker."""
    from gymnasium.utils.env_checker import check_env

    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(gym.make("AUVHeave-v0").unwrapped)
        human = gym.make("AUVHeave-v0", render_mode="human").unwrapped
        check_env(human, skip_close_check=True)
    assert [str(w.message) for w in caught] == []
    if sys.platform.startswith("linux"):  # where a display is found through $DISPLAY
        with pytest.warns(UserWarning, match="shows nothing: no display"):
            human.reset(seed=0)


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_sb3_env_checker(env_id):
    from stable_baselines3.common.env_checker import check_env

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(gym.make(env_id).unwrapped, warn=True)
    assert [str(w.message) for w in caught] == []


def rollout(env, seed, steps=40, actions_seed=123):
    obs, _ = env.reset(seed=seed)
    rng = np.random.default_rng(actions_seed)
    out = [obs]
    for _ in range(steps):
        obs, reward, *_ = env.step(rng.uniform(-1, 1, env.action_space.shape).astype(np.float32))
        out.append(obs)
    return np.array(out)


@pytest.mark.parametrize("env_id", ["AUVHeave-v0", "AUVAttitude-v0"])
def test_seeding(env_id):
    env = gym.make(env_id)
    a, b, c = rollout(env, 3), rollout(env, 3), rollout(env, 4)
    assert np.array_equal(a, b)
    assert not np.allclose(a[0], c[0])


def test_thesis_initial_state_is_exact():
    env = gym.make("AUVHeave-v0")
    env.reset(seed=0, options={"initial_error": "thesis"})
    direct = run_mission("heave", feedback_law(MISSIONS["heave"]), duration=0.01)
    for key in ("b", "R", "nu", "Omega"):
        assert np.allclose(env.unwrapped.state[key], direct.state(0)[key][0], atol=1e-15)


@pytest.mark.parametrize("env_id", ["AUVSurvey-v0", "AUVAttitude-v0"])
def test_vector_env_equals_single_envs(env_id):
    """gym.make_vec over the batched core against N single envs seeded seed + i, through an autoreset
    (short episodes). Same arithmetic: equal to 1e-6 in float32 observations."""
    n, seed, steps = 3, 11, 30
    venv = gym.make_vec(env_id, num_envs=n, duration=0.5, max_episode_steps=10)
    assert type(venv).__name__.endswith("VectorEnv") and venv.metadata["autoreset_mode"].value == "NextStep"
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1, 1, (steps, n) + venv.single_action_space.shape).astype(np.float32)
    obs_v, _ = venv.reset(seed=seed)
    vec = [obs_v]
    for k in range(steps):
        vec.append(venv.step(actions[k])[0])
    for i in range(n):
        env = gym.make(env_id, duration=0.5, max_episode_steps=10)
        obs, _ = env.reset(seed=seed + i)
        single, done = [obs], False
        for k in range(steps):
            if done:  # NEXT_STEP autoreset: this step resets and ignores the action
                obs, _ = env.reset()
                done = False
            else:
                obs, _, te, tr, _ = env.step(actions[k, i])
                done = te or tr
            single.append(obs)
        assert np.allclose(np.array(single), np.array(vec)[:, i], atol=1e-6)


def test_sb3_vec_env_api_and_ppo_smoke():
    from stable_baselines3 import PPO

    venv = AUVSB3VecEnv("AUVHeave-v0", 4, duration=1.0)
    venv.seed(0)
    obs = venv.reset()
    assert obs.shape == (4, 34) and obs.dtype == np.float32
    finished = None
    for _ in range(25):  # 1 s episodes at 20 Hz: all end at step 20
        obs, rewards, dones, infos = venv.step(np.zeros((4, 6), np.float32))
        if dones.any():
            finished = infos
    assert all("terminal_observation" in i and i["TimeLimit.truncated"] for i in finished)
    assert np.all((rewards >= 0) & (rewards <= 1))
    model = PPO("MlpPolicy", venv, n_steps=256, batch_size=256, n_epochs=2, seed=0, device="cpu")
    model.learn(total_timesteps=2048)
    action, _ = model.predict(obs, deterministic=True)
    assert action.shape == (4, 6)


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_geometric_policy_on_observations_reproduces_the_controller(env_id):
    """At control_dt = sim_dt = 0.01 from the thesis' errors, the policy acting on float32 observations
    follows the controller acting on the true state (baselines.run_mission). The observations round
    the state to ~6e-8 relative; the closed loop is contracting, so the trajectories stay within a
    few 1e-8 (measured 1e-8 m and 1.4e-8 in R); tolerance 1e-6. Every mission converges."""
    mission = MISSIONS[MISSION_OF[env_id]]
    env = gym.make(env_id, control_dt=0.01, sim_dt=0.01, max_episode_steps=round(mission.duration / 0.01))
    policy = GeometricController.for_env(env)
    obs, info = env.reset(seed=0, options={"initial_error": "thesis"})
    b, R, done = [env.unwrapped.state["b"]], [env.unwrapped.state["R"]], False
    while not done:
        obs, reward, terminated, truncated, info = env.step(policy.predict(obs)[0])
        done = terminated or truncated
        b.append(env.unwrapped.state["b"])
        R.append(env.unwrapped.state["R"])
    assert not terminated
    reference = run_mission(mission, feedback_law(mission))
    assert np.abs(np.array(b) - reference.b[:, 0]).max() < 1e-6
    assert np.abs(np.array(R) - reference.R[:, 0]).max() < 1e-6
    assert info["attitude_error"] < 1e-3
    assert info["position_error"] < 0.25  # Missions 2, 3: the thesis' low gains are still closing in


def test_policies_batch_and_open_loop():
    venv = gym.make_vec("AUVHeave-v0", num_envs=5)
    obs, _ = venv.reset(seed=0)
    for cls in (GeometricController, OpenLoopController):
        policy = cls.for_env(venv)
        batch, _ = policy.predict(obs)
        one, _ = policy.predict(obs[2])
        assert batch.shape == (5, 6) and batch.dtype == np.float32 and np.allclose(batch[2], one)
        assert np.all(np.abs(batch) <= 1)


def test_evaluate_policy_accepts_the_baselines():
    from stable_baselines3.common.evaluation import evaluate_policy
    from stable_baselines3.common.vec_env import VecMonitor

    venv = VecMonitor(AUVSB3VecEnv("AUVHeave-v0", 2))
    venv.seed(0)
    mean, std = evaluate_policy(GeometricController.for_env(venv), venv, n_eval_episodes=2)
    assert 0 < mean < 160  # 160 steps, reward in [0, 1]


def test_open_loop_policy_matches_feed_forward():
    """From zero initial error the open-loop policy's first action is the inverse dynamics at t = 0."""
    env = gym.make("AUVSurvey-v0")
    obs, _ = env.reset(options={"initial_error": {}})
    action, _ = OpenLoopController.for_env(env).predict(obs)
    from auv_gym.references import open_loop_control

    force, torque = open_loop_control(MISSIONS["survey"].reference(0.0), MISSIONS["survey"].params)
    assert np.allclose(action, np.concatenate([force / 150, torque / 60]), atol=1e-6)


# --------------------------------------------------------------------------- bad input


@pytest.mark.parametrize(
    "action, message",
    [
        (np.array([np.nan, 0, 0, 0, 0, 0], np.float32), "finite"),
        (np.array([0, 0, np.inf, 0, 0, 0]), "finite"),
        (np.zeros(5, np.float32), "shape"),
        (np.zeros((2, 6), np.float32), "shape"),
        ("forward", "real"),
    ],
)
def test_bad_actions_raise_and_leave_the_state_unchanged(action, message):
    env = gym.make("AUVHeave-v0").unwrapped
    env.reset(seed=0)
    before = env.state, float(env.core.t[0])
    with pytest.raises(ValueError, match=message):
        env.step(action)
    after = env.state
    assert all(np.array_equal(before[0][k], after[k]) for k in after) and env.core.t[0] == before[1]
    env.step(np.zeros(6, np.float32))  # and the env still works


@pytest.mark.parametrize(
    "make, message",
    [
        (lambda: gym.make("AUVHeave-v0").reset(options={"initial_error": "huge"}), "initial_error must be"),
        (lambda: gym.make("AUVHeave-v0").reset(options={"initial_error": {"q": np.eye(3)}}), "unknown keys"),
        (lambda: gym.make("AUVHeave-v0").reset(options={"initial_error": {"Q": np.ones((3, 3))}}), "rotation"),
        (lambda: gym.make("AUVHeave-v0").reset(options={"noise": 1}), "unknown reset options"),
        (lambda: gym.make("AUVHeave-v0", control_dt=0.015), "whole multiple of sim_dt"),
        (lambda: gym.make("AUVHeave-v0", sim_dt=-0.01), "sim_dt"),
        (lambda: gym.make("AUVHeave-v0", integrator="lgvi"), "attitude-only"),
        (lambda: gym.make("AUVHeave-v0", render_mode="ascii"), "render_mode"),
        (lambda: gym.make("AUVAttitude-v0").reset(options={"initial_error": {"x": [1, 0, 0]}}), "zero"),
    ],
)
def test_bad_configuration(make, message):
    with pytest.raises(ValueError, match=message):
        make()


def test_unknown_keyword_argument():
    with pytest.raises(TypeError, match="unexpected keyword argument 'gravity'"):
        gym.make("AUVHeave-v0", gravity=9.81)


def test_divergence_terminates_with_a_reason():
    env = gym.make("AUVSurge-v0")
    env.reset(seed=0)
    for _ in range(2000):
        _, _, terminated, truncated, info = env.step(np.ones(6, np.float32))
        if terminated or truncated:
            break
    assert terminated and "position error over 5" in info["termination_reason"]


def test_reward_range_and_info_keys():
    env = gym.make("AUVSurvey-v0")
    env.reset(seed=1)
    for _ in range(50):
        _, reward, _, _, info = env.step(env.action_space.sample())
        assert 0 <= reward <= 1
    assert set(info) >= {"t", "position_error", "attitude_error", "control"}
    assert info["control"].shape == (6,)
    assert env.unwrapped.reference(3.0)["b"].shape == (3,)


def test_render_rgb_array():
    env = gym.make("AUVHeave-v0", render_mode="rgb_array")
    env.reset(seed=0)
    env.step(np.zeros(6, np.float32))
    frame = env.render()
    assert frame.ndim == 3 and frame.shape[2] == 3 and frame.dtype == np.uint8 and frame.std() > 0
    env.close()


def test_record_video(tmp_path):
    pytest.importorskip("moviepy")
    from gymnasium.wrappers import RecordVideo

    env = RecordVideo(
        gym.make("AUVHeave-v0", render_mode="rgb_array", duration=0.5, max_episode_steps=10), str(tmp_path)
    )
    env.reset(seed=0)
    done = False
    while not done:
        _, _, te, tr, _ = env.step(np.zeros(6, np.float32))
        done = te or tr
    env.close()
    assert list(tmp_path.glob("*.mp4"))


def test_user_defined_mission_env():
    """A mission built from segments, without touching the package, runs in the single and the
    vector env, and the geometric policy (with the mission's gain preset) tracks it."""
    from auv_gym.envs import AUVTrackingEnv, AUVVectorEnv
    from auv_gym.missions import Mission
    from auv_gym.references import Rotation, SegmentPath, Translation

    dive_turn = Mission(
        "dive_turn", SegmentPath([Translation((0, 0, 1), 6.0), Rotation(2, np.pi / 2, 8.0)]), gains="heave"
    )
    env = gym.wrappers.TimeLimit(AUVTrackingEnv(mission=dive_turn), max_episode_steps=280)  # 14 s
    policy = GeometricController.for_env(env)
    obs, info = env.reset(seed=0)
    done = False
    while not done:
        obs, reward, terminated, truncated, info = env.step(policy.predict(obs)[0])
        done = terminated or truncated
    assert truncated and info["t"] == pytest.approx(14.0)
    assert info["position_error"] < 0.05 and info["attitude_error"] < 0.01
    venv = AUVVectorEnv(3, mission=dive_turn)
    obs, _ = venv.reset(seed=0)
    assert obs.shape == (3, 34)


def test_reference_takes_a_time_or_an_array_of_times():
    env = gym.make("AUVSurge-v0").unwrapped
    one, many = env.reference(3.0), env.reference(np.array([1.0, 3.0]))
    assert one["b"].shape == (3,) and many["b"].shape == (2, 3) and many["R"].shape == (2, 3, 3)
    assert np.array_equal(many["b"][1], one["b"])
