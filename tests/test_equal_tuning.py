"""baselines/studies/equal_tuning.py: the first edition's agents flown once on the sweep's episodes
(cached), and the paired comparison of the two PPO groups (synthetic episodes here: the real ones are
in docs/results/edition2/equal-tuning/)."""

import json

import numpy as np
import pytest

from baselines.studies import equal_tuning as eq

EVALUATE = {"episodes": 3, "seed": 1000, "worlds": ["nominal", "ocean"]}


def test_the_first_editions_agents_are_flown_once_then_read_from_the_cache(tmp_path, monkeypatch):
    calls, options = [], []

    def fake_worlds(spec, env, evaluate, env_options):
        calls.append(spec)
        options.append(env_options)
        episodes = {"return": [1.0, 2.0, 3.0], "success_window": [True, False, True], "steps": [8, 8, 8],
                    "window_position_error": [0.01, 0.2, 0.03],
                    "window_attitude_error": [0.01, 0.02, 0.03]}  # fmt: skip
        return {world: {"episodes": episodes} for world in evaluate["worlds"]}

    monkeypatch.setattr(eq, "_evaluate_worlds", fake_worlds)
    cache = tmp_path / "first.json"
    worlds = eq.first_edition_episodes("AUVHeave-v0", EVALUATE, {}, cache)
    assert len(calls) == 5 and calls[0].startswith("ppo:") and calls[0].endswith("agents/ppo/direct/AUVHeave-v0/seed0")
    assert np.shape(worlds["ocean"]["return"]) == (5, 3)
    assert eq.first_edition_episodes("AUVHeave-v0", EVALUATE, {}, cache) == worlds and len(calls) == 5
    assert set(worlds["nominal"]) == set(eq.KEPT)  # what the comparison and the failure modes read, no more
    eq.first_edition_episodes("AUVHeave-v0", {**EVALUATE, "episodes": 4}, {}, cache)  # another evaluation: flown again
    assert len(calls) == 10 and json.loads(cache.read_text())["evaluate"]["episodes"] == 4
    record = json.loads(cache.read_text())
    del record["worlds"]["ocean"]["window_attitude_error"]  # a cache of an earlier version: flown again
    cache.write_text(json.dumps(record))
    eq.first_edition_episodes("AUVHeave-v0", {**EVALUATE, "episodes": 4}, {}, cache)
    assert len(calls) == 15
    eq.first_edition_episodes("AUVHeave-v0", {**EVALUATE, "episodes": 4}, {"duration": 4.0}, cache)  # other options
    assert len(calls) == 20 and options[-1] == {"duration": 4.0} and options[0] == {}
    assert json.loads(cache.read_text())["env_options"] == {"duration": 4.0}
    eq.first_edition_episodes("AUVHeave-v0", EVALUATE, {}, tmp_path / "residual.json", mode="residual")
    assert calls[-1].endswith("agents/ppo/residual/AUVHeave-v0/seed4")


def test_failure_modes_say_which_tolerance_the_episodes_miss():
    from baselines.harness.evaluation import WindowCriterion

    criterion = WindowCriterion()  # 0.1 m, 0.05 rad
    a_errors = {
        "window_position_error": [[0.05, 0.2], [0.01, 0.03]],
        "window_attitude_error": [[0.2, 0.01], [0.1, 0.3]],
    }
    groups = {
        "a": {"ocean": a_errors},
        "b": {"ocean": {"window_position_error": [[0.01]], "window_attitude_error": [[0.01]]}},
    }
    a, b = eq.failure_modes(groups, criterion)
    assert (a["group"], a["episodes"], b["episodes"]) == ("a", 4, 1)
    assert a["median_position_error"] == pytest.approx(0.04) and a["median_attitude_error"] == pytest.approx(0.15)
    assert (a["within_position"], a["within_attitude"], a["within_both"]) == (0.75, 0.25, 0.0)
    assert b["within_both"] == 1.0
    text = eq.failure_table([a, b], "AUVHeave-v0", criterion)
    assert "| ocean | a | 4 | 0.040 | 0.150 | 75% | 25% | 0% |" in text and "|  | b | 1 |" in text


