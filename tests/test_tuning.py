"""The controllers' Optuna tuner (baselines/harness/tuning.py, method "optuna") and the vehicle-aware tuned
entries (auv_gym/control.py): a tiny search improves a deliberately bad start and states its budget; the
BlueROV2 reads its own entries and ODIN its first edition's; bad input names the parameter."""

from __future__ import annotations

import json

import numpy as np
import pytest

from auv_gym import control
from auv_gym.control import DEFAULT_VEHICLE, GeometricGains, tuned_entry, tuned_table, vehicle_of
from auv_gym.envs.registry import make_core
from baselines.harness import tuning
from baselines.harness.specs import resolve
from baselines.harness.sweep_spec import job_inputs

pytest.importorskip("optuna")
pytest.importorskip("cmaes")


@pytest.fixture
def quiet(monkeypatch):
    """Skip importing torch for the provenance's versions (what the other tuning tests do)."""
    monkeypatch.setattr(tuning, "provenance", lambda seeds: {"seeds": seeds})


# --------------------------------------------------------------------------- the search itself


def test_optuna_search_holds_fixed_entries_and_prunes_invalid_candidates():
    """On a quadratic with its optimum at 1: the first trial is the start, the fixed entry never moves (to
    the bit), a -inf candidate is pruned (counted, never best), and the best value only rises."""
    seen = []

    def objective(z):
        seen.append(z.copy())
        if len(seen) == 3:
            return -np.inf  # a candidate outside the valid set
        return -float(np.sum((z - 1.0) ** 2))

    z0 = np.array([0.0, 0.25, -0.5])
    z, best, history = tuning.optuna_search(objective, z0, trials=12, fixed=(1,), seed=0)
    assert len(seen) == 12 and len(history) == 12
    np.testing.assert_array_equal(seen[0], z0)  # the start is the first trial
    assert all(s[1] == 0.25 for s in seen) and z[1] == 0.25
    assert history == sorted(history) and np.isfinite(history).all()
    assert best == history[-1] > history[0] == -float(np.sum((z0 - 1.0) ** 2))


def test_optuna_tuner_improves_a_bad_start_on_a_tiny_budget(quiet):
    """geometric-integral started from the thesis' heave gains weakened 100-fold: 6 trials x 2 seeds of 2 s
    episodes (40 steps) beat the start, and the entry states its budget (trials, episodes, env steps)."""
    weak = GeometricGains.thesis("heave")
    bad = {"L_nu": (weak.L_nu / 100).tolist(), "L_Omega": (weak.L_Omega / 100).tolist(),
           "N": (weak.N / 100).tolist(), "K": (weak.K * weak.phi_slope / 100).tolist(), "phi_slope": 1.0}  # fmt: skip
    result = tuning.tune_mission("heave", "geometric-integral", method="optuna", trials=6, seeds_per_trial=2,
                                 start_gains=bad, episode_duration=2.0, progress=lambda _: None)  # fmt: skip
    assert result["method"] == "optuna-cmaes" and result["vehicle"] == DEFAULT_VEHICLE
    assert result["train_mean_return"] > result["start_mean_return"] + 1.0  # returns here are ~10-40
    assert result["history"][0] == result["start_mean_return"] and len(result["history"]) == 6
    assert result["train_seeds"] == [0, 1] and result["episode_steps"] == 40
    assert result["trials"] == result["evaluations"] == 6 and result["episodes"] == 12
    assert result["env_steps"] == 12 * 40  # no episode ends early at these gains


