"""The recipes of docs/other_libraries.md, run as the page writes them: CleanRL's two adapted pieces with
Gymnasium's own wrappers (CleanRL is a set of scripts, not installed here), skrl and TorchRL (the ``test``
extra installs them; without one, its tests skip and say why). rl-zoo3's are in tests/test_rlzoo.py."""

import contextlib
import io
import re
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import auv_gym  # noqa: F401  (registers the envs)
from auv_gym.envs.registry import ENVS, vector_env_class

PAGE = Path(__file__).resolve().parent.parent / "docs" / "other_libraries.md"
ENV = "auv_gym:AUVHeave-v0"
STEPS = 160  # AUVHeave-v0's TimeLimit


def recipe(name: str) -> str:
    """The code block after ``<!-- recipe: NAME -->`` on the page."""
    match = re.search(rf"<!-- recipe: {re.escape(name)} -->\n```\w*\n(.*?)```", PAGE.read_text(), re.S)
    assert match, f"no recipe {name!r} in {PAGE.name}"
    return match.group(1)


def run(code: str, namespace: dict | None = None) -> tuple[dict, str]:
    """Execute ``code`` in ``namespace``; returns it and what the code printed."""
    namespace = {"__name__": "__recipe__"} if namespace is None else namespace
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        exec(compile(code, str(PAGE), "exec"), namespace)
    return namespace, out.getvalue()


def episode_return(env, actions) -> float:
    """The return of the episode ``env`` has begun, under ``actions`` (steps, action_dim)."""
    total, done, t = 0.0, False, 0
    while not done:
        _, reward, terminated, truncated, _ = env.step(actions[t])
        total, done, t = total + reward, terminated or truncated, t + 1
    return total


def plain_returns(seeds, actions) -> list[float]:
    """Each seed's episode return on a plain env under its own actions (seeds, steps, action_dim)."""
    returns = []
    for seed, own in zip(seeds, actions, strict=True):
        env = gym.make("AUVHeave-v0")
        env.reset(seed=seed)
        returns.append(episode_return(env, own))
    return returns


# --------------------------------------------------------------------------- CleanRL


def cleanrl_env(gamma=0.99):
    """ppo_continuous_action.py's wrapper stack (as its make_env orders it) with the page's edit 1."""
    env = gym.make(ENV)
    env = gym.wrappers.FlattenObservation(env)
    env = gym.wrappers.RecordEpisodeStatistics(env)
    env = gym.wrappers.ClipAction(env)
    env = gym.wrappers.NormalizeObservation(env)
    env = run(recipe("cleanrl-observation"), {"gym": gym, "np": np, "env": env})[0]["env"]
    env = gym.wrappers.NormalizeReward(env, gamma=gamma)
    return gym.wrappers.TransformReward(env, lambda reward: np.clip(reward, -10, 10))


def test_cleanrl_transform_observation_needs_its_space_under_gymnasium_1():
    with pytest.raises(TypeError, match="observation_space"):
        gym.wrappers.TransformObservation(gym.make(ENV), lambda obs: np.clip(obs, -10, 10))
    env = cleanrl_env()
    obs, _ = env.reset(seed=0)
    assert env.observation_space.contains(obs) and np.all(np.abs(obs) <= 10)


