"""The tuning-world study (baselines/studies/tuning_world.py): its tables are what they say (each search
scored where its name says, at the equal budget), a published cell flies again to the same returns, and
the published page is its JSON."""

import json

import numpy as np
import pytest

from baselines.harness.specs import BUILTIN_TUNED_TABLE
from baselines.studies import REPO_ROOT
from baselines.studies.tuning_world import (
    LAWS,
    MISSIONS,
    TABLES,
    cost_table,
    fly,
    load_table,
    main,
    world_table,
)

PUBLISHED = REPO_ROOT / "docs" / "results" / "tuning_world"


def _published():
    return json.loads((PUBLISHED / "tuning_world.json").read_text())["results"]


@pytest.mark.parametrize("name", list(TABLES))
def test_each_table_holds_every_law_on_every_mission_scored_in_its_world(name):
    table = load_table(TABLES[name])
    for law in LAWS:
        for mission in MISSIONS:
            entry = table[BUILTIN_TUNED_TABLE[law]][mission]
            assert (entry["trials"], entry["seeds_per_trial"], entry["episodes"]) == (32, 3, 96)
            assert entry.get("world", "nominal") == name


def test_a_published_cell_flies_again_to_its_returns():
    # The episodes are deterministic given the seed; 1e-9 relative leaves room for libm's last bits on
    # another CPU (the returns are sums of 800 steps' rewards).
    row = _published()["heave/pid"]
    again = fly("pid", load_table(TABLES["ocean-train"]), "AUVHeave-v0", "ocean", [1000, 1001, 1002])
    np.testing.assert_allclose(again["returns"], row["flights"]["ocean-train"]["ocean"]["returns"][:3], rtol=1e-9)


def test_the_published_page_is_its_json():
    results = _published()
    assert set(results) == {f"{m}/{law}" for m in MISSIONS for law in LAWS}
    text = (PUBLISHED / "tuning_world.md").read_text()
    assert world_table(results) in text and cost_table(results) in text


def test_the_command_line_refuses_no_episodes(capsys):
    assert main(["--episodes", "0", "--out", "unused"]) == 2
    assert "--episodes must be >= 1" in capsys.readouterr().err