def test_tune_all_writes_vehicle_tables_and_resumes(tmp_path, quiet):
    """Optuna on the BlueROV2 writes under "vehicles" of a fresh (empty) file, leaves ODIN's top level
    alone, and a resumed run skips what is done."""
    out = tmp_path / "gains.json"
    kwargs = dict(method="optuna", trials=2, seeds_per_trial=1, vehicle="bluerov2-heavy", out=out,
                  episode_duration=1.0)  # fmt: skip
    tuning.tune_all(("heave",), ("pid",), progress=lambda _: None, **kwargs)
    written = json.loads(out.read_text())
    assert set(written) == {"vehicles"}
    entry = written["vehicles"]["bluerov2-heavy"]["pid"]["heave"]
    assert entry["env_id"] == "BlueROV2Heave-v0" and entry["episodes"] == 2
    before = out.read_text()
    messages = []
    tuning.tune_all(("heave",), ("pid",), progress=messages.append, resume=True, **kwargs)
    assert messages == [f"pid heave: already in {out}, skipped (resume)"] and out.read_text() == before


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"method": "bogus"}, "method must be one of"),
        ({"method": "optuna", "trials": 0}, "trials must be an integer >= 1"),
        ({"method": "optuna", "seeds_per_trial": 0}, "seeds_per_trial must be an integer >= 1"),
        ({"method": "optuna", "vehicle": "nautilus"}, "vehicle"),
        ({"method": "gradient", "controllers": ("geometric",), "vehicle": "bluerov2-heavy"}, "vehicle 'odin'"),
    ],
)
def test_bad_tuning_input_names_the_parameter(kwargs, match, tmp_path):
    kwargs = {"controllers": ("pid",), **kwargs}
    with pytest.raises(ValueError, match=match):
        tuning.tune_all(("heave",), out=tmp_path / "never.json", **kwargs)
    assert not (tmp_path / "never.json").exists()


def test_bad_search_input_names_the_parameter():
    with pytest.raises(ValueError, match="seeds_per_trial must be at most 8"):
        tuning.tune_mission("heave", "pid", method="optuna", seeds_per_trial=9)
    with pytest.raises(ValueError, match="trials must be an integer >= 1"):
        tuning.optuna_search(lambda z: 0.0, np.zeros(2), trials=0)
    with pytest.raises(ValueError, match="method must be 'cem' or 'optuna'"):
        tuning.tune_mission("heave", "pid", method="tpe")


def test_cli_tune_rejects_zero_trials(capsys):
    from baselines.cli import main

    assert main(["tune", "--method", "optuna", "--trials", "0"]) != 0
    assert "argument --trials: must be > 0" in capsys.readouterr().err


def test_cli_tune_scores_the_world_it_is_given(monkeypatch, tmp_path):
    """``--disturbances`` reaches the search as its world (docs/tuning.md: gains scored without the thrusters'
    lag lose the ocean), and the default stays the nominal world of the shipped gains."""
    from baselines.cli import main

    calls = []
    monkeypatch.setattr(tuning, "tune_all", lambda *args, **kwargs: calls.append(kwargs))
    out = str(tmp_path / "gains.json")
    command = ["tune", "--method", "optuna", "--missions", "attitude", "--out", out]
    assert main([*command, "--disturbances", "ocean-train"]) == 0
    assert main(command) == 0
    assert [c["disturbances"] for c in calls] == ["ocean-train", None]


def test_resume_skips_only_entries_scored_in_the_same_world():
    """An entry scored in ocean-train is not the nominal search's (nor the reverse): ``--resume`` re-tunes it."""
    optuna = {"method": "optuna-cmaes", "trials": 32, "seeds_per_trial": 3}
    assert tuning._same_budget(optuna, "optuna", 32, 3, 0)
    assert not tuning._same_budget({**optuna, "world": "ocean-train"}, "optuna", 32, 3, 0)
    assert tuning._same_budget({**optuna, "world": "ocean-train"}, "optuna", 32, 3, 0, "ocean-train")
    assert not tuning._same_budget(optuna, "optuna", 32, 3, 0, "ocean-train")


def test_the_nominal_world_has_one_name_in_a_table(monkeypatch, tmp_path):
    """``--disturbances nominal`` (or ``none``) tunes as no option does: the entry records no world, so
    ``--resume`` and the published nominal entries agree."""
    seen = []

    def fake_tune_mission(mission, controller, **kwargs):
        seen.append(kwargs["disturbances"])
        return {"gains": {}, "provenance": {}, "start_mean_return": 0.0, "train_mean_return": 0.0}

    monkeypatch.setattr(tuning, "tune_mission", fake_tune_mission)
    for name in ("nominal", "none", None):
        tuning.tune_all(("heave",), ("pid",), out=tmp_path / f"{name}.json", method="optuna", disturbances=name,
                        progress=lambda _: None)  # fmt: skip
    assert seen == [None, None, None]
    assert "world" not in json.loads((tmp_path / "nominal.json").read_text())["procedure"]