def test_paired_comparison_of_the_two_groups():
    rng = np.random.default_rng(0)
    old = rng.normal(100.0, 5.0, size=(5, 50))
    new = old.mean(axis=0) + 10.0 + rng.normal(0.0, 1.0, size=(10, 50))  # better on every seed
    from baselines.harness.aggregates import two_stage_estimates

    estimates = two_stage_estimates(new, np.ones((10, 50)))  # what the sweep's summary stores
    summary = {"entries": [{"env": "AUVHeave-v0", "world": "nominal", "policy": "ppo", "episode_returns": new.tolist(),
                            "two_stage": estimates}]}  # fmt: skip
    first = {"nominal": {"return": old.tolist(), "success_window": np.zeros((5, 50), bool).tolist()}}
    other = {"entries": [{**summary["entries"][0], "env": "AUVSurvey-v0"}]}  # a group without heave: left out
    (row,) = eq.compare({"equal-tuned": summary, "equal-tuned, rescored": other}, first, "AUVHeave-v0")
    assert list(row["groups"]) == ["equal-tuned", "first-edition"] and list(row["p_improvement"]) == ["equal-tuned"]
    assert row["p_improvement"]["equal-tuned"] > 0.95 and row["ci95_p_improvement"]["equal-tuned"][0] > 0.9
    new_g, old_g = row["groups"]["equal-tuned"], row["groups"]["first-edition"]
    assert (new_g["runs"], old_g["runs"]) == (10, 5)
    assert new_g["mean_return"] == pytest.approx(new.mean()) and old_g["mean_return"] == pytest.approx(old.mean())
    assert new_g["ci95_mean_return"][0] <= new_g["mean_return"] <= new_g["ci95_mean_return"][1]
    assert (new_g["success_window_rate"], old_g["success_window_rate"]) == (1.0, 0.0)
    text = eq.table([row], "AUVHeave-v0")
    assert text.count("\n") == 3 and "| nominal | equal-tuned | 10 |" in text and "| 100% [100, 100] |" in text
    residual = {"entries": [{**summary["entries"][0], "policy": "ppo-residual"}]}  # residual mode reads its own entries
    (row,) = eq.compare({"equal-tuned": summary, "equal-tuned, rescored": residual}, first, "AUVHeave-v0", "residual")
    assert list(row["groups"]) == ["equal-tuned, rescored", "first-edition"]
    assert eq.table([row], "AUVHeave-v0", "residual").startswith("| AUVHeave-v0, world | residual PPO tuning |")


def test_the_published_comparison_is_what_the_study_computes_and_what_the_page_shows():
    """docs/results/edition2/equal-tuning/comparison.json recomputes from the sweep's summary and the first
    edition's cached episodes (the bootstrap is seeded: exactly), and docs/edition2.md shows its table."""
    summaries = {label: summary for label, (_, summary) in eq.published_groups().items()}
    page = (eq.REPO_ROOT / "docs" / "edition2.md").read_text()
    for mode in published_modes():
        comparison = json.loads((eq.RESULTS / f"comparison{eq.suffix(mode)}.json").read_text())
        for env_id, rows in comparison.items():
            first = json.loads((eq.RESULTS / f"first_edition{eq.suffix(mode)}_{env_id}.json").read_text())["worlds"]
            assert json.loads(json.dumps(eq.compare(summaries, first, env_id, mode))) == rows
            assert eq.table(rows, env_id, mode) in page
    for mode in eq.ACTION_MODES[1:]:  # a mode beside direct PPO is also paired with the other sweeps' policies
        against = eq.RESULTS / f"against{eq.suffix(mode)}.json"
        for env_id, rows in (json.loads(against.read_text()) if against.exists() else {}).items():
            assert json.loads(json.dumps(eq.against_all(summaries, env_id, mode))) == rows
            assert eq.against_table(rows, env_id, mode) in page


