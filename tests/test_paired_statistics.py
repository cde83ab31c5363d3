"""The second edition's statistics (baselines/harness/aggregates.py, evaluation.py; docs/statistics.md):
the paired probability of improvement, the two-stage bootstrap, performance profiles, the success over the
final window, and the shared evaluation seeds that make episodes pair."""

import json

import numpy as np
import pytest
from rliable import library as rly
from rliable import metrics
from scipy.stats import norm

from baselines.harness import aggregates as agg
from baselines.harness import evaluation
from baselines.harness.evaluation import WindowCriterion, run_episodes, success_criterion, window_metrics

# --------------------------------------------------------------------------- the paired probability of improvement


def test_poi_known_answers():
    rng = np.random.default_rng(0)
    y = rng.normal(size=(1, 20)) + 0.1 * np.arange(3)[:, None]  # three runs within 0.2 of each other
    assert agg.paired_probability_of_improvement(y + 1.0, y, reps=200) == (1.0, [1.0, 1.0])  # better on every seed
    # Ties count one half. Two policies with the same episodes: 0.5; their runs resample apart, so the CI
    # is wide with three runs and is the point itself with one.
    point, (low, high) = agg.paired_probability_of_improvement(y, y, reps=200)
    assert point == 0.5 and low < 0.5 < high
    assert agg.paired_probability_of_improvement(y[:1], y[:1], reps=200) == (0.5, [0.5, 0.5])
    # By hand: seed 0 compares 1 and 3 with 2 (0 + 1), seed 1 compares 5 and 0 with 5 (0.5 + 0): 1.5 / 4.
    assert agg.paired_poi(np.array([[1.0, 5.0], [3.0, 0.0]]), np.array([[2.0, 5.0]])) == 0.375
    # A controller is one run: a 1-D array is that run.
    assert agg.paired_probability_of_improvement([2.0, 0.0], [1.0, 1.0], reps=50)[0] == 0.5


def test_pairing_is_what_separates_a_small_constant_gain_from_the_seeds_spread():
    """X = Y + 0.1 on every seed while the seeds spread Y over +-10: paired, X wins every episode (1, CI
    [1, 1]); unpaired (rliable's Mann-Whitney with episodes as runs) it is a coin toss."""
    s = np.random.default_rng(1).normal(0.0, 10.0, size=50)
    x, y = s + 0.1, s
    assert agg.paired_probability_of_improvement(x, y, reps=200) == (1.0, [1.0, 1.0])
    unpaired = metrics.probability_of_improvement(x.reshape(-1, 1), y.reshape(-1, 1))
    assert abs(unpaired - 0.5) < 0.05  # measured 0.5136: two spread samples shifted by 1 % of their spread


def test_poi_needs_the_same_seeds():
    with pytest.raises(ValueError, match="share their evaluation seeds"):
        agg.paired_probability_of_improvement(np.zeros((2, 5)), np.zeros((2, 4)), reps=10)
    with pytest.raises(ValueError, match="runs, evaluation seeds"):
        agg.paired_probability_of_improvement(np.zeros((0, 5)), np.zeros((2, 5)), reps=10)
    with pytest.raises(ValueError, match="reps"):
        agg.paired_probability_of_improvement(np.zeros((2, 5)), np.zeros((2, 5)), reps=0)


# --------------------------------------------------------------------------- the two-stage bootstrap


def _crossed(rng, runs, seeds, mean=0.0, seed_effect=None):
    """Returns mean + a_i + b_e + eps_ie (all standard normal): runs i and seeds e are crossed factors."""
    b = rng.normal(size=(1, seeds)) if seed_effect is None else seed_effect
    return mean + rng.normal(size=(runs, 1)) + b + rng.normal(size=(runs, seeds)), b


