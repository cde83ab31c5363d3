"""The auv-gym command line: a smoke train, evaluation, comparison, and one-line errors."""

import json
import subprocess
import sys

import numpy as np
import pytest

from baselines.cli import main
from baselines.harness.evaluation import aggregate, cvar, run_episodes
from baselines.policies import GeometricController


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    out = tmp_path_factory.mktemp("run") / "ppo"
    rc = main(["train", "--algo", "ppo", "--env", "AUVHeave-v0", "--timesteps", "2048", "--n-envs", "4",
               "--out", str(out), "--no-progress"])  # fmt: skip
    assert rc == 0
    return out


def test_train_writes_the_run_folder(trained):
    for name in ("model.zip", "vecnormalize.pkl", "config.json", "best_model.zip", "evaluations.npz"):
        assert (trained / name).exists(), name
    config = json.loads((trained / "config.json").read_text())
    assert config["timesteps"] == 2048 and config["env"] == "AUVHeave-v0"
    assert {"command", "versions", "machine", "seeds"} <= set(config["provenance"])


def test_evaluate_is_deterministic(trained, tmp_path, capsys):
    files = [tmp_path / "a.json", tmp_path / "b.json"]
    for f in files:
        assert main(["evaluate", "--policy", f"ppo:{trained}", "--env", "AUVHeave-v0", "--episodes", "3",
                     "--json", str(f)]) == 0  # fmt: skip
    a, b = (json.loads(f.read_text()) for f in files)
    assert a["episodes"] == b["episodes"] and a["seeds"] == [1000, 1001, 1002]
    assert "return" in capsys.readouterr().out


def test_compare_writes_table_and_figures(trained, tmp_path):
    rc = main(["compare", "--env", "AUVHeave-v0", "--policies", f"geometric,open-loop,pid,ppo:{trained}",
               "--episodes", "2", "--out", str(tmp_path)])  # fmt: skip
    assert rc == 0
    table = (tmp_path / "AUVHeave-v0_table.md").read_text()
    assert all(name in table for name in ("| geometric |", "| open-loop |", "| pid |", "| ppo/AUVHeave-v0/seed0 |"))
    assert len(list(tmp_path.glob("*.png"))) == 3


