"""Robustness curves (baselines/studies/robustness.py): outputs, their consistency with a plain
evaluation, and bad input refused before any episode runs."""

import json

import numpy as np
import pytest

from baselines.harness.specs import evaluate_spec, resolve_on_envs
from baselines.studies import ablation
from baselines.studies.robustness import robustness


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
    and the severity-1 level is exactly the "ocean" evaluation of those agents on this machine (on the
    same 20 seeds: a network's float32 batch arithmetic depends on the batch size). Against the
    published numbers themselves, which another CPU family reproduces only within a tolerance, the
    replay tests of test_published_results.py check."""
    from pathlib import Path

    root = Path(__file__).resolve().parent.parent
    spec = f"ppo-residual=ppo:{root}/agents/ppo/residual/{{env}}/seed0"
    envs = ["AUVHeave-v0", "AUVSurge-v0"]
    payload = robustness([spec], envs, [1], range(1000, 1020), out=tmp_path, log=lambda _: None)
    for env in envs:
        folder = root / "agents/ppo/residual" / env / "seed0"
        published = json.loads((folder / "evaluation.json").read_text())["worlds"]["ocean"]
        assert published["seeds"] == list(range(1000, 1020))
        ocean = evaluate_spec(f"ppo:{folder}", env, published["seeds"], extra_options={"disturbances": "ocean"})
        assert payload["envs"][env]["ppo-residual"]["episodes"]["1"]["return"] == ocean["episodes"]["return"].tolist()
        assert payload["envs"][env]["ppo-residual"]["models"] == 1


def test_ablation_worlds_differ_from_their_ends_by_one_part():
    from auv_gym.disturbances import PRESETS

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


def test_pooled_agents_count_their_models(tmp_path):
    from pathlib import Path

    root = Path(__file__).resolve().parent.parent
    spec = f"ppo=ppo:{root}/agents/ppo/direct/{{env}}/seed[01]"
    payload = robustness([spec, "pid"], ["AUVHeave-v0"], [1], [1000, 1001], out=tmp_path, log=lambda _: None)
    curves = payload["envs"]["AUVHeave-v0"]
    assert curves["ppo"]["models"] == 2 and curves["ppo"]["trained"] and not curves["pid"]["trained"]
    assert len(curves["ppo"]["episodes"]["1"]["return"]) == 4  # 2 models x 2 seeds
    table = (tmp_path / "robustness.md").read_text()
    assert "| ppo (2 models) |" in table and "| pid |" in table


def test_ablation_pools_models_and_each_column_is_its_world():
    """A pool's per-model means are each agent's own evaluation; the +actuators column is the nominal
    world with the ocean's thrusters alone."""
    from pathlib import Path

    from auv_gym.disturbances import PRESETS, Disturbances

    root = Path(__file__).resolve().parent.parent
    seeds = [1000, 1001]
    spec = f"td3=td3:{root}/agents/td3/direct/{{env}}/ocean-train/seed[01]"
    row = ablation.ablate([spec], ["AUVHeave-v0"], seeds, log=lambda _: None)["AUVHeave-v0"]["td3"]
    lag = Disturbances(actuators=PRESETS["ocean"].actuators)
    for k in (0, 1):
        agent = spec.split("=", 1)[1].replace("{env}", "AUVHeave-v0").replace("seed[01]", f"seed{k}")
        alone = evaluate_spec(agent, "AUVHeave-v0", seeds, extra_options={"disturbances": lag})
        assert row["+actuators"]["per_model"][k] == pytest.approx(np.mean(alone["episodes"]["return"]), rel=1e-12)


def test_policies_on_envs_refuse_label_collisions_and_typos_and_skip_only_missing_agents():
    """What the ablation and the robustness curves resolve their policies with (specs.resolve_on_envs)."""
    from pathlib import Path

    agents = Path(__file__).resolve().parent.parent / "agents"
    direct, residual = f"ppo:{agents}/ppo/direct/{{env}}/seed*", f"ppo:{agents}/ppo/residual/{{env}}/seed*"
    # Run folders are labelled by what they hold (algorithm, mode, env, seed), so these two differ ...
    labels = [r.label for r in resolve_on_envs([direct, residual], ["AUVHeave-v0"])["AUVHeave-v0"]]
    assert labels == ["ppo/AUVHeave-v0/seed*", "ppo-residual/AUVHeave-v0/seed*"]
    with pytest.raises(ValueError, match="policy labels must be unique"):  # ... and a label given twice is refused
        resolve_on_envs([f"ppo={direct}", f"ppo={residual}"], ["AUVHeave-v0"])
    with pytest.raises(ValueError, match="matches no agents on any env"):
        resolve_on_envs([f"ppo:{agents}/ppo/dirct/{{env}}/seed*"], ["AUVHeave-v0", "AUVSurge-v0"])
    resolved = resolve_on_envs([f"r={residual}", "pid"], ["AUVHeave-v0", "AUVAttitude-v0"])
    assert [r.label for r in resolved["AUVHeave-v0"]] == ["r", "pid"]
    assert [r.label for r in resolved["AUVAttitude-v0"]] == ["pid"]  # no residual agents on attitude