def test_two_stage_ci_covers_the_truth():
    """Over 200 synthetic data sets of 20 runs x 30 seeds (and one-run controllers, which resample their
    seeds only), the 95 % CIs of the mean and of the paired P(X > Y) cover the truth. Tolerance: the
    coverage of 200 sets has a binomial standard deviation of 1.5 points, and the percentile bootstrap
    under-covers with few runs (it sees the runs' spread with divisor n, not n - 1; measured 0.89-0.90 at
    5-10 runs, 0.94-0.95 at 20, docs/statistics.md), so every coverage must lie in [0.88, 1].
    Deterministic (fixed seeds)."""
    rng = np.random.default_rng(2026)
    truth_poi = norm.cdf(1.0 / np.sqrt(4.0))  # X - Y = 1 + a_i - c_j + eps - eps': variance 1 + 1 + 2
    covered = {"mean": 0, "poi": 0, "controller": 0}
    for k in range(200):
        x, b = _crossed(rng, 20, 30, mean=1.0)
        y, _ = _crossed(rng, 20, 30, seed_effect=b)  # the same seeds: the same seed effects
        low, high = agg.two_stage_ci(agg.mean_of_runs, x, reps=200, seed=k)[1]
        covered["mean"] += low <= 1.0 <= high
        low, high = agg.paired_probability_of_improvement(x, y, reps=200, seed=k)[1]
        covered["poi"] += low <= truth_poi <= high
        controller = 1.0 + rng.normal(size=(1, 30))  # one run: the truth is the mean over seeds
        low, high = agg.two_stage_ci(agg.mean_of_runs, controller, reps=200, seed=k)[1]
        covered["controller"] += low <= 1.0 <= high
    for name, count in covered.items():
        assert 0.88 <= count / 200 <= 1.0, (name, count)


def test_both_stages_resample():
    """Runs that differ and seeds that agree: the interval comes from the runs; seeds that differ and one
    run: from the seeds; one run that agrees on every seed: no interval at all."""
    runs_only = np.repeat(np.arange(10.0)[:, None], 8, axis=1)
    seeds_only = np.arange(8.0)[None]
    assert np.diff(agg.two_stage_ci(agg.mean_of_runs, runs_only, reps=200)[1])[0] > 1.0
    assert np.diff(agg.two_stage_ci(agg.mean_of_runs, seeds_only, reps=200)[1])[0] > 1.0
    assert agg.two_stage_ci(agg.mean_of_runs, np.full((1, 8), 3.0), reps=200) == (3.0, [3.0, 3.0])


def test_two_stage_estimates_of_a_group():
    returns = np.array([[1.0, 2.0, 3.0], [4.0, 5.0, 6.0], [7.0, 8.0, 9.0], [100.0, 100.0, 100.0]])
    success = (returns > 4).astype(float)
    s = agg.two_stage_estimates(returns, success, reps=300)
    assert s["mean_return"] == pytest.approx(returns.mean(), abs=1e-12)
    assert s["iqm_return"] == pytest.approx(6.5, abs=1e-12)  # run means 2, 5, 8, 100: the middle two
    assert s["iqm_return"] == pytest.approx(agg.iqm(returns.mean(axis=1)), abs=1e-12)  # the first edition's
    assert s["success_window_rate"] == pytest.approx(8 / 12, abs=1e-12)
    for name in ("mean_return", "iqm_return", "success_window_rate"):
        low, high = s[f"ci95_{name}"]
        assert low <= s[name] <= high
    assert (s["runs"], s["episodes"]) == (4, 3)
    assert agg.two_stage_estimates(returns, None, reps=50)["success_window_rate"] is None
    assert s == agg.two_stage_estimates(returns, success, reps=300)  # reproducible
    with pytest.raises(ValueError, match="success must have the shape"):
        agg.two_stage_estimates(returns, success[:, :2], reps=10)


# --------------------------------------------------------------------------- performance profiles


