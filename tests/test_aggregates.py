"""The aggregates over missions (baselines/harness/aggregates.py) against hand-computed values."""

import numpy as np
import pytest

from baselines.harness.aggregates import aggregates_tables, mission_aggregates, score_matrices


def _controller(env, name, mean_return, world="nominal"):
    return {"env": env, "world": world, "policy": name, "algo": None, "mode": None, "train_world": None,
            "train_seeds": None, "per_seed_return": [mean_return], "mean_return": mean_return}  # fmt: skip


def _agents(env, label, returns, world="nominal", seeds=None):
    seeds = list(range(len(returns))) if seeds is None else seeds
    return {"env": env, "world": world, "policy": label, "algo": "ppo", "mode": "direct", "train_world": "nominal",
            "train_seeds": seeds, "per_seed_return": list(returns), "mean_return": float(np.mean(returns))}  # fmt: skip


def _entries():
    # mission A: open loop 10, tuned law 110; mission B: open loop 0, tuned law 50
    return [
        _controller("A", "open-loop", 10.0), _controller("A", "geometric-tuned", 110.0),
        _controller("B", "open-loop", 0.0), _controller("B", "geometric-tuned", 50.0),
        _controller("A", "pid", 60.0), _controller("B", "pid", 50.0),
        _agents("A", "ppo", [10.0, 60.0, 110.0, 160.0]),  # scores 0, 0.5, 1, 1.5
        _agents("B", "ppo", [25.0, 25.0, 50.0, 75.0]),  # scores 0.5, 0.5, 1, 1.5
    ]  # fmt: skip


def test_scores_are_normalised_by_open_loop_and_the_tuned_law():
    matrices = score_matrices(_entries(), "nominal")
    envs, seeds, scores = matrices["ppo"]
    assert envs == ["A", "B"] and seeds == [0, 1, 2, 3]
    np.testing.assert_allclose(scores, [[0, 0.5], [0.5, 0.5], [1, 1], [1.5, 1.5]], atol=1e-12)
    np.testing.assert_allclose(matrices["geometric-tuned"][2], [[1.0, 1.0]])
    np.testing.assert_allclose(matrices["pid"][2], [[0.5, 1.0]])


def test_statistics_match_their_definitions():
    rows = {r["policy"]: r for r in mission_aggregates(_entries(), reps=200)["rows"]}
    ppo = rows["ppo"]
    scores = np.array([0, 0.5, 1, 1.5, 0.5, 0.5, 1, 1.5])
    middle = np.sort(scores)[2:6]  # IQM of 8 values: the middle 4
    assert ppo["iqm"] == pytest.approx(middle.mean(), abs=1e-12)
    assert ppo["mean"] == pytest.approx(scores.mean(), abs=1e-12)
    assert ppo["optimality_gap"] == pytest.approx(np.mean(np.maximum(1 - scores, 0)), abs=1e-12)
    # P(X > 1) per mission, ties count one half: A: (0 + 0 + 0.5 + 1) / 4, B: the same
    assert ppo["p_improvement"] == pytest.approx(0.375, abs=1e-12)
    for name in ("iqm", "mean", "optimality_gap", "p_improvement"):
        low, high = ppo[f"ci95_{name}"]
        assert low <= ppo[name] + 1e-12 and ppo[name] <= high + 1e-12
    assert rows["geometric-tuned"]["p_improvement"] == 0.5 and rows["geometric-tuned"]["ci95_iqm"] is None


def test_missions_without_both_controllers_are_left_out_and_tables_render():
    entries = [*_entries(), _agents("C", "ppo", [1.0, 2.0, 3.0, 4.0])]  # C has no normalising controllers
    aggregates = mission_aggregates(entries, reps=100)
    assert {r["policy"]: r["missions"] for r in aggregates["rows"]}["ppo"] == ["A", "B"]
    text = aggregates_tables(aggregates)
    assert "### Aggregates over 2 missions, evaluation world `nominal`" in text and "| ppo | 4 |" in text
    assert "Missions: A, B." in text


def test_each_mission_set_is_aggregated_over_the_policies_that_cover_it():
    """A policy without mission C (a residual agent without the attitude mission) enters the table of the
    common missions A, B only; the others enter both, each statistic over that set's missions alone."""
    entries = [*_entries(), _controller("C", "open-loop", 0.0), _controller("C", "geometric-tuned", 10.0),
               _controller("C", "pid", 10.0), _agents("A", "sac", [110.0] * 4), _agents("B", "sac", [50.0] * 4),
               _agents("C", "ppo", [20.0] * 4)]  # fmt: skip
    rows = mission_aggregates(entries, reps=100)["rows"]
    assert {(r["policy"], tuple(r["missions"])) for r in rows} == {
        *((p, ("A", "B")) for p in ("open-loop", "geometric-tuned", "pid", "ppo", "sac")),
        *((p, ("A", "B", "C")) for p in ("open-loop", "geometric-tuned", "pid", "ppo")),
    }
    by = {(r["policy"], len(r["missions"])): r for r in rows}
    assert by["ppo", 2]["mean"] == pytest.approx(0.8125, abs=1e-12)  # A, B as above
    assert by["ppo", 3]["mean"] == pytest.approx((0.8125 * 8 + 2.0 * 4) / 12, abs=1e-12)  # C scores 2
    text = aggregates_tables(mission_aggregates(entries, reps=100))
    assert text.count("### Aggregates over") == 2 and "Missions: A, B, C." in text
    # A group with one mission so far adds its own table and does not shrink the others.
    partial = mission_aggregates([*entries, _agents("A", "td3", [60.0] * 4)], reps=100)["rows"]
    assert {tuple(r["missions"]) for r in partial} == {("A", "B"), ("A", "B", "C"), ("A",)}
    assert [tuple(r["missions"]) for r in partial][0] == ("A", "B", "C")  # the largest first


def test_only_seeds_present_on_every_mission_enter():
    entries = _entries()
    entries[-1] = _agents("B", "ppo", [25.0, 25.0, 50.0], seeds=[0, 1, 3])
    _, seeds, scores = score_matrices(entries, "nominal")["ppo"]
    assert seeds == [0, 1, 3] and scores.shape == (3, 2)


def test_intervals_do_not_depend_on_the_global_rng():
    """rliable draws from NumPy's global RNG too: the published CIs must not depend on what ran before."""
    results = []
    for seed in (0, 1):
        np.random.seed(seed)  # noqa: NPY002
        results.append([r["ci95_iqm"] for r in mission_aggregates(_entries(), reps=200)["rows"]])
    assert results[0] == results[1]
    state = np.random.get_state()  # noqa: NPY002
    mission_aggregates(_entries(), reps=50)
    assert np.array_equal(np.random.get_state()[1], state[1])  # noqa: NPY002  (restored)
