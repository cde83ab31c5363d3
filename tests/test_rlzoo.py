"""The rl-zoo3 round trip: an agent trained by ``python -m rl_zoo3.train`` on the shipped hyperparameters is
evaluated by ``auv-gym evaluate`` exactly as rl-zoo3's own loading path plays it, ``rl_zoo3.enjoy`` replays
it, and ``rl_zoo3.train -optimize`` runs. Skipped where rl-zoo3 is not installed (the ``test`` extra
installs it)."""

import collections
import json
import re
import shutil
import subprocess
import sys

import numpy as np
import pytest
import yaml

pytest.importorskip("rl_zoo3")

from baselines.cli import main  # noqa: E402
from baselines.harness.specs import resolve  # noqa: E402
from baselines.policies.rl import TrainedPolicy  # noqa: E402

ENV = "AUVHeave-v0"
ZOO = [sys.executable, "-m"]
# One thread per process: the test machines have few cores, shared with other work.
COMMON = ["--algo", "ppo", "--env", ENV, "--gym-packages", "auv_gym", "--num-threads", "1"]


def _zoo(args, cwd, timeout=300):
    result = subprocess.run(ZOO + args, cwd=cwd, capture_output=True, text=True, timeout=timeout)
    assert result.returncode == 0, result.stdout[-2000:] + result.stderr[-4000:]
    return result.stdout


@pytest.fixture(scope="module")
def zoo(tmp_path_factory):
    """A 2048-step PPO run of rl_zoo3.train (4 envs: two rollouts of 256 steps each) on the shipped
    hyperparameters, as the README's recipe writes it: returns (its work folder, its run folder)."""
    work = tmp_path_factory.mktemp("zoo")
    assert main(["hyperparams", "ppo", "--out", str(work / "ppo.yml")]) == 0
    _zoo(["rl_zoo3.train", *COMMON, "-n", "2048", "--conf-file", "ppo.yml", "-params", "n_envs:4", "-f", "logs",
          "--eval-freq", "1024", "--eval-episodes", "2", "--seed", "0"], work)  # fmt: skip
    run = work / "logs" / "ppo" / f"{ENV}_1"
    return work, run


def test_the_run_folder_has_rl_zoos_layout(zoo):
    _, run = zoo
    for name in (f"{ENV}.zip", "best_model.zip", f"{ENV}/config.yml", f"{ENV}/args.yml", f"{ENV}/vecnormalize.pkl"):
        assert (run / name).is_file(), name


def test_evaluate_plays_the_agent_as_rl_zoo_does(zoo, tmp_path, capsys):
    """``auv-gym evaluate`` on the run folder gives, seed by seed, the returns of rl-zoo3's own loading
    path (create_test_env with the saved VecNormalize, the model's deterministic predict) on gym.make."""
    from rl_zoo3.utils import ALGOS, create_test_env, get_saved_hyperparams

    _, run = zoo
    out = tmp_path / "eval.json"
    assert main(["evaluate", "--policy", str(run), "--env", ENV, "--episodes", "2", "--json", str(out)]) == 0
    assert f"ppo:{ENV}_1 on {ENV}" in capsys.readouterr().out
    result = json.loads(out.read_text())
    hyperparams, stats_path = get_saved_hyperparams(str(run / ENV), test_mode=True)
    model = ALGOS["ppo"].load(str(run / f"{ENV}.zip"), device="cpu")
    for seed, expected in zip(result["episodes"]["seed"], result["episodes"]["return"], strict=True):
        env = create_test_env(ENV, n_envs=1, stats_path=stats_path, seed=seed, log_dir=None, should_render=False,
                              hyperparams=hyperparams, env_kwargs={})  # fmt: skip
        obs, total, done = env.reset(), 0.0, False
        while not done:
            action, _ = model.predict(obs, deterministic=True)
            obs, reward, dones, _ = env.step(action)
            total, done = total + float(reward[0]), bool(dones[0])
        env.close()
        # DummyVecEnv stores each reward as float32 (relative 6e-8): 160 of them agree to 1e-5 relative.
        assert total == pytest.approx(expected, rel=1e-5), seed


def test_predictions_match_the_saved_normalisation(zoo):
    """TrainedPolicy's actions on raw observations equal the model's on VecNormalize's own normalisation."""
    import gymnasium as gym
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    _, run = zoo
    policy = TrainedPolicy(run)
    assert (policy.algo, policy.env, policy.source, policy.env_options) == ("ppo", ENV, "rl-zoo3", {})
    vecnorm = VecNormalize.load(str(run / ENV / "vecnormalize.pkl"), DummyVecEnv([lambda: gym.make(ENV)]))
    env = gym.make(ENV)
    obs, _ = env.reset(seed=3)
    batch = [obs]
    for _ in range(30):
        obs, *_ = env.step(env.action_space.sample())
        batch.append(obs)
    batch = np.array(batch)
    ours, _ = policy.predict(batch)
    theirs, _ = policy.model.predict(vecnorm.normalize_obs(batch), deterministic=True)
    assert np.array_equal(ours, theirs)


def test_specs_label_and_check_zoo_runs(zoo):
    work, run = zoo
    assert resolve(str(run), ENV).label == f"ppo:{ENV}_1"
    assert resolve(f"ppo:{run}/best_model.zip", ENV).label == f"ppo:{ENV}_1/best_model"
    pooled = resolve(f"ppo:{work}/logs/ppo/{ENV}_*", ENV)
    assert pooled.label == f"ppo:ppo/{ENV}_*" and len(pooled.policies) == 1
    with pytest.raises(ValueError, match="is a ppo model, not sac"):
        resolve(f"sac:{run}", ENV)
    with pytest.raises(ValueError, match=f"trained on {ENV}, not AUVSurge-v0"):
        resolve(str(run), "AUVSurge-v0")