def test_score_distribution_is_rliables():
    rng = np.random.default_rng(3)
    scores = rng.normal(0.8, 0.5, size=(6, 40))
    taus = np.linspace(-0.5, 2.0, 101)
    np.testing.assert_array_equal(agg.score_distribution(scores, taus),
                                  rly.score_distributions(scores.reshape(-1, 1), taus))  # fmt: skip
    # Resamples stacked on leading axes: each its own distribution.
    stacked = np.stack([scores, scores[::-1] + 1.0])
    np.testing.assert_array_equal(agg.score_distribution(stacked, taus)[1], agg.score_distribution(scores + 1.0, taus))
    with pytest.raises(ValueError, match="increasing"):
        agg.score_distribution(scores, [1.0, 0.5])


def _controller(env, name, returns, world="nominal"):
    returns = [float(r) for r in returns]
    return {"env": env, "world": world, "policy": name, "algo": None, "mode": None, "train_world": None,
            "train_seeds": None, "eval_seeds": list(range(len(returns))), "per_seed_return": [float(np.mean(returns))],
            "mean_return": float(np.mean(returns)), "episode_returns": [returns]}  # fmt: skip


def _agents(env, label, returns, world="nominal"):
    returns = np.asarray(returns, dtype=float)
    return {"env": env, "world": world, "policy": label, "algo": "ppo", "mode": "direct", "train_world": "nominal",
            "train_seeds": list(range(len(returns))), "eval_seeds": list(range(returns.shape[1])),
            "per_seed_return": returns.mean(axis=1).tolist(), "mean_return": float(returns.mean()),
            "episode_returns": returns.tolist()}  # fmt: skip


def _entries():
    # Mission A: open loop 0, the tuned law 10 (mean over its 4 episodes); mission B: 0 and 100.
    return [
        _controller("A", "open-loop", [0, 0, 0, 0]), _controller("A", "geometric-tuned", [9, 11, 10, 10]),
        _controller("B", "open-loop", [0, 0, 0, 0]), _controller("B", "geometric-tuned", [100, 100, 100, 100]),
        _agents("A", "ppo", [[5, 15, 10, 20], [0, 10, 10, 10]]),  # scores 0.5 1.5 1 2 / 0 1 1 1
        _agents("B", "ppo", [[50, 50, 150, 150], [100, 100, 100, 100]]),  # 0.5 0.5 1.5 1.5 / 1 1 1 1
    ]  # fmt: skip


def test_performance_profiles_by_hand():
    profiles = agg.performance_profiles(_entries(), reps=200, taus=(0.25, 0.75, 1.0, 1.25))
    rows = {r["policy"]: r for r in profiles["rows"]}
    ppo = rows["ppo"]
    assert ppo["missions"] == ["A", "B"] and ppo["runs"] == [2, 2]
    # Per mission, the fraction of its 8 episodes above tau, then the mean over the two missions.
    a = np.array([0.5, 1.5, 1, 2, 0, 1, 1, 1])
    b = np.array([0.5, 0.5, 1.5, 1.5, 1, 1, 1, 1])
    expected = [(np.mean(a > t) + np.mean(b > t)) / 2 for t in (0.25, 0.75, 1.0, 1.25)]
    np.testing.assert_allclose(ppo["fraction"], expected, atol=1e-12)
    lows, highs = ppo["ci95_fraction"]
    assert all(lo <= f <= hi for lo, f, hi in zip(lows, ppo["fraction"], highs, strict=True))
    # The tuned law scores 0.9 1.1 1 1 on A and 1 1 1 1 on B: above 1 only its 1.1, one of A's four.
    np.testing.assert_allclose(rows["geometric-tuned"]["fraction"], [1, 1, 0.125, 0], atol=1e-12)