@pytest.mark.parametrize(
    "argv, message",
    [
        (["evaluate", "--policy", "nonsense", "--env", "AUVHeave-v0"], "unknown policy 'nonsense'"),
        (["evaluate", "--policy", "geometric", "--env", "AUVMoon-v0"], "unknown environment 'AUVMoon-v0'"),
        (["evaluate", "--policy", "geometric", "--env", "AUVHeave-v0", "--episodes", "0"], "--episodes"),
    ],
)
def test_errors_are_one_line(argv, message, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1 and err.startswith("auv-gym: error:")


def test_missing_and_corrupt_models(tmp_path, capsys):
    assert main(["evaluate", "--policy", f"ppo:{tmp_path / 'none'}", "--env", "AUVHeave-v0"]) == 2
    assert "unknown policy" in capsys.readouterr().err
    (tmp_path / "model.zip").write_bytes(b"not a zip")
    (tmp_path / "config.json").write_text(json.dumps({"algo": "ppo", "env": "AUVHeave-v0"}))
    assert main(["evaluate", "--policy", f"ppo:{tmp_path}", "--env", "AUVHeave-v0"]) == 2
    err = capsys.readouterr().err.strip()
    assert "cannot load model" in err and len(err.splitlines()) == 1


def test_non_positive_timesteps_exit_non_zero():
    for value in ("0", "-5"):
        assert main(["train", "--env", "AUVHeave-v0", "--timesteps", value]) == 2


def test_console_script_help():
    result = subprocess.run([sys.executable, "-m", "baselines.cli", "--help"], capture_output=True, text=True)
    assert result.returncode == 0 and "train" in result.stdout and "compare" in result.stdout


def test_metrics_and_aggregates():
    """The geometric law from thesis-sized random errors on the heave mission: metrics are finite,
    success is judged on the final errors, and the same seeds give the same numbers."""
    policy = GeometricController("heave")
    a = run_episodes(policy, "AUVHeave-v0", [5, 6, 7])
    b = run_episodes(policy, "AUVHeave-v0", [5, 6, 7])
    assert all(np.array_equal(a[k], b[k]) for k in a)
    assert np.all(a["success"] == 1) and np.all(a["terminated"] == 0)
    assert np.all(a["rms_position_error"] > a["final_position_error"])
    summary = aggregate(a)
    assert summary["success_rate"] == 1.0 and summary["episodes"] == 3
    assert cvar([1, 2, 3, 4, 100]) == 100 and cvar(list(range(20)), worst="low") == 0.5


def test_residual_mode_with_zero_action_is_the_geometric_law():
    """Residual PPO starts from the geometric controller: a zero residual reproduces it exactly."""

    class Zero:
        def predict(self, obs, state=None, episode_start=None, deterministic=True):
            return np.zeros((obs.shape[0], 6), np.float32), state

    from auv_gym.control import GeometricGains

    residual = run_episodes(Zero(), "AUVHeave-v0", [1, 2], {"action_mode": "residual", "residual_gains": "thesis"})
    direct = run_episodes(GeometricController("heave", gains=GeometricGains.thesis("heave")), "AUVHeave-v0", [1, 2])
    assert np.allclose(residual["rms_position_error"], direct["rms_position_error"], rtol=1e-4)


def test_pid_integrates_resets_and_clamps():
    import gymnasium as gym

    from baselines.policies.pid import PIDController, PIDGains

    env = gym.make("AUVHeave-v0")
    obs, _ = env.reset(seed=0)
    pid = PIDController.for_env(env, gains=PIDGains(ki_force=1000.0, ki_torque=1000.0))
    _, s1 = pid.predict(obs)
    _, s2 = pid.predict(obs, state=s1)
    assert np.allclose(s2, 2 * s1)  # same error twice: twice the integral
    _, s3 = pid.predict(obs, state=s2, episode_start=np.array([True]))
    assert np.allclose(s3, s1)  # a new episode restarts the integral
    state = s1
    for _ in range(10_000):
        _, state = pid.predict(obs, state=state)
    assert np.all(np.abs(state[:3]) * 1000.0 <= 150 + 1e-9)  # anti-windup: |ki * integral| <= limit
    with pytest.raises(ValueError, match="ki_force"):
        PIDGains(ki_force=-1)


@pytest.mark.parametrize(
    "argv, message",
    [
        (["evaluate", "--env", "AUVHeave-v0", "--policy", "geometric", "--seed", "-1"], "--seed"),
        (["train", "--env", "AUVHeave-v0", "--timesteps", "inf"], "--timesteps"),
        (["quickstart", "--episodes", "0"], "--episodes"),
        (["evaluate", "--env", "AUVHeave-v0", "--policy", "geometric", "--json", "BLOCKER/x.json"], "--json"),
        (["compare", "--env", "AUVHeave-v0", "--policies", "geometric", "--out", "BLOCKER/out"], "--out"),
        (["evaluate", "--env", "AUVHeave-v0", "--policy", "geometric", "--split", "test"], "--split test"),
        (["compare", "--env", "AUVSurge-v0", "--policies", "geometric", "--split", "test"], "--split test"),
        (
            [
                "evaluate",
                "--env",
                "AUVTrack-v0",
                "--policy",
                "geometric",
                "--split",
                "test",
                "--seed",
                "99",
                "--episodes",
                "2",
            ],
            "test episodes in [0, 100)",
        ),  # fmt: skip
    ],
)
def test_cli_errors_come_before_any_work(argv, message, capsys, tmp_path, monkeypatch):
    """Bad arguments and unwritable outputs: one line on stderr, exit 2, and no work done (the
    evaluation harness is never reached, and no file is left behind)."""
    import baselines.harness.evaluation as evaluation

    def fail(*args, **kwargs):
        raise AssertionError("work started before the arguments were checked")

    monkeypatch.setattr(evaluation, "run_episodes", fail)
    blocker = tmp_path / "blocker"  # a file where a folder would have to be (even root cannot write there)
    blocker.write_text("")
    work = tmp_path / "work"
    work.mkdir()
    monkeypatch.chdir(work)
    assert main([a.replace("BLOCKER", str(blocker)) for a in argv]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("auv-gym: error:") and message in err and len(err.splitlines()) == 1
    assert not list(work.iterdir())


def test_output_file_where_a_folder_is_needed(tmp_path, capsys):
    (tmp_path / "taken").write_text("")
    rc = main(["compare", "--env", "AUVHeave-v0", "--policies", "geometric", "--out", str(tmp_path / "taken")])
    assert rc == 2 and "is a file, expected a folder" in capsys.readouterr().err


def test_evaluate_track_test_split_is_reproducible(tmp_path, capsys):
    """AUVTrack-v0's test split: fixed episodes, so two runs give the same numbers, bit for bit."""
    outputs = []
    for k in range(2):
        out = tmp_path / f"track{k}.json"
        argv = ["evaluate", "--env", "AUVTrack-v0", "--policy", "geometric", "--episodes", "2", "--split", "test"]
        assert main(argv + ["--json", str(out)]) == 0
        outputs.append(json.loads(out.read_text()))
        assert "AUVTrack-v0 (test split), 2 episodes" in capsys.readouterr().out
    assert outputs[0]["split"] == "test" and outputs[0]["seeds"] == [0, 1]
    assert outputs[0]["episodes"] == outputs[1]["episodes"]
    train = tmp_path / "train.json"
    assert main(argv[:-2] + ["--json", str(train)]) == 0  # the train split
    assert json.loads(train.read_text())["episodes"]["return"] != outputs[0]["episodes"]["return"]


def test_compare_on_track(tmp_path, capsys):
    out = tmp_path / "cmp"
    rc = main(["compare", "--env", "AUVTrack-v0", "--policies", "geometric,pid", "--episodes", "2", "--split", "test",
               "--out", str(out)])  # fmt: skip
    assert rc == 0
    payload = json.loads((out / "AUVTrack-v0_results.json").read_text())
    assert payload["split"] == "test" and [p["label"] for p in payload["policies"]] == ["geometric", "pid"]
    assert all(len(p["episodes"]["return"]) == 2 for p in payload["policies"])


def test_one_rule_for_the_world_every_command_names():
    """``--disturbances`` and ``--severity`` become env options by one rule (baselines.harness.worlds):
    none and nominal are the nominal world and add no option; a severity other than 1 goes with them."""
    from baselines.harness.worlds import disturbance_options

    assert disturbance_options(None) == disturbance_options("none") == disturbance_options("nominal") == {}
    assert disturbance_options("ocean-train") == {"disturbances": "ocean-train"}
    assert disturbance_options("ocean", 0.5) == {"disturbances": "ocean", "severity": 0.5}
    assert disturbance_options("nominal", 2.0) == {"disturbances": "nominal", "severity": 2.0}  # still nominal
    assert disturbance_options(None, 2.0) == {"severity": 2.0}  # the env refuses it: nothing to scale


def test_none_and_nominal_evaluate_the_nominal_world(tmp_path):
    returns = []
    for world in ([], ["--disturbances", "none"], ["--disturbances", "nominal"], ["--disturbances", "nominal",
                                                                                    "--severity", "2"]):  # fmt: skip
        out = tmp_path / f"{len(returns)}.json"
        argv = ["evaluate", "--env", "AUVHeave-v0", "--policy", "geometric", "--episodes", "2", "--json", str(out)]
        assert main(argv + world) == 0
        returns.append(json.loads(out.read_text())["episodes"]["return"])
    assert all(r == returns[0] for r in returns)


def _subparsers():
    import argparse

    from baselines.cli import build_parser

    (sub,) = [a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction)]
    return sub.choices


def test_every_option_has_help_and_its_default_is_said():
    """Each option of each command says what it does, and where it has a default the help names it."""
    for command, parser in _subparsers().items():
        for action in parser._actions:
            if action.dest == "help":
                continue
            assert action.help, f"{command} {action.option_strings or action.dest} has no help"
            if action.default not in (None, False) and action.option_strings:
                assert "default" in action.help or f"({action.default})" in action.help, (command, action.dest)


def test_top_level_help_is_written_for_users(capsys):
    assert main(["--help"]) == 0
    text = capsys.readouterr().out
    assert "auv-gym quickstart" in text and "AUVTrack-v0" in text and "geometric-integral" in text
    assert "harness" not in text and "dispatcher" not in text  # no developer notes


def test_evaluate_help_names_every_built_in_controller(capsys):
    from baselines.harness.specs import BUILTIN

    assert main(["evaluate", "--help"]) == 0
    text = " ".join(capsys.readouterr().out.split()).replace("- ", "-")  # argparse wraps at hyphens
    assert all(name in text for name in BUILTIN)


def test_an_unsupported_algorithm_is_named(capsys):
    assert main(["evaluate", "--policy", "a2c:runs/x", "--env", "AUVHeave-v0"]) == 2
    err = capsys.readouterr().err.strip()
    assert "unsupported algorithm 'a2c'" in err and "ppo, sac, td3" in err and len(err.splitlines()) == 1


def test_tune_never_writes_into_the_package_by_default():
    from pathlib import Path

    import auv_gym
    from auv_gym.control import TUNED_GAINS_FILE

    default = Path(_subparsers()["tune"].get_default("out"))
    assert not default.is_absolute() and default.parts[0] == "runs"
    assert Path(auv_gym.__file__).parent not in (Path.cwd() / default).resolve().parents
    assert default.resolve() != TUNED_GAINS_FILE.resolve()


def test_the_cli_offers_every_action_mode_the_sweeps_take():
    """The CLI's literal list (kept literal so that --help imports nothing heavy) is the sweeps' modes."""
    from baselines.cli import MODE_CHOICES
    from baselines.harness.sweep_spec import MODES

    assert MODE_CHOICES == MODES
