"""baselines/studies/failure_by_thruster.py: the failure episodes split by which thruster failed. The draws
are read from episodes started as the evaluation starts them; the split is recomputed from the published
summary and shown on docs/thrusters.md."""

import json
from types import SimpleNamespace

import numpy as np
import pytest

from baselines.harness.evaluation import start_episodes
from baselines.harness.worlds import disturbance_options
from baselines.studies import failure_by_thruster as study


def test_each_vehicle_has_four_horizontal_and_four_vertical_thrusters():
    for env_id in ("AUVHeave-v0", "BlueROV2Heave-v0"):
        groups = study.thruster_groups(start_episodes(env_id, [0], {"action_mode": "thrusters"}))
        assert groups == ["horizontal"] * 4 + ["vertical"] * 4
    tilted = SimpleNamespace(thrusters=SimpleNamespace(thrusters=SimpleNamespace(directions=[(0.0, 0.6, 0.8)])))
    with pytest.raises(ValueError, match="thruster 0 is tilted"):
        study.thruster_groups(tilted)


def test_the_draw_is_the_seeds_whatever_the_action_mode_and_the_batch():
    """Every policy of the sweep meets the same failure on a seed: the draws of the controllers' options
    and of both learned modes agree (failures raises otherwise), and a seed's draw does not depend on
    the other seeds of the batch."""
    draws = study.failures("AUVSurvey-v0", [1000, 1001, 1002], ["thrusters", "residual-thrusters"])
    assert [d["group"] for d in draws] == ["horizontal", "horizontal", "vertical"]  # thrusters 1, 1, 5
    alone = start_episodes(
        "AUVSurvey-v0", [1002], {"action_mode": "thrusters", **disturbance_options("thruster-failure")}
    )
    assert alone.dist.reports[0]["thruster_failure"]["thruster"] == draws[2]["thruster"]
    assert all(1.0 <= d["onset"] <= 6.0 for d in draws)  # docs/thrusters.md: the failure comes at 1-6 s


def test_split_by_group_pools_each_groups_episodes_over_runs():
    draws = [{"group": g} for g in ("horizontal", "vertical", "vertical")]
    returns = [[1.0, 2.0, 4.0], [3.0, 4.0, 6.0]]
    success = [[True, False, True], [True, True, True]]
    summary = {"entries": [
        {"env": "AUVHeave-v0", "world": "thruster-failure", "policy": "p", "episode_returns": returns,
         "episode_success_window": success, "eval_seeds": [7, 8, 9]},
        {"env": "AUVHeave-v0", "world": "nominal", "policy": "p", "episode_returns": returns,
         "episode_success_window": success, "eval_seeds": [7, 8, 9]},
    ]}  # fmt: skip
    (row,) = study.split_by_group(summary, "AUVHeave-v0", [7, 8, 9], draws)
    assert row["runs"] == 2 and row["horizontal"] == {"episodes": 1, "mean_return": 2.0, "success_window_rate": 1.0}
    assert row["vertical"]["mean_return"] == pytest.approx(4.0) and row["vertical"]["success_window_rate"] == 0.75
    assert "| p | 2 | 2.0 (100 %) | 4.0 (75 %) |" in study.table([row], "AUVHeave-v0")
    with pytest.raises(ValueError, match="p on AUVHeave-v0: evaluated on other seeds"):
        study.split_by_group(summary, "AUVHeave-v0", [1, 2, 3], draws)
    with pytest.raises(ValueError, match="no evaluation episode loses a vertical thruster"):
        study.split_by_group(summary, "AUVHeave-v0", [7, 8, 9], [{"group": "horizontal"}] * 3)


def test_the_published_split_is_the_summarys_and_on_the_page():
    data = json.loads(study.OUT.read_text())
    summary = json.loads((study.RESULTS / "summary.json").read_text())
    page = (study.REPO_ROOT / "docs" / "thrusters.md").read_text()
    assert set(data) == {"AUVHeave-v0", "AUVSurvey-v0", "BlueROV2Heave-v0", "BlueROV2Survey-v0"}
    for env_id, (seeds, modes, options) in study.sweep_envs().items():
        assert data[env_id]["seeds"] == seeds and data[env_id]["draws"] == study.failures(env_id, seeds, modes, options)
    assert all(record["draws"] == data["AUVHeave-v0"]["draws"] for record in data.values())  # both vehicles alike
    for env_id, record in data.items():
        assert study.split_by_group(summary, env_id, record["seeds"], record["draws"]) == record["policies"]
        assert study.table(record["policies"], env_id) in page
        groups = np.array([d["group"] for d in record["draws"]])
        assert (groups == "horizontal").sum() == 25  # the split the page's prose states
