"""The second edition's equal-budget search plan (baselines/studies/tune_edition2.py): which searches
it runs, what it skips, and the tables it writes from the records (no training here: tune_rl is
replaced by a stub that writes a record, as the real one does at a search's end)."""

import json

import pytest
import yaml

from baselines.harness.tune_rl import first_update, trials_record
from baselines.studies import REPO_ROOT
from baselines.studies import tune_edition2 as plan


@pytest.fixture
def out_dir(tmp_path, monkeypatch):
    monkeypatch.setattr(plan, "OUT_DIR", tmp_path)
    return tmp_path


def _record(algo, mode, env_id, best_lr):
    path = plan.record_path(algo, mode, env_id)
    budget = {"training_runs": 96, "env_steps": 28_800_000, "wall_time_s": 3600.0}
    path.write_text(json.dumps({"best": {"learning_rate": best_lr}, "best_val_return": 140.0, "budget": budget}))


def test_every_mission_gets_its_own_search_at_the_equal_budget():
    searched = {(algo, mode, env_id) for algo, mode, env_id, _ in plan.searches()}
    assert {env_id for *_, env_id in searched} == {"AUVAttitude-v0", "AUVHeave-v0", "AUVSurge-v0", "AUVSurvey-v0"}
    assert ("ppo", "residual", "AUVSurvey-v0") in searched
    assert ("sbx-td3", "direct", "AUVAttitude-v0") in searched
    assert ("sbx-sac", "residual", "AUVHeave-v0") not in searched
    assert (plan.TRIALS, plan.SEEDS_PER_TRIAL) == (32, 3)
    options = {env_id: o for _, _, env_id, o in plan.searches()}
    assert options["AUVAttitude-v0"] == {"duration": 60.0} and options["AUVHeave-v0"] == {}


def test_a_trials_run_is_the_same_fraction_of_every_algorithms_benchmark_run():
    """PPO's 300,000 of the equal-tuning sweep's 1M; SAC's and TD3's of their SBX files' 10-minute budgets.
    Every configuration of the search space makes its first gradient step well before a run ends."""
    sweep = yaml.safe_load((REPO_ROOT / "sweeps/edition2/equal-tuning.yml").read_text())
    assert plan.BENCHMARK_STEPS["ppo"] == sweep["timesteps"]["ppo"]
    for algo in ("sbx-sac", "sbx-td3"):
        entry = yaml.safe_load((REPO_ROOT / f"baselines/hyperparams/{algo}.yml").read_text())["AUVHeave-v0"]
        assert plan.BENCHMARK_STEPS[algo] == entry["n_timesteps"]
        assert first_update(algo, entry["n_envs"]) < plan.RUN_STEPS[algo] / 5
    assert plan.RUN_STEPS == {"ppo": 300_000, "sbx-sac": 75_000, "sbx-td3": 90_000}


def test_an_env_takes_its_missions_entry_and_unsearched_missions_are_left_out(out_dir):
    _record("ppo", "direct", "AUVHeave-v0", 1e-4)
    table = yaml.safe_load(plan.write_table("ppo", "direct").read_text())
    assert set(table) == {"AUVHeave-v0", "AUVHeaveGlobal-v0", "BlueROV2Heave-v0"}
    assert all(entry == {"learning_rate": 1e-4} for entry in table.values())
    _record("ppo", "direct", "AUVSurge-v0", 3e-4)
    table = yaml.safe_load(plan.write_table("ppo", "direct").read_text())
    assert table["AUVTrack-v0"] == table["BlueROV2Surge-v0"] == {"learning_rate": 3e-4}


def test_main_runs_only_what_is_selected_and_not_done(out_dir, monkeypatch, capsys):
    calls = []

    def fake_tune_rl(algo, env_id, trials, *, action_mode, seeds_per_trial, duration, **kwargs):
        calls.append((algo, action_mode, env_id, trials, seeds_per_trial, duration, kwargs["timesteps"]))
        _record(algo, action_mode, env_id, 1e-4)

    monkeypatch.setattr(plan, "tune_rl", fake_tune_rl)
    _record("ppo", "direct", "AUVHeave-v0", 1e-4)  # done: skipped
    plan.main(["--only", "ppo", "--mode", "direct"])
    assert calls == [("ppo", "direct", env_id, 32, 3, duration, 300_000) for env_id, duration in
                     (("AUVAttitude-v0", 60.0), ("AUVSurge-v0", None), ("AUVSurvey-v0", None))]  # fmt: skip
    out = capsys.readouterr().out
    assert "ppo on AUVHeave-v0: done, best validation return 140.0; 96 runs, 28,800,000 env steps, 60 min" in out
    assert "ppo-residual on AUVHeave-v0: to run" in out
    assert set(yaml.safe_load((out_dir / "ppo.yml").read_text())) >= {"AUVAttitude-v0", "AUVSurvey-v0"}
    calls.clear()
    plan.main(["--only", "sbx-sac", "--env", "AUVSurge-v0"])
    assert calls == [("sbx-sac", "direct", "AUVSurge-v0", 32, 3, None, 75_000)]
    assert "sbx-td3 on AUVAttitude-v0: to run" in capsys.readouterr().out