def test_paired_aggregates_over_missions_by_hand():
    rows = {r["policy"]: r for r in agg.paired_mission_aggregates(_entries(), reps=200)["rows"]}
    ppo = rows["ppo"]
    # Run means of the scores: A 1.25 and 0.75, B 1 and 1; P(> the tuned law): A 3.5 / 8 (below), B 0.5.
    assert ppo["mean"] == pytest.approx(1.0, abs=1e-12) and ppo["iqm"] == pytest.approx(1.0, abs=1e-12)
    assert ppo["p_improvement"] == pytest.approx((3.5 / 8 + 0.5) / 2, abs=1e-12)
    tuned = rows["geometric-tuned"]
    assert (tuned["mean"], tuned["p_improvement"]) == (1.0, 0.5)
    low, high = tuned["ci95_mean"]
    assert low < 1.0 < high  # a controller's interval: its seeds resample (A's returns 9-11)
    assert rows["open-loop"]["mean"] == 0.0 and rows["open-loop"]["ci95_p_improvement"] == [0.0, 0.0]
    for r in rows.values():
        for name in ("mean", "iqm", "p_improvement"):
            assert r[f"ci95_{name}"][0] - 1e-12 <= r[name] <= r[f"ci95_{name}"][1] + 1e-12
    summary = {"paired_aggregates": agg.paired_mission_aggregates(_entries(), reps=50)}
    text = agg.second_edition_aggregate_tables(summary)
    assert "### Aggregates over 2 missions, evaluation world `nominal` (paired, two-stage bootstrap)" in text
    assert "| ppo | 2 | 1.00 [" in text


def test_paired_rows_tables_and_profile_figure(tmp_path):
    entries = _entries()
    for e in entries:
        e["two_stage"] = agg.two_stage_estimates(e["episode_returns"], None, reps=100)
    rows = {(r["env"], r["policy"]): r for r in agg.paired_rows(entries, reps=100)}
    # A: ppo against 9 11 10 10, seed by seed: run 0 (5 15 10 20) scores 0 + 1 + 0.5 + 1, run 1 (0 10 10 10)
    # 0 + 0 + 0.5 + 0.5: 3.5 / 8.
    assert rows["A", "ppo"]["p_improvement"] == pytest.approx(3.5 / 8, abs=1e-12)
    assert rows["A", "geometric-tuned"]["p_improvement"] == 0.5 and rows["A", "open-loop"]["p_improvement"] == 0.0
    assert rows["B", "ppo"]["p_improvement"] == pytest.approx((2 + 0.5 * 4) / 8, abs=1e-12)
    summary = {"entries": entries, "paired": {"reference": agg.REFERENCE, "rows": list(rows.values())}}
    text = agg.second_edition_tables(summary)
    assert "### A, evaluation world `nominal` (paired, two-stage bootstrap)" in text
    assert "| ppo | nominal | 2 | 4 | 10.0 [" in text and "| 0.50 [" in text and "| - |" in text  # no success yet
    profiles = agg.performance_profiles(entries, reps=50)
    names = agg.plot_performance_profiles(profiles, tmp_path)
    assert names == ["figures/profiles_nominal_2_missions.png"] and (tmp_path / names[0]).stat().st_size > 0


# --------------------------------------------------------------------------- a sweep's summary, end to end

SPEC = """description: paired statistics test (no job runs)
algos: [ppo]
envs: [AUVHeave-v0]
modes: [direct]
worlds: [nominal]
seeds: [0, 1, 2]
timesteps: 2048
controllers: [open-loop, geometric-tuned]
evaluate: {episodes: 4, seed: 1000, worlds: [nominal, ocean]}
"""


def _fake_sweep(tmp_path, with_success=True):
    """A sweep whose jobs are marked done with constructed evaluations (nothing runs): open loop returns
    10 + e, the tuned law 50 + e, agent i 40 + 5 i + e on seed 1000 + e (ocean: 10 less)."""
    from baselines.harness.sweep_spec import MARKER, job_inputs, load_sweep

    spec = tmp_path / "spec.yml"
    spec.write_text(SPEC)
    sweep, out = load_sweep(spec), tmp_path / "out"
    seeds = [1000, 1001, 1002, 1003]
    for job in sweep.jobs:
        c = job.config
        base = {"open-loop": 10.0, "geometric-tuned": 50.0}.get(c.get("policy"), 40.0 + 5 * c.get("seed", 0))
        worlds = {}
        for world in ("nominal", "ocean"):
            returns = [base + e - (10.0 if world == "ocean" else 0.0) for e in range(4)]
            episodes = {"seed": seeds, "return": returns, "success": [1.0] * 4, "rms_position_error": [0.1] * 4,
                        "rms_attitude_error": [0.2] * 4}  # fmt: skip
            if with_success:
                episodes["success_window"] = [float(r > 45) for r in returns]
            worlds[world] = {"seeds": seeds, "summary": {}, "episodes": episodes}
        (out / job.path).mkdir(parents=True)
        (out / job.path / "evaluation.json").write_text(json.dumps({"worlds": worlds}))
        marker = {"config_hash": job.hash, "inputs": job_inputs(c), "wall_time_s": 1.0}
        (out / job.path / MARKER).write_text(json.dumps(marker))
    return sweep, out