def _rewrite(path, **changes):
    """Edit an rl-zoo3 config.yml/args.yml as rl-zoo3 writes them (a YAML dump of an OrderedDict)."""
    from baselines.policies.rl import _read_yaml

    data = {**_read_yaml(path), **changes}
    path.write_text(yaml.dump(collections.OrderedDict(data)))


def test_zoo_configurations(zoo, tmp_path):
    """What TrainedPolicy reads from an rl-zoo3 run: normalize entries (string form too), env_kwargs,
    the algorithm from args.yml or the folder, and what it refuses, each with a message naming it."""
    _, run = zoo
    copy = tmp_path / "ppo" / f"{ENV}_7"
    shutil.copytree(run, copy)
    params = copy / ENV
    assert "!!python/object/apply:collections.OrderedDict" in (params / "config.yml").read_text()
    assert TrainedPolicy(copy).obs_rms is not None

    _rewrite(params / "config.yml", normalize="dict(norm_obs=False, norm_reward=True)")
    assert TrainedPolicy(copy).obs_rms is None
    _rewrite(params / "config.yml", normalize="__import__('os').getcwd()")
    with pytest.raises(ValueError, match=r"normalize .*the call __import__"):
        TrainedPolicy(copy)
    _rewrite(params / "config.yml", normalize=True, env_wrapper="sb3_contrib.common.wrappers.TimeFeatureWrapper")
    with pytest.raises(ValueError, match="env_wrapper"):
        TrainedPolicy(copy)
    _rewrite(params / "config.yml", env_wrapper=None)
    _rewrite(params / "args.yml", env_kwargs={"action_mode": "residual", "render_mode": None})
    assert TrainedPolicy(copy).env_options == {"action_mode": "residual"}
    _rewrite(params / "args.yml", env_kwargs={"mission": "surge"})
    with pytest.raises(ValueError, match=r"unknown env options \['mission'\]"):
        TrainedPolicy(copy)

    # Without args.yml the algorithm comes from logs/ALGO/, or from the spec outside such a folder.
    (params / "args.yml").unlink()
    assert TrainedPolicy(copy).algo == "ppo"
    bare = tmp_path / "elsewhere"
    shutil.copytree(copy, bare)
    with pytest.raises(ValueError, match="no args.yml names its algorithm"):
        TrainedPolicy(bare)
    assert TrainedPolicy(bare, algo="ppo").algo == "ppo"
    (bare / f"{ENV}.zip").unlink()
    assert TrainedPolicy(bare, algo="ppo").model_file.name == "best_model.zip"  # the final model, else the best


@pytest.mark.slow
def test_enjoy_replays_the_run(zoo):
    """``rl_zoo3.enjoy`` (it needs ``requests``, which rl-zoo3 does not declare) replays the agent; its
    episode on seed 1000 has the return ``auv-gym evaluate`` reports for that seed."""
    work, run = zoo
    stdout = _zoo(["rl_zoo3.enjoy", *COMMON, "-f", "logs", "--exp-id", "1", "-n", "160", "--no-render",
                   "--deterministic", "--seed", "1000"], work)  # fmt: skip
    replayed = float(re.search(r"Episode Reward: (-?[\d.]+)", stdout).group(1))
    ours = TrainedPolicy(run)
    from baselines.harness.evaluation import run_episodes

    # enjoy prints 2 decimals: agreement to the rounding (plus float32 reward sums) is all it can show.
    assert replayed == pytest.approx(run_episodes(ours, ENV, [1000])["return"][0], abs=0.006)


@pytest.mark.slow
def test_record_video_runs_as_the_other_libraries_page_says(zoo):
    """rl_zoo3.record_video has no --gym-packages: docs/other_libraries.md imports auv_gym, then runs
    rl-zoo3's module with the same arguments. That command, as the page writes it (fewer steps), writes
    the video."""
    pytest.importorskip("moviepy")
    from pathlib import Path

    work, _ = zoo
    page = (Path(__file__).resolve().parent.parent / "docs" / "other_libraries.md").read_text()
    command = re.search(r'^python -c "(import auv_gym.*?)" \\\n\s+(--algo .*)$', page, re.M)
    code, args = command.group(1), command.group(2).replace("-n 160", "-n 20").split()
    assert "--deterministic" in args and "-o" in args
    result = subprocess.run([sys.executable, "-c", code, *args], cwd=work, capture_output=True, text=True,
                            timeout=300)  # fmt: skip
    assert result.returncode == 0, result.stdout[-2000:] + result.stderr[-4000:]
    assert (work / "videos" / f"final-model-ppo-{ENV}-step-0-to-step-20.mp4").stat().st_size > 0


@pytest.mark.slow
def test_optimize_runs_two_trials(zoo):
    """``rl_zoo3.train -optimize`` (its report needs ``pandas``, which rl-zoo3 does not declare) runs two
    trials and writes its report. Random sampler with seed 36: its two draws are cheap trials (one
    epoch per update); other seeds may draw batch size 4 with 20 epochs, minutes on a loaded machine."""
    work, _ = zoo
    _zoo(["rl_zoo3.train", *COMMON, "-n", "2048", "--conf-file", "ppo.yml", "-params", "n_envs:4", "-f", "opt",
          "-optimize", "--n-trials", "2", "--sampler", "random", "--pruner", "none", "--n-evaluations", "1",
          "--eval-episodes", "2", "--seed", "36"], work)  # fmt: skip
    (report,) = (work / "opt" / "ppo").glob("report_*.csv")
    lines = report.read_text().strip().splitlines()
    assert len(lines) == 3 and all("COMPLETE" in line for line in lines[1:])