def test_rescore_runs_on_finished_searches_only_and_writes_the_rescored_table(out_dir, monkeypatch, capsys):
    calls = []

    def fake_rescore(record, base, *, top, timesteps, workers, echo):
        calls.append((record.name, top, timesteps, workers, base["n_envs"]))
        plan.rescore_record(record).write_text(json.dumps({
            "settings": {"timesteps": timesteps}, "best": {"learning_rate": 5e-4}, "chosen_rank": 2,
            "best_score": 150.0, "runs": [], "budget": {"wall_time_s": 600.0}}))  # fmt: skip

    monkeypatch.setattr(plan, "rescore", fake_rescore)
    monkeypatch.setattr(plan, "tune_rl", lambda *a, **k: pytest.fail("--rescore must not search"))
    _record("ppo", "direct", "AUVHeave-v0", 1e-4)
    plan.main(["--rescore", "--only", "ppo", "--max-concurrent", "2"])
    assert calls == [("ppo_AUVHeave-v0_trials.json", plan.RESCORE_TOP, 1_000_000, 2, 16)]
    table = yaml.safe_load((out_dir / "ppo-rescored.yml").read_text())
    assert table["AUVHeaveGlobal-v0"] == {"learning_rate": 5e-4} and "AUVSurge-v0" not in table
    assert not (out_dir / "ppo.yml").exists()  # the search's table is not rewritten by a rescore
    assert ("rescored at 1,000,000 steps: trial ranked 2 chosen, 150.0, 10 min wall") in capsys.readouterr().out


def test_another_tuning_world_trains_there_and_keeps_its_records_apart(out_dir, monkeypatch, capsys):
    """``--world ocean-train``: every trial trains in that world (tune_rl's ``disturbances``), its record and
    tables go to their own folder, and the nominal world's records neither count as done there nor change."""
    worlds = []

    def fake_tune_rl(algo, env_id, trials, *, action_mode, disturbances, out, **kwargs):
        worlds.append((env_id, disturbances, out.parent.name))
        out.parent.mkdir(parents=True, exist_ok=True)
        budget = {"training_runs": 96, "env_steps": 28_800_000, "wall_time_s": 60.0}
        record = {"best": {"learning_rate": 2e-4}, "best_val_return": 90.0, "budget": budget}
        trials_record(out, env_id).write_text(json.dumps(record))  # where the real search writes it: beside out

    monkeypatch.setattr(plan, "tune_rl", fake_tune_rl)
    _record("ppo", "direct", "AUVHeave-v0", 1e-4)  # the nominal world's search: not this world's
    plan.main(["--world", "ocean-train", "--only", "ppo", "--mode", "direct", "--env", "AUVHeave-v0"])
    assert worlds == [("AUVHeave-v0", "ocean-train", "ocean-train")]
    table = (out_dir / "ocean-train" / "ppo.yml").read_text()
    assert "trained and scored in the ocean-train world" in table
    assert yaml.safe_load(table)["AUVHeave-v0"] == {"learning_rate": 2e-4}
    assert "ppo on AUVHeave-v0: done, best validation return 90.0" in capsys.readouterr().out
    assert json.loads(plan.record_path("ppo", "direct", "AUVHeave-v0").read_text())["best_val_return"] == 140.0
    worlds.clear()
    plan.main(["--only", "ppo", "--mode", "direct", "--env", "AUVSurge-v0"])  # the default world: no disturbances
    assert worlds == [("AUVSurge-v0", None, out_dir.name)]
    assert "trained and scored in" not in (out_dir / "ppo.yml").read_text()  # the nominal table's header as before
    rescored = []

    def fake_rescore(record, base, *, top, timesteps, workers, echo):
        rescored.append(record)
        done = {"settings": {"timesteps": timesteps}, "chosen_rank": 1, "best": {"learning_rate": 7e-4},
                "best_score": 95.0, "runs": [], "budget": {"wall_time_s": 60.0}}  # fmt: skip
        plan.rescore_record(record).write_text(json.dumps(done))

    monkeypatch.setattr(plan, "rescore", fake_rescore)
    plan.main(["--rescore", "--world", "ocean-train", "--only", "ppo", "--mode", "direct"])
    assert rescored == [plan.record_path("ppo", "direct", "AUVHeave-v0", "ocean-train")]  # that world's search only
    table = yaml.safe_load((out_dir / "ocean-train" / "ppo-rescored.yml").read_text())
    assert table["AUVHeave-v0"] == {"learning_rate": 7e-4} and not (out_dir / "ppo-rescored.yml").exists()
    with pytest.raises(ValueError, match="--world: unknown tuning world 'ocean'"):
        plan.out_dir("ocean")