def published_modes() -> list[str]:
    """The action modes whose comparison is published: direct always; residual once its group is."""
    modes = [mode for mode in eq.ACTION_MODES if (eq.RESULTS / f"comparison{eq.suffix(mode)}.json").exists()]
    assert modes[0] == "direct"
    return modes


def test_the_published_failure_modes_are_what_the_shipped_agents_and_the_cache_give():
    """failure_modes.json recomputes from the shipped equal-tuned agents' evaluations and the first
    edition's cached episodes, and docs/edition2.md shows its table."""
    from baselines.harness.evaluation import success_criterion

    page = (eq.REPO_ROOT / "docs" / "edition2.md").read_text()
    published = eq.published_groups()
    for mode in published_modes():
        failures = json.loads((eq.RESULTS / f"failure_modes{eq.suffix(mode)}.json").read_text())
        for env_id, rows in failures.items():
            first = json.loads((eq.RESULTS / f"first_edition{eq.suffix(mode)}_{env_id}.json").read_text())["worlds"]
            criterion = success_criterion(env_id)
            assert eq.failure_modes(eq.window_groups(published, env_id, first, mode), criterion) == rows
            assert eq.failure_table(rows, env_id, criterion, mode) in page


def test_residual_ppo_is_paired_with_every_policy_of_the_other_sweeps_on_the_same_episodes():
    """against_all: every other policy of every summary on the same env and world (the same episodes), its
    own group left out of the rivals; a residual better on every episode has P near 1 against each."""
    from baselines.harness.aggregates import two_stage_estimates

    rng = np.random.default_rng(1)
    law = rng.normal(100.0, 5.0, size=50)

    def entry(policy, returns, env="AUVHeave-v0"):
        returns = np.atleast_2d(returns)
        estimates = two_stage_estimates(returns, np.ones_like(returns))
        return {"env": env, "world": "ocean", "policy": policy, "episode_returns": returns.tolist(),
                "eval_seeds": list(range(1000, 1050)), "two_stage": estimates}  # fmt: skip

    residual = law + 5.0 + rng.normal(0.0, 0.5, size=(10, 50))
    equal_tuned = [entry("ppo", law - 1.0 + rng.normal(0, 1, (10, 50))), entry("geometric-tuned", law - 2.0),
                   entry("geometric-tuned", law, env="AUVSurvey-v0")]  # fmt: skip
    own = [entry("ppo-residual", residual), entry("geometric-tuned", law),
           entry("geometric-tuned", law - 2.0)]  # the last flown alike in both sweeps: listed once  # fmt: skip
    summaries = {
        "equal-tuned, rescored": {"spec": "sweeps/edition2/equal-tuning-rescored.yml", "entries": equal_tuned},
        "equal-tuned residual, rescored": {"spec": "sweeps/edition2/thrusters.yml", "entries": own},  # no tuned_gains
    }
    (row,) = eq.against_all(summaries, "AUVHeave-v0", "residual")
    assert row["group"] == "equal-tuned residual, rescored" and row["two_stage"]["runs"] == 10
    rivals = [(r["group"], r["policy"]) for r in row["against"]]
    assert rivals == [("equal-tuned, rescored", "ppo"), ("equal-tuned, rescored", "geometric-tuned"),
                      ("equal-tuned residual, rescored", "geometric-tuned")]  # fmt: skip
    assert all(r["p_improvement"] > 0.95 for r in row["against"])
    assert [r["gains"] for r in row["against"]][1:] == ["sweeps/edition2/tuned_gains.json", eq.SHIPPED_GAINS]
    text = eq.against_table([row], "AUVHeave-v0", "residual")
    assert text.count("\n") == 4 and "| ppo | equal-tuning-rescored | - |" in text
    assert "| geometric-tuned | equal-tuning-residual | auv_gym/tuned_gains.json |" in text
    summaries["equal-tuned, rescored"]["entries"][0]["eval_seeds"] = list(range(50))
    with pytest.raises(ValueError, match="ppo on AUVHeave-v0 was evaluated on other seeds"):
        eq.against_all(summaries, "AUVHeave-v0", "residual")
    assert eq.against_all(summaries, "AUVSurge-v0", "residual") == []