def test_cli_tune_refuses_a_world_for_the_nmpc(capsys):
    from baselines.cli import main

    assert main(["tune", "--method", "optuna", "--controllers", "nmpc", "--disturbances", "ocean-train"]) != 0
    assert "nominal world only" in capsys.readouterr().err


# --------------------------------------------------------------------------- vehicle-aware entries


def test_vehicle_of_reads_the_vehicle_from_a_core_or_a_mission():
    rov = make_core("BlueROV2Heave-v0")
    assert vehicle_of(rov) == vehicle_of(rov.mission) == "bluerov2-heavy"
    odin = make_core("AUVSurvey-v0")  # the survey's own ODIN variant (its buoyancy)
    assert vehicle_of(odin) == vehicle_of(odin.mission) == vehicle_of("survey") == DEFAULT_VEHICLE


def test_vehicle_aware_lookup_on_a_table_of_both(monkeypatch):
    """A BlueROV2 core reads the BlueROV2's entry, ODIN's core and ODIN's mission name the top level's, and a
    vehicle without an entry gets None (never another vehicle's gains)."""
    table = {"pid": {"heave": {"gains": {"kp_force": 1.0}}},
             "vehicles": {"bluerov2-heavy": {"pid": {"heave": {"gains": {"kp_force": 2.0}}}}}}  # fmt: skip
    monkeypatch.setattr(control, "tuned_table", lambda: table)
    assert tuned_entry("pid", make_core("BlueROV2Heave-v0"))["gains"] == {"kp_force": 2.0}
    assert tuned_entry("pid", make_core("BlueROV2Heave-v0").mission)["gains"] == {"kp_force": 2.0}
    assert tuned_entry("pid", make_core("AUVHeave-v0"))["gains"] == {"kp_force": 1.0}
    assert tuned_entry("pid", "heave")["gains"] == {"kp_force": 1.0}
    assert tuned_entry("pid", "heave", "bluerov2-heavy")["gains"] == {"kp_force": 2.0}
    assert tuned_entry("pid", make_core("BlueROV2Surge-v0")) is None
    with pytest.raises(ValueError, match="vehicle"):
        tuned_entry("pid", "heave", "nautilus")


def test_shipped_tables_odin_unchanged_and_bluerov2_read_by_its_ids():
    """ODIN's lookups give the top level's entries (the first edition's, by their CEM procedure); the
    BlueROV2 ids' built-in controllers take the BlueROV2's own entries, exactly, and a sweep records them."""
    table = tuned_table()
    assert table["procedure"].startswith("cross-entropy method")
    for controller in control.TUNED_TABLES:
        assert tuned_entry(controller, make_core("AUVHeave-v0")) == table[controller]["heave"]
        assert "method" not in table[controller]["heave"]  # CEM entries, as published
    rov = table["vehicles"]["bluerov2-heavy"]
    for name, key in (("geometric-tuned", "geometric"), ("pid", "pid"), ("geometric-integral", "geometric-integral")):
        policy = resolve(name, "BlueROV2Survey-v0").policies[0].policy  # through the allocator
        gains = policy.gains.to_dict() if hasattr(policy.gains, "to_dict") else vars(policy.gains)
        for k, value in rov[key]["survey"]["gains"].items():
            np.testing.assert_array_equal(np.asarray(gains[k], float), np.asarray(value, float), f"{name} {k}")
        recorded = job_inputs({"kind": "controller", "env": "BlueROV2Survey-v0", "env_options": {}, "policy": name})
        assert recorded == {"tuned_gains": {key: rov[key]["survey"]["gains"]}}
    odin = job_inputs({"kind": "controller", "env": "AUVSurvey-v0", "env_options": {}, "policy": "pid"})
    assert odin == {"tuned_gains": {"pid": table["pid"]["survey"]["gains"]}}
    # A residual agent's base law is the vehicle's own tuned law (auv_gym/envs/core.py), and so is its record.
    residual = {"kind": "train", "env": "BlueROV2Survey-v0", "env_options": {}, "mode": "residual"}
    assert job_inputs(residual) == {"residual_gains": rov["geometric"]["survey"]["gains"]}