def test_a_sweeps_summary_gains_the_paired_keys_and_keeps_the_first_editions(tmp_path, monkeypatch):
    monkeypatch.setattr(agg, "BOOTSTRAP_REPS", 100)  # (rliable's first-edition intervals dominate the time)
    sweep, out = _fake_sweep(tmp_path)
    summary = agg.aggregate(sweep, out)
    by = {(e["world"], e["policy"]): e for e in summary["entries"]}
    ppo = by["nominal", "ppo"]
    # The first edition's fields, as before: IQM over the runs' means (41.5, 46.5, 51.5), success rate.
    assert ppo["per_seed_return"] == [41.5, 46.5, 51.5] and ppo["iqm_return"] == pytest.approx(46.5)
    assert ppo["success_rate"] == 1.0 and ppo["ci95_return"] == agg.iqm_ci([41.5, 46.5, 51.5])[1]
    # The second edition's.
    assert ppo["episode_returns"] == [[40.0, 41.0, 42.0, 43.0], [45.0, 46.0, 47.0, 48.0], [50.0, 51.0, 52.0, 53.0]]
    assert ppo["two_stage"]["mean_return"] == pytest.approx(46.5) and ppo["two_stage"]["runs"] == 3
    assert ppo["two_stage"]["success_window_rate"] == pytest.approx(7 / 12)
    paired = {(r["world"], r["policy"]): r for r in summary["paired"]["rows"]}
    # Agents 40-43, 45-48, 50-53 against 50-53 seed by seed: run 0 loses, run 1 loses, run 2 ties.
    assert paired["nominal", "ppo"]["p_improvement"] == pytest.approx(0.5 / 3)
    assert summary["paired"]["reference"] == "geometric-tuned" and summary["profiles"]["rows"]
    aggregated = {(r["world"], r["policy"]): r for r in summary["paired_aggregates"]["rows"]}
    # Scores (R - 11.5) / (51.5 - 11.5) in the nominal world: the agents' mean return 46.5 scores 35 / 40.
    assert aggregated["nominal", "ppo"]["mean"] == pytest.approx(35 / 40)
    assert all((out / f).exists() for f in summary["profile_figures"])
    assert not set(summary["profile_figures"]) & set(summary["figures"])  # the first edition's list unchanged
    text = (out / "results.md").read_text()
    assert "## Paired statistics (second edition)" in text and "### AUVHeave-v0, evaluation world `nominal`\n" in text
    # Evaluations from before the final-window success: every other statistic, the success left out.
    (tmp_path / "old").mkdir()
    sweep, out = _fake_sweep(tmp_path / "old", with_success=False)
    old = {(e["world"], e["policy"]): e for e in agg.aggregate(sweep, out)["entries"]}
    assert old["nominal", "ppo"]["episode_success_window"] is None
    assert old["nominal", "ppo"]["two_stage"]["success_window_rate"] is None


def test_episodes_must_be_on_the_entrys_seeds():
    evals = [{"episodes": {"seed": [1, 2], "return": [0.0, 1.0]}}, {"episodes": {"seed": [2, 1], "return": [1, 0]}}]
    with pytest.raises(ValueError, match="same evaluation seeds"):
        agg.episode_matrix(evals, "return", [1, 2])
    assert agg.episode_matrix(evals[:1], "success_window", [1, 2]) is None


