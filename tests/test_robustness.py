"""Robustness curves (baselines/harness/robustness.py): outputs, their consistency with a plain
evaluation, and bad input refused before any episode runs."""

import json

import numpy as np
import pytest

from baselines.harness.robustness import robustness
from baselines.harness.specs import evaluate_spec


def test_curves_files_and_levels(tmp_path):
    """Two policies, severities 0 and 1, three seeds on Mission 1: the JSON, table and figure exist;
    severity 0 reproduces the nominal evaluation exactly and severity 1 the "ocean" one (same seeds,
    same numbers: the harness adds nothing of its own)."""
    seeds = [1000, 1001, 1002]
    payload = robustness(["geometric", "pid"], ["AUVHeave-v0"], [0, 1], seeds, out=tmp_path, log=lambda _: None)
    assert {p.name for p in tmp_path.iterdir()} == {"robustness.json", "robustness.md", "AUVHeave-v0_robustness.png"}
    stored = json.loads((tmp_path / "robustness.json").read_text())
    assert stored["severities"] == [0.0, 1.0] and stored["seeds"] == seeds and "provenance" in stored
    curve = payload["envs"]["AUVHeave-v0"]["geometric"]
    nominal = evaluate_spec("geometric", "AUVHeave-v0", seeds)["episodes"]
    ocean = evaluate_spec("geometric", "AUVHeave-v0", seeds, extra_options={"disturbances": "ocean"})["episodes"]
    assert curve["episodes"]["0"]["return"] == nominal["return"].tolist()
    assert curve["episodes"]["1"]["rms_position_error"] == ocean["rms_position_error"].tolist()
    assert curve["return"]["mean"][0] == pytest.approx(np.mean(nominal["return"]), rel=1e-12)
    assert curve["rms_position_error"]["mean"][1] > curve["rms_position_error"]["mean"][0]
    assert "| geometric |" in (tmp_path / "robustness.md").read_text()


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(severities=[0, -1]), "severity must be a finite number >= 0"),
        (dict(severities=[1, 0]), "distinct and increasing"),
        (dict(severities=[0, 4]), "severity=4 scales 'ocean' out of range"),
        (dict(world="nominal"), "no disturbance to scale"),
        (dict(world="storm"), "unknown disturbances preset"),
        (dict(policies=["geometric", "no-such-policy"]), "no-such-policy"),
        (dict(seeds=[]), "at least one evaluation seed"),
    ],
)
def test_bad_input_fails_before_any_episode(tmp_path, kwargs, message):
    calls = []
    args = dict(policies=["geometric"], envs=["AUVHeave-v0"], severities=[0, 1], seeds=[1000], out=tmp_path / "r",
                log=calls.append)  # fmt: skip
    with pytest.raises(ValueError, match=message):
        robustness(**{**args, **kwargs})
    assert calls == [] and not (tmp_path / "r").exists()


def test_env_placeholder_names_each_missions_own_agents(tmp_path):
    """``{env}`` in a spec is the env id: one label covers each mission's shipped agents (pooled seeds),
    and the severity-1 level reproduces the published "ocean" evaluation of those agents exactly (on
    the same 20 seeds: a network's float32 batch arithmetic depends on the batch size)."""
    from pathlib import Path

    root = Path(__file__).resolve().parent.parent
    spec = f"ppo-residual=ppo:{root}/agents/ppo/residual/{{env}}/seed0"
    envs = ["AUVHeave-v0", "AUVSurge-v0"]
    payload = robustness([spec], envs, [1], range(1000, 1020), out=tmp_path, log=lambda _: None)
    for env in envs:
        published = json.loads((root / "agents/ppo/residual" / env / "seed0/evaluation.json").read_text())
        ocean = published["worlds"]["ocean"]["episodes"]["return"]
        assert payload["envs"][env]["ppo-residual"]["episodes"]["1"]["return"] == ocean, env
        assert payload["envs"][env]["ppo-residual"]["models"] == 1


def _ablation_script():
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parent.parent / "scripts" / "ablate_disturbances.py"
    spec = importlib.util.spec_from_file_location("ablate_disturbances", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_ablation_worlds_differ_from_their_ends_by_one_part():
    from auv_gym.disturbances import PRESETS

    ablation = _ablation_script()
    columns = dict(ablation.worlds("ocean"))
    assert len(columns) == 2 + 2 * len(ablation.PARTS) and columns["nominal"] is None
    ocean = PRESETS["ocean"]
    for part in ablation.PARTS:
        alone, without = columns[f"+{part}"], columns[f"ocean-{part}"]
        assert [p for p in ablation.PARTS if getattr(alone, p) is not None] == [part]
        assert getattr(alone, part) == getattr(ocean, part) and getattr(without, part) is None
        assert all(getattr(without, p) == getattr(ocean, p) for p in ablation.PARTS if p != part)


def test_ablation_ends_reproduce_the_plain_evaluations_and_the_page_its_json():
    """The nominal and ocean columns are the plain evaluations (nothing of its own); the shipped
    ablation.md is the table of the shipped ablation.json."""
    from pathlib import Path

    ablation = _ablation_script()
    seeds = [1000, 1001]
    row = ablation.ablate(["geometric-tuned"], ["AUVHeave-v0"], seeds, log=lambda _: None)["AUVHeave-v0"]
    row = row["geometric-tuned"]
    nominal = evaluate_spec("geometric-tuned", "AUVHeave-v0", seeds)["episodes"]["return"]
    ocean = evaluate_spec("geometric-tuned", "AUVHeave-v0", seeds, extra_options={"disturbances": "ocean"})
    assert row["nominal"]["mean"] == pytest.approx(np.mean(nominal), rel=1e-12)
    assert row["ocean"]["mean"] == pytest.approx(np.mean(ocean["episodes"]["return"]), rel=1e-12)
    shipped = Path(__file__).resolve().parent.parent / "docs" / "results" / "ablation"
    payload = json.loads((shipped / "ablation.json").read_text())
    expected = ablation.markdown(payload["envs"], payload["world"], payload["seeds"])
    assert (shipped / "ablation.md").read_text() == expected
