"""The rescore of a tune-rl search (baselines/harness/rescore_rl.py): its best trials trained again at
the full run length and chosen on that score. Stand-in runs check the choice, the budget and the
part-way resumption, worker processes included; one real tiny training checks score_run."""

import json

import pytest

from baselines.harness import rescore_rl as rr
from baselines.harness.training import load_hyperparams
from baselines.harness.tune_rl import to_entry

BASE = load_hyperparams("ppo", "AUVHeave-v0")
CONFIGS = [{"learning_rate": lr, "n_steps": 64, "batch_size": 128} for lr in (1e-4, 2e-4, 3e-4, 4e-4)]
SEARCH_SCORES = [120.0, 141.0, 135.0, 90.0]  # ranks: 2nd config first, then 3rd, 1st, 4th


def _search_record(path, seeds_per_trial=3):
    trials = [{"config": c, "val_return": v, "error": None, "reports": seeds_per_trial}
              for c, v in zip(CONFIGS, SEARCH_SCORES, strict=True)]  # fmt: skip
    trials.append({"config": {"learning_rate": 1e-3}, "val_return": None, "error": "crashed", "reports": 0})
    record = {"algo": "ppo", "env": "AUVHeave-v0", "env_options": {}, "train_seed": 0,
              "validation_seeds": [500, 501], "best": to_entry("ppo", BASE, CONFIGS[1]),
              "budget": {"seeds_per_trial": seeds_per_trial, "reports_per_trial": seeds_per_trial},
              "trials": trials}  # fmt: skip
    path.write_text(json.dumps(record))
    return path


def _fake_run(calls):
    """Full-length scores: the search's third-ranked trial (lr 1e-4) is best at the full length."""

    def run(algo, env_id, entry, timesteps, seed, env_options, val_seeds):
        calls.append((entry["learning_rate"], seed, timesteps))
        score = {1e-4: 150.0, 2e-4: 140.0, 3e-4: 130.0}[entry["learning_rate"]] + seed / 100
        return {"val_return": score, "val_rms_position_error": 0.1, "timesteps": timesteps, "seconds": 1.0}

    return run


def test_the_best_at_full_length_is_chosen_and_the_budget_counted(tmp_path):
    source = _search_record(tmp_path / "ppo_AUVHeave-v0_trials.json")
    calls = []
    record = rr.rescore(source, BASE, top=3, timesteps=1000, run=_fake_run(calls), echo=lambda line: None)
    assert sorted({lr for lr, _, _ in calls}) == [1e-4, 2e-4, 3e-4]  # the top 3, not the 4th or the crashed one
    assert sorted({seed for _, seed, _ in calls}) == [0, 100, 200] and len(calls) == 9
    assert [c["rank"] for c in record["candidates"]] == [1, 2, 3]
    assert record["chosen_rank"] == 3 and record["best_score"] == pytest.approx(151.0)
    assert record["best"] == to_entry("ppo", BASE, CONFIGS[0])
    assert record["budget"]["training_runs"] == 9 and record["budget"]["env_steps"] == 9000
    assert json.loads(rr.rescore_record(source).read_text()) == record
    assert rr.rescore_record(source).name == "ppo_AUVHeave-v0_rescore.json"
    again = []  # finished: returned as recorded, nothing trained
    assert rr.rescore(source, BASE, top=3, timesteps=1000, run=_fake_run(again), echo=lambda line: None) == record
    assert again == []


def test_an_interrupted_rescore_resumes_with_the_runs_it_kept(tmp_path):
    source = _search_record(tmp_path / "ppo_AUVHeave-v0_trials.json")
    calls, fake = [], None

    def interrupted(*args):
        if len(calls) == 4:
            raise KeyboardInterrupt
        return fake(*args)

    fake = _fake_run(calls)
    with pytest.raises(KeyboardInterrupt):
        rr.rescore(source, BASE, top=3, timesteps=1000, run=interrupted, echo=lambda line: None)
    kept = json.loads(rr.rescore_record(source).read_text())
    assert len(kept["runs"]) == 4 and "best" not in kept
    rest = []
    record = rr.rescore(source, BASE, top=3, timesteps=1000, run=_fake_run(rest), echo=lambda line: None)
    assert len(rest) == 5 and not set(rest) & set(calls[:4])
    assert record["chosen_rank"] == 3 and record["budget"]["training_runs"] == 9


def test_trials_stopped_early_are_not_candidates_as_the_search_did_not_choose_them():
    record = {"budget": {"reports_per_trial": 5}, "trials": [
        {"config": {"a": 1}, "val_return": 150.0, "error": None, "reports": 2},  # ASHA-stopped, scored early
        {"config": {"a": 2}, "val_return": 120.0, "error": None, "reports": 5},
        {"config": {"a": 3}, "val_return": 130.0, "error": None, "reports": 5}]}  # fmt: skip
    assert [c["config"]["a"] for c in rr.candidates(record, 3)] == [3, 2]


def test_other_settings_and_another_base_are_refused(tmp_path):
    source = _search_record(tmp_path / "ppo_AUVHeave-v0_trials.json")
    calls = []

    def stop_after_one(*args):
        if calls:
            raise KeyboardInterrupt
        return _fake_run(calls)(*args)

    with pytest.raises(KeyboardInterrupt):
        rr.rescore(source, BASE, top=3, timesteps=1000, run=stop_after_one, echo=lambda line: None)
    with pytest.raises(ValueError, match=r"other settings \(timesteps, top\)"):
        rr.rescore(source, BASE, top=2, timesteps=2000, run=_fake_run([]), echo=lambda line: None)
    with pytest.raises(ValueError, match="base: not the entry the search"):
        rr.rescore(source, {**BASE, "gamma": 0.5}, top=3, timesteps=1000, run=_fake_run([]), echo=lambda line: None)
    with pytest.raises(ValueError, match="top must be an integer >= 1"):
        rr.rescore(source, BASE, top=0, timesteps=1000)


def _stand_in_run(algo, env_id, entry, timesteps, seed, env_options, val_seeds):
    """A module-level run (picklable into a worker process): its score says which entry and seed it had."""
    score = 1e6 * entry["learning_rate"] + seed
    return {"val_return": score, "val_rms_position_error": 0.1, "timesteps": timesteps, "seconds": 0.0}


def test_runs_in_worker_processes(tmp_path):
    """workers > 1: the runs go to spawned processes and come back to their candidates."""
    source = _search_record(tmp_path / "ppo_AUVHeave-v0_trials.json", seeds_per_trial=2)
    record = rr.rescore(source, BASE, top=2, timesteps=100, workers=2, run=_stand_in_run, echo=lambda line: None)
    assert [c["seed_returns"] for c in record["candidates"]] == [[200.0, 300.0], [300.0, 400.0]]
    assert record["chosen_rank"] == 2 and record["best"] == to_entry("ppo", BASE, CONFIGS[2])


def test_a_real_run_is_trained_and_scored_as_a_search_scores_it(tmp_path):
    """score_run trains for real (2,048 steps) and scores the run at its end on the validation seeds."""
    source = _search_record(tmp_path / "ppo_AUVHeave-v0_trials.json", seeds_per_trial=1)
    record = rr.rescore(source, BASE, top=1, timesteps=2048, echo=lambda line: None)
    (run,) = record["runs"]
    assert 0 < run["val_return"] < 200 and run["timesteps"] >= 2048 and run["seconds"] > 0
    assert record["best"] == to_entry("ppo", BASE, CONFIGS[1]) and record["budget"]["env_steps"] == run["timesteps"]
