"""SAC and TD3 on SBX (stable-baselines3 in JAX, ``sbx-rl``): a tiny training run of each through the harness
saves the usual run folder, which loads back through the policy specs (``sbx-sac:PATH``) and evaluates
deterministically. Skipped where sbx-rl is not installed (``pip install 'auv-gym[sbx]'``)."""

import numpy as np
import pytest
import yaml

pytest.importorskip("sbx")

from baselines.harness.evaluation import run_episodes  # noqa: E402
from baselines.harness.specs import resolve  # noqa: E402
from baselines.harness.training import load_hyperparams, model_kwargs, shipped_hyperparams, train  # noqa: E402
from baselines.policies.rl import ALGOS, SBX_ALGOS, TrainedPolicy, algo_class, base_algo  # noqa: E402

ENV = "AUVHeave-v0"
SEEDS = [1000, 1001]
TINY = {"learning_starts": 64, "batch_size": 32, "buffer_size": 2000, "train_freq": 4, "gradient_steps": 2,
        "policy_kwargs": "dict(net_arch=[16, 16])"}  # fmt: skip
"""Small enough to train in seconds (two envs: UTD 2 / 8 = 0.25); the shipped entry otherwise."""


@pytest.fixture(scope="module", params=sorted(SBX_ALGOS))
def run(request, tmp_path_factory):
    """(algo, run folder, config) of a 300-step training run of an SBX algorithm on AUVHeave-v0."""
    algo = request.param
    root = tmp_path_factory.mktemp(algo)
    conf = root / f"{algo}.yml"
    conf.write_text(yaml.safe_dump({ENV: {**load_hyperparams(algo, ENV), **TINY}}))
    config = train(algo, ENV, 300, 0, 2, root / "run", hyperparams=str(conf), progress_bar=False, n_evals=2,
                   eval_episodes=2, progress=None)  # fmt: skip
    return algo, root / "run", config


def test_the_names_and_classes():
    import sbx

    assert set(SBX_ALGOS) <= set(ALGOS) and isinstance(ALGOS, tuple)
    assert algo_class("sbx-sac") is sbx.SAC and algo_class("sbx-td3") is sbx.TD3
    assert base_algo("sbx-sac") == "sac" and base_algo("td3") == "td3"
    with pytest.raises(ValueError, match="unknown algorithm 'sbx-ppo'"):
        algo_class("sbx-ppo")


def test_every_env_of_the_sb3_files_has_an_sbx_entry_at_utd_at_least_half():
    """Update-to-data = gradient_steps / (n_envs * train_freq) >= 0.5 in every shipped SBX entry (issue 27)."""
    for algo in SBX_ALGOS:
        table = yaml.safe_load(shipped_hyperparams(algo))
        sb3 = yaml.safe_load(shipped_hyperparams(base_algo(algo)))
        assert set(table) == set(sb3), algo
        for env, hp in table.items():
            assert hp["gradient_steps"] / (hp["n_envs"] * hp["train_freq"]) >= 0.5, (algo, env)
            assert hp["buffer_size"] >= hp["n_timesteps"], (algo, env)  # the budget's data all kept


def test_tune_rl_searches_sb3s_space_for_sbx():
    """An SBX search draws SB3's algorithm's space (SAC: the entropy coefficient's start, not TD3's noise)."""
    pytest.importorskip("ray")
    from baselines.harness.tune_rl import search_space

    for algo in SBX_ALGOS:
        assert set(search_space(algo)) == set(search_space(base_algo(algo))), algo
    assert "ent_coef" in search_space("sbx-sac") and "noise_std" in search_space("sbx-td3")


def test_torch_activation_names_become_flax_functions():
    import flax.linen as fnn

    kwargs = model_kwargs({"policy_kwargs": "dict(net_arch=[8], activation_fn=nn.Tanh)"}, 6, "sbx-sac")
    assert kwargs["policy_kwargs"]["activation_fn"] is fnn.tanh
    from torch import nn

    assert model_kwargs({"policy_kwargs": "dict(activation_fn=nn.Tanh)"}, 6, "sac")["policy_kwargs"] == {
        "activation_fn": nn.Tanh
    }


@pytest.mark.slow  # the run: about 45 s of CPU for both algorithms (JIT compiles)
def test_a_run_saves_the_usual_folder(run):
    algo, folder, config = run
    assert config["algo"] == algo and config["timesteps"] >= 300
    for name in ("model.zip", "vecnormalize.pkl", "best_model.zip", "best_vecnormalize.pkl", "config.json"):
        assert (folder / name).is_file(), name
    assert sorted((folder / "checkpoints").glob("rl_model_*_steps.zip"))


@pytest.mark.slow  # the run: about 45 s of CPU for both algorithms (JIT compiles)
def test_the_run_loads_through_the_spec_and_evaluates_deterministically(run):
    """``sbx-sac:PATH`` loads the SBX model with its normalisation; two evaluations of the same seeds give the
    same returns bit for bit (deterministic actions: the mean action, no sampled noise)."""
    algo, folder, _ = run
    spec = resolve(f"{algo}:{folder}", ENV)
    (policy,) = spec.policies
    assert isinstance(policy.model, algo_class(algo)) and policy.obs_rms is not None
    first, second = (run_episodes(policy, ENV, SEEDS)["return"] for _ in range(2))
    assert np.all(np.isfinite(first)) and np.array_equal(first, second)
    obs = np.random.default_rng(0).normal(size=(8, *policy.model.observation_space.shape)).astype(np.float32)
    action, _ = policy.predict(obs)
    assert action.shape == (8, 6) and np.all(np.abs(action) <= 1.0)
    np.testing.assert_array_equal(action, policy.predict(obs)[0])  # deterministic: equal, not close


@pytest.mark.slow  # the run: about 45 s of CPU for both algorithms (JIT compiles)
def test_checkpoints_and_the_best_model_load_too(run):
    algo, folder, _ = run
    checkpoint = sorted((folder / "checkpoints").glob("rl_model_*_steps.zip"))[-1]
    for path in (checkpoint, folder / "best_model.zip"):
        agent = TrainedPolicy(path, algo=algo)
        assert agent.algo == algo and agent.obs_rms is not None


@pytest.mark.slow  # the run: about 45 s of CPU for both algorithms (JIT compiles)
def test_the_wrong_library_is_refused(run):
    """A run records its algorithm: an SBX run named as SB3's (``sac:PATH``) is refused, not misloaded."""
    algo, folder, _ = run
    with pytest.raises(ValueError, match=f"is a {algo} model, not {base_algo(algo)}"):
        resolve(f"{base_algo(algo)}:{folder}", ENV)