@pytest.mark.parametrize("mode", ["next_step", "same_step"])
def test_cleanrl_reads_each_episodes_return(mode):
    """In a SyncVectorEnv of two, the default (NEXT_STEP) gives no final_info and the page's edited loop
    prints each episode's return from infos["episode"]; SAME_STEP gives them in final_info. Either way
    they are the raw returns (RecordEpisodeStatistics sits inside the reward normalisation)."""
    actions = np.random.default_rng(0).uniform(-1, 1, size=(STEPS, 2, 6)).astype(np.float32)
    envs = gym.vector.SyncVectorEnv([cleanrl_env, cleanrl_env], autoreset_mode=gym.vector.AutoresetMode[mode.upper()])
    envs.reset(seed=1)
    printed = []
    for global_step, action in enumerate(actions, 1):
        *_, infos = envs.step(action)
        if mode == "next_step":
            assert "final_info" not in infos  # what the old loop reads: it would print nothing
            printed += run(recipe("cleanrl-returns"), {"infos": infos, "global_step": global_step})[1].splitlines()
        elif "final_info" in infos:
            final = infos["final_info"]
            printed += [f"episodic_return={r}" for r in final["episode"]["r"][final["_episode"]]]
    returns = [float(line.rsplit("=", 1)[1]) for line in printed]
    expected = plain_returns([1, 2], actions.transpose(1, 0, 2))
    assert returns == pytest.approx(expected, rel=1e-12)


# --------------------------------------------------------------------------- skrl


def test_every_vector_env_class_names_gymnasiums_vector_env_as_a_direct_base():
    """What skrl's wrap_env reads (only the direct bases of the env's class)."""
    for env_id in ENVS:
        assert gym.vector.VectorEnv in vector_env_class(env_id).__bases__, env_id


def _skrl():
    return pytest.importorskip("skrl", reason="skrl is not installed (the test extra installs it): recipe unchecked")


def test_skrl_wrap_env_detects_the_single_and_the_vector_env():
    _skrl()
    from skrl.envs.wrappers.torch import wrap_env
    from skrl.envs.wrappers.torch.gymnasium_envs import GymnasiumWrapper

    vector = wrap_env(gym.make_vec("AUVHeave-v0", num_envs=3))
    single = wrap_env(gym.make("AUVHeave-v0"))
    assert isinstance(vector, GymnasiumWrapper) and isinstance(single, GymnasiumWrapper)
    assert vector.num_envs == 3 and vector.observation_space.shape == single.observation_space.shape == (34,)


def test_skrl_recipe_runs():
    """The page's skrl block as written, for one rollout of 64 steps and one update."""
    _skrl()
    code = recipe("skrl")
    code, n = re.subn(r"^timesteps = [\d_]+", "timesteps = 64", code, flags=re.M)
    # skrl closes the env at interpreter exit and logs it, after pytest has closed its captured streams.
    code, m = re.subn(r'"headless": True}', '"headless": True, "close_environment_at_exit": False}', code)
    assert n == m == 1
    namespace, _ = run(code)
    memory = namespace["memory"]
    rewards = memory.get_tensor_by_name("rewards")
    assert rewards.shape[:2] == (64, 16) and bool(rewards.abs().sum() > 0)  # the rollout was stored


# --------------------------------------------------------------------------- TorchRL


def test_torchrl_recipe_runs_and_gives_the_single_envs_episode():
    pytest.importorskip("torchrl", reason="TorchRL is not installed (the test extra installs it): recipe unchecked")
    import torch

    namespace, printed = run(recipe("torchrl"))
    episode = namespace["episode"]
    assert episode.batch_size == (STEPS,) and bool(episode["next", "done"][-1])
    assert "torch.Size([4, 10])" in printed

    # The same env and seed under zero actions: TorchRL's set_seed resets with the seed, its rollout
    # resets once more (the next episode of that seed's stream).
    env = namespace["env"]
    env.set_seed(3)
    zero = env.rollout(max_steps=1000, policy=lambda td: td.set("action", torch.zeros(6)))
    plain = gym.make("AUVHeave-v0")
    plain.reset(seed=3)
    obs, _ = plain.reset()
    np.testing.assert_array_equal(zero["observation"][0].numpy(), obs)
    expected = episode_return(plain, np.zeros((STEPS, 6), np.float32))
    # TorchRL keeps each reward as float32: 160 of them agree to 1e-6 relative.
    assert zero["next", "reward"].double().sum().item() == pytest.approx(expected, rel=1e-6)
