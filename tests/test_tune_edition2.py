"""The second edition's equal-budget search plan (baselines/studies/tune_edition2.py): which searches
it runs, what it skips, and the tables it writes from the records (no training here: tune_rl is
replaced by a stub that writes a record, as the real one does at a search's end)."""

import json

import pytest
import yaml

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
    assert (plan.TRIALS, plan.SEEDS_PER_TRIAL) == (32, 3)
    options = {env_id: o for _, _, env_id, o in plan.searches()}
    assert options["AUVAttitude-v0"] == {"duration": 60.0} and options["AUVHeave-v0"] == {}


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
