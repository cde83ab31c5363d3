"""Labels of trained agents: a run folder with a generic name (the shipped ``seed<k>``, the quickstart's
``ppo``) is labelled by its record, so that a table tells agents apart."""

from pathlib import Path

import pytest

pytest.importorskip("stable_baselines3")

from baselines.cli import main  # noqa: E402
from baselines.harness.specs import resolve, resolve_specs  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
AGENTS = ROOT / "agents"


@pytest.mark.parametrize(
    ("spec", "env", "label"),
    [
        ("agents/ppo/residual/AUVSurvey-v0/seed0", "AUVSurvey-v0", "ppo-residual/AUVSurvey-v0/seed0"),
        ("ppo:agents/ppo/direct/AUVHeave-v0/seed3", "AUVHeave-v0", "ppo/AUVHeave-v0/seed3"),
        (
            "agents/sac/residual/AUVHeave-v0/ocean-train/seed1",
            "AUVHeave-v0",
            "sac-residual/AUVHeave-v0/ocean-train/seed1",
        ),  # fmt: skip
        ("agents/td3/direct/AUVHeave-v0/seed0/model.zip", "AUVHeave-v0", "td3/AUVHeave-v0/seed0"),
        ("ppo:agents/ppo/residual/AUVHeave-v0/seed*", "AUVHeave-v0", "ppo-residual/AUVHeave-v0/seed*"),
        ("mine=agents/ppo/direct/AUVHeave-v0/seed0", "AUVHeave-v0", "mine"),
    ],
)
def test_shipped_agents_are_labelled_by_algorithm_mode_env_world_and_seed(monkeypatch, spec, env, label):
    monkeypatch.chdir(ROOT)
    assert resolve(spec, env).label == label


def test_agents_that_were_all_seed0_now_stand_apart(monkeypatch):
    monkeypatch.chdir(ROOT)
    specs = [f"agents/{a}/{m}/AUVHeave-v0/seed0" for a in ("ppo", "sac", "td3") for m in ("direct", "residual")
             if (AGENTS / a / m / "AUVHeave-v0" / "seed0").is_dir()]  # fmt: skip
    specs.append("agents/ppo/residual/AUVHeave-v0/ocean-train/seed0")
    assert len(specs) >= 5
    labels = [r.label for r in resolve_specs(specs, "AUVHeave-v0")]  # would refuse repeated labels
    assert len(set(labels)) == len(labels)


def test_evaluate_prints_the_label(monkeypatch, capsys):
    monkeypatch.chdir(ROOT)
    args = ["evaluate", "--policy", "agents/ppo/residual/AUVHeave-v0/seed0", "--env", "AUVHeave-v0", "--episodes", "1"]
    assert main(args) == 0
    assert capsys.readouterr().out.startswith("ppo-residual/AUVHeave-v0/seed0 on AUVHeave-v0, 1 episodes")