# --------------------------------------------------------------------------- success over the final window


def test_window_criterion_of_the_missions():
    assert success_criterion("AUVHeave-v0") == WindowCriterion(position=0.1, attitude=0.05, window=0.1)
    assert success_criterion("AUVAttitude-v0") == success_criterion("survey")
    w = WindowCriterion()
    np.testing.assert_array_equal(w.window_steps([160, 600, 940, 1200, 7, 1]), [16, 60, 94, 120, 1, 1])
    with pytest.raises(ValueError, match="WindowCriterion.window"):
        WindowCriterion(window=0.0)
    with pytest.raises(ValueError, match="WindowCriterion.attitude"):
        WindowCriterion(attitude=-0.1)


def _trajectory(position, attitude, steps=100):
    """(steps, 2) per-step errors: the constant tails ``position`` and ``attitude`` after a decaying
    transient of 1 m and 1 rad over the first 50 steps."""
    t = np.arange(steps)
    decay = np.where(t < 50, 1.0 - t / 50, 0.0)
    return np.stack([decay + position, decay + attitude], axis=1)


def test_success_needs_both_errors_small_over_the_whole_window():
    W = WindowCriterion()
    episodes = [
        _trajectory(0.02, 0.01),  # converged: success
        _trajectory(0.02, 2.0),  # position perfect, attitude given away: failure
        _trajectory(0.5, 0.01),  # attitude perfect, position given away: failure
        _trajectory(0.02, 0.01),  # converged, then crosses the window's limit at its first step: failure
        _trajectory(0.02, 0.05),  # attitude exactly at the tolerance: failure (strictly below)
        _trajectory(0.3, 0.3),  # reaches the target only at the last step (the final-step success would pass)
    ]
    episodes[3][90, 0] = 0.11  # steps 90-99 are the window of 100 steps
    episodes[5][-1] = [0.0, 0.0]
    errors = np.stack(episodes, axis=1)  # (T, N, 2)
    n = errors.shape[1]
    m = window_metrics(errors, np.full(n, 100), np.zeros(n, dtype=bool), W, attitude_only=False)
    np.testing.assert_array_equal(m["success_window"], [1, 0, 0, 0, 0, 0])
    np.testing.assert_allclose(m["window_position_error"], [0.02, 0.02, 0.5, 0.11, 0.02, 0.3])
    np.testing.assert_allclose(m["window_attitude_error"], [0.01, 2.0, 0.01, 0.01, 0.05, 0.3])


def test_success_window_of_attitude_only_diverged_and_short_episodes():
    W = WindowCriterion()
    errors = np.stack([_trajectory(0.5, 0.01), _trajectory(0.02, 0.01), _trajectory(0.02, 0.01)], axis=1)
    errors[60:, 2] = np.nan  # episode 2 ended after 60 steps: its window is its own steps 54-59
    errors[55, 2, 1] = 0.06
    steps, terminated = np.array([100, 100, 60]), np.array([False, True, False])
    m = window_metrics(errors, steps, terminated, W, attitude_only=True)
    np.testing.assert_array_equal(m["success_window"], [1, 0, 0])  # position ignored; diverged; 0.06 in its window
    assert m["window_attitude_error"][2] == 0.06 and np.isfinite(m["window_position_error"]).all()