def test_main_writes_each_modes_files_and_leaves_out_missions_without_first_edition_agents(tmp_path, monkeypatch):
    """The direct comparison keeps its file names; residual PPO gets its own (comparison, failure modes, and
    the pairing with the other sweeps' policies); a mission with no first-edition residual agents (attitude)
    is paired with the others but not compared with a first edition it does not have."""
    from types import SimpleNamespace

    from baselines.harness.aggregates import two_stage_estimates

    rng = np.random.default_rng(2)
    evaluate = {"episodes": 4, "seed": 1000, "worlds": ["nominal"]}

    def job(env, mode):
        config = {"env": env, "algo": "ppo", "mode": mode, "world": "nominal", "env_options": {}, "evaluate": evaluate}
        return SimpleNamespace(kind="train", config=config, path=f"ppo/{mode}/{env}/nominal/seed0")

    def entry(env, policy):
        returns = rng.normal(100.0, 1.0, size=(2, 4))
        estimates = two_stage_estimates(returns, np.ones((2, 4)))
        return {"env": env, "world": "nominal", "policy": policy, "episode_returns": returns.tolist(),
                "eval_seeds": [1000, 1001, 1002, 1003], "two_stage": estimates}  # fmt: skip

    published = {
        "equal-tuned": (SimpleNamespace(jobs=[job("AUVHeave-v0", "direct")]),
                        {"spec": "sweeps/edition2/equal-tuning.yml", "entries": [entry("AUVHeave-v0", "ppo")]}),
        "equal-tuned residual, rescored": (
            SimpleNamespace(jobs=[job("AUVHeave-v0", "residual"), job("AUVAttitude-v0", "residual")]),
            {"spec": "sweeps/edition2/thrusters.yml",
             "entries": [entry("AUVHeave-v0", "ppo-residual"), entry("AUVAttitude-v0", "ppo-residual")]}),
    }  # fmt: skip
    flown = []

    def fake_first(env_id, evaluate, options, cache, mode="direct"):
        flown.append((env_id, mode, cache.name))
        return {"nominal": {"return": rng.normal(90.0, 1.0, size=(5, 4)).tolist(), "success_window": [[True] * 4] * 5}}

    window = {"window_position_error": [[0.01] * 4], "window_attitude_error": [[0.01] * 4]}
    monkeypatch.setattr(eq, "RESULTS", tmp_path)
    monkeypatch.setattr(eq, "published_groups", lambda: published)
    monkeypatch.setattr(eq, "first_edition_episodes", fake_first)
    monkeypatch.setattr(eq, "window_groups", lambda published, env_id, first, mode: {"g": {"nominal": window}})
    eq.main([])
    assert flown == [("AUVHeave-v0", "direct", "first_edition_AUVHeave-v0.json"),
                     ("AUVHeave-v0", "residual", "first_edition_residual_AUVHeave-v0.json")]  # fmt: skip
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "against_residual.json", "comparison.json", "comparison_residual.json", "failure_modes.json",
        "failure_modes_residual.json"]  # fmt: skip
    against = json.loads((tmp_path / "against_residual.json").read_text())
    assert set(against) == {"AUVAttitude-v0", "AUVHeave-v0"} and against["AUVAttitude-v0"][0]["against"] == []
    assert [r["policy"] for r in against["AUVHeave-v0"][0]["against"]] == ["ppo"]
    assert list(json.loads((tmp_path / "comparison_residual.json").read_text())) == ["AUVHeave-v0"]
