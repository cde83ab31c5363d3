"""A tune-rl search interrupted part-way resumes where it stopped (baselines/harness/tune_rl.py).

No Ray here: the Tuner run (``_search``) is replaced by a fake that finishes trials through the same
``on_trial_end`` hook the real run's callback calls, and stops early as Ray Tune does on Ctrl-C. The
real callback path is exercised by test_sweep's end-to-end tune-rl test.
"""

import json

import pytest

from baselines import cli
from baselines.harness import tune_rl as tr

ARGS = {"timesteps": 2048, "seeds_per_trial": 2, "duration": 4.0}


def _row(i: int) -> dict:
    return tr._trial_row({"learning_rate": 1e-4 * (i + 1)}, {"val_return": 10.0 + i, "training_iteration": 2,
                                                             "timesteps": 4096, "seed_returns": [9.0 + i, 11.0 + i]},
                         None)  # fmt: skip


@pytest.fixture
def fake_tuner(monkeypatch):
    """Each call finishes ``stop_after[0]`` trials (None: all it was asked for); records what it was given."""
    calls, stop_after = [], [None]
    from baselines.harness import ray_runtime

    monkeypatch.setattr(ray_runtime, "init_ray", lambda *a: False)

    def fake_search(algo, env_id, trials, *args, done=(), on_trial_end):
        calls.append({"trials": trials, "done": [t["config"] for t in done]})
        todo = trials - len(done)
        for i in range(len(done), len(done) + (todo if stop_after[0] is None else stop_after[0])):
            on_trial_end(_row(i))

    monkeypatch.setattr(tr, "_search", fake_search)
    return calls, stop_after


def test_an_interrupted_search_keeps_its_trials_and_a_rerun_runs_only_the_rest(tmp_path, fake_tuner):
    calls, stop_after = fake_tuner
    out = tmp_path / "ppo.yml"
    stop_after[0] = 3
    with pytest.raises(KeyboardInterrupt, match="3 of 5 trials finished"):
        tr.tune_rl("ppo", "AUVHeave-v0", 5, out=out, **ARGS)
    partial = tr.partial_record(out, "AUVHeave-v0")
    kept = json.loads(partial.read_text())
    assert len(kept["trials"]) == 3 and kept["wall_time_s"] >= 0 and not out.exists()
    assert not tr.trials_record(out, "AUVHeave-v0").exists()  # an interrupted search is never "done"

    stop_after[0] = None
    result = tr.tune_rl("ppo", "AUVHeave-v0", 5, out=out, **ARGS)
    assert calls[1] == {"trials": 5, "done": [_row(i)["config"] for i in range(3)]}  # told, not retrained
    record = json.loads(tr.trials_record(out, "AUVHeave-v0").read_text())
    assert [t["config"] for t in record["trials"]] == [_row(i)["config"] for i in range(5)]
    assert record["best"]["learning_rate"] == pytest.approx(5e-4) and result["best_val_return"] == 14.0
    assert record["budget"]["training_runs"] == 10 and record["budget"]["wall_time_s"] >= kept["wall_time_s"]
    assert not partial.exists()


def test_a_partial_record_of_other_settings_is_refused(tmp_path, fake_tuner):
    _, stop_after = fake_tuner
    out = tmp_path / "ppo.yml"
    stop_after[0] = 1
    with pytest.raises(KeyboardInterrupt):
        tr.tune_rl("ppo", "AUVHeave-v0", 5, out=out, **ARGS)
    with pytest.raises(ValueError, match=r"other settings \(timesteps\); rerun it with those settings"):
        tr.tune_rl("ppo", "AUVHeave-v0", 5, out=out, **{**ARGS, "timesteps": 4096})


def test_the_command_says_how_to_resume_and_exits_130(tmp_path, fake_tuner, capsys):
    _, stop_after = fake_tuner
    stop_after[0] = 2
    argv = ["tune-rl", "--algo", "ppo", "--env", "AUVHeave-v0", "--trials", "4", "--timesteps", "2048",
            "--seeds-per-trial", "2", "--duration", "4", "--out", str(tmp_path / "ppo.yml")]  # fmt: skip
    with pytest.raises(SystemExit) as exc:
        cli.main(argv)
    assert exc.value.code == 130
    assert "interrupted: 2 of 4 trials finished" in capsys.readouterr().out