def test_run_episodes_reports_the_window_from_the_episode_it_flew():
    """The per-episode window metrics are the worst errors over the last 10 % of the recorded series
    (bit for bit: the same numbers, their maximum), and the final-step success is left as it was."""
    from baselines.harness.specs import resolve

    policy = resolve("geometric-tuned", "AUVHeave-v0").policies[0]
    r = run_episodes(policy, "AUVHeave-v0", [1000, 1001, 1002], {"disturbances": "ocean"}, record=True)
    window = r["series"]["position_error"][-16:], r["series"]["attitude_error"][-16:]  # 160 steps: the last 16
    np.testing.assert_array_equal(r["window_position_error"], window[0].max(axis=0))
    np.testing.assert_array_equal(r["window_attitude_error"], window[1].max(axis=0))
    ok = (r["window_position_error"] < 0.1) & (r["window_attitude_error"] < 0.05) & (r["terminated"] == 0)
    np.testing.assert_array_equal(r["success_window"], ok.astype(float))
    position_ok = r["final_position_error"] < evaluation.SUCCESS_POSITION
    final_ok = position_ok & (r["final_attitude_error"] < evaluation.SUCCESS_ATTITUDE) & (r["terminated"] == 0)
    np.testing.assert_array_equal(r["success"], final_ok.astype(float))
    summary = evaluation.aggregate(r)
    assert summary["success_window_rate"] == r["success_window"].mean()


# --------------------------------------------------------------------------- shared seeds, shared disturbances


class _Constant:
    """A policy holding one action: two of them fly different trajectories on the same seeds."""

    def __init__(self, value, log, core_box):
        self.value, self.log, self.core_box = value, log, core_box

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        core = self.core_box[0]
        self.log.append((obs.copy() if not self.log else None, core.dist.current.copy(), core.dist.force.copy(),
                         core.dist.torque.copy()))  # fmt: skip
        return np.full((obs.shape[0], 6), self.value), state


def test_shared_seeds_give_every_policy_the_same_disturbances(monkeypatch):
    """run_episodes seeds vehicle i with seeds[i] whatever the policy: two policies that fly apart (zero
    action and a constant 0.3) on the same seeds in the ocean world start from the same observation (the
    same initial errors, sensor noise included) and meet, at every step, the same current and external
    force and torque, from the same drawn parameters (the model mismatch, the current's mean, the
    sinusoids): the disturbance realisation is the seed's alone, so episodes pair seed by seed. Bit for bit:
    the same draws from the same streams."""
    make_core = evaluation.make_core
    seeds, logs, reports, returns = [1000, 1001, 1002], [], [], []
    for value in (0.0, 0.1):
        log, box = [], []
        made = lambda *a, _box=box, **k: _box.append(make_core(*a, **k)) or _box[0]  # noqa: E731  (keeps the core)
        monkeypatch.setattr(evaluation, "make_core", made)
        r = run_episodes(_Constant(value, log, box), "AUVHeave-v0", seeds, {"disturbances": "ocean"})
        logs.append(log)
        reports.append([box[0].dist.report(i) for i in range(len(seeds))])
        returns.append(r["return"])
    assert not np.allclose(returns[0], returns[1])  # they flew apart
    assert reports[0] == reports[1] and reports[0][0]["world"] == "ocean"
    np.testing.assert_array_equal(logs[0][0][0], logs[1][0][0])  # the first observation
    assert len(logs[0]) == len(logs[1]) == 160
    for a, b in zip(logs[0], logs[1], strict=True):
        for x, y in zip(a[1:], b[1:], strict=True):
            np.testing.assert_array_equal(x, y)


def test_allocated_controllers_stand_in_for_the_normalising_ones():
    """A sweep that flies the controllers on thrusters (``NAME+alloc``) normalises by, and pairs with, the
    allocated open loop and tuned law; a sweep with the wrench controllers keeps them."""
    from baselines.harness.aggregates import controller_label

    wrench = [{"policy": "geometric-tuned", "algo": None, "world": "nominal"},
              {"policy": "geometric-tuned+alloc", "algo": None, "world": "nominal"}]  # fmt: skip
    allocated = [{"policy": "geometric-tuned+alloc", "algo": None, "world": "nominal"},
                 {"policy": "ppo", "algo": "ppo", "world": "nominal"}]  # fmt: skip
    assert controller_label(wrench, "geometric-tuned") == "geometric-tuned"
    assert controller_label(allocated, "geometric-tuned") == "geometric-tuned+alloc"
    assert controller_label(allocated, "geometric-tuned", "ocean") == "geometric-tuned"  # none there: the name
