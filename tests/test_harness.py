"""The harness: the CEM search, the gains parameterisation, policy-spec resolution, the metric table
shared by evaluate and compare, training's reporting, the almost-global study, the CLI's help texts, and
hyperparameter strings read without eval."""

import json
import shutil

import numpy as np
import pytest
import yaml

from auv_gym.control import GeometricGains
from baselines.cli import build_parser, main, plain_text
from baselines.harness import compare as compare_module
from baselines.harness import specs as specs_module
from baselines.harness.compare import WORST_10, compare, markdown_table
from baselines.harness.evaluation import METRIC_BY_KEY, METRICS, metric_definitions, summary_lines
from baselines.harness.specs import BUILTIN, BUILTIN_TUNED_TABLE, evaluate_spec, resolve, resolve_specs
from baselines.harness.training import model_kwargs, normalize_kwargs, train
from baselines.harness.tuning import (
    cross_entropy,
    geometric_to_vector,
    pid_to_vector,
    vector_to_geometric,
    vector_to_pid,
)
from baselines.policies import GeometricController, PIDController
from baselines.policies.pid import PIDGains
from baselines.policies.rl import parse_literal
from baselines.studies.reproduction import CONVERGED_RAD, almost_global

ENV = "AUVHeave-v0"

# ---------------------------------------- CEM and the gains vectors


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_cross_entropy_finds_a_quadratics_optimum(seed):
    """A weighted quadratic in 6 dimensions (the tuners' size), optimum away from the start: CEM gets
    within 0.15 of it on every axis. The search's std floor (0.05) bounds its resolution: the best draw of
    a population centred on the optimum lies within about 3 floors."""
    optimum = np.array([1.5, -2.0, 0.5, 3.0, -1.0, 0.25])
    weights = np.array([1.0, 2.0, 0.5, 1.0, 4.0, 1.0])
    calls = []

    def objective(z):
        calls.append(z)
        return -float(np.sum(weights * (z - optimum) ** 2))

    z, best, history = cross_entropy(objective, np.zeros(6), population=32, elite=8, iterations=25, seed=seed)
    assert len(calls) == 1 + 25 * 32  # the start, then each population
    assert np.abs(z - optimum).max() < 0.15
    assert best == objective(z) and history[0] == objective(np.zeros(6))
    assert history[-1] == best and np.all(np.diff(history) >= 0)  # the best ever scored, never forgotten


def test_cross_entropy_holds_fixed_entries_at_their_start():
    """Entries named ``fixed`` are the start's in every candidate (exactly: their spread is zero), and the
    free ones still reach the optimum (the same 0.15 as above)."""
    optimum = np.array([1.5, -2.0, 0.5])
    seen = []

    def objective(z):
        seen.append(z.copy())
        return -float(np.sum((z - optimum) ** 2))

    z0 = np.array([0.0, 0.7, 0.0])
    z, _, _ = cross_entropy(objective, z0, population=32, elite=8, iterations=20, fixed=(1,))
    assert all(c[1] == 0.7 for c in seen) and z[1] == 0.7
    assert np.abs(z[[0, 2]] - optimum[[0, 2]]).max() < 0.15


@pytest.mark.parametrize("controller", ["pid", "geometric", "geometric-integral"])
def test_attitude_tuning_searches_only_the_gains_that_act(controller, monkeypatch):
    """On the attitude-only plant every candidate the tuner scores keeps the gains translation would read
    (PID's force gains, the laws' L_nu and N, the integral law's K_ix) at their start, while the others
    vary; episodes are the benchmark's 60 s (1,200 steps). 1e-12 relative: exp(log(g)) round-off."""
    from baselines.harness import tuning

    scored = []

    def record(policy, env_id, seeds, env_kwargs=None):
        scored.append(policy.gains)
        assert env_id == "AUVAttitude-v0" and env_kwargs == {"duration": 60.0}
        return float(len(scored))  # any score: this test is about the candidates, not the optimum

    monkeypatch.setattr(tuning, "mean_return", record)
    result = tuning.tune_mission("attitude", controller, iterations=2, population=4, progress=lambda _: None)
    inert = {"pid": ("kp_force", "kd_force", "ki_force"), "geometric": ("L_nu", "N"),
             "geometric-integral": ("L_nu", "N", "K_ix")}[controller]  # fmt: skip
    acting = {"pid": "kp_torque", "geometric": "L_Omega", "geometric-integral": "K_iQ"}[controller]
    assert len(scored) == 9
    for name in inert:
        for g in scored[1:]:
            np.testing.assert_allclose(getattr(g, name), getattr(scored[0], name), rtol=1e-12, atol=0)
    assert len({np.asarray(getattr(g, acting)).tobytes() for g in scored}) == 9
    assert result["env_options"] == {"duration": 60.0} and result["episode_steps"] == 1200


def test_geometric_gains_vector_round_trip():
    """vector_to_geometric and geometric_to_vector are inverse (to round-off, 1e-12 on O(1) entries)
    on the parameterised family, and the base gains map to the origin; the gains satisfy the law's
    constraints (0 < k1 < k2 < k3) by construction, for any vector."""
    rng = np.random.default_rng(0)
    base = GeometricGains.thesis("heave")
    assert np.allclose(geometric_to_vector(base, base)[:4], 0.0, atol=1e-12)
    for z in rng.normal(scale=2.0, size=(50, 6)):
        g = vector_to_geometric(z, base)
        assert 0 < g.K[0] < g.K[1] < g.K[2]
        assert np.allclose(geometric_to_vector(g, base), z, atol=1e-12, rtol=0)
    # The base itself comes back as the same law (phi_slope folded into K: only their product acts).
    back = vector_to_geometric(geometric_to_vector(base, base), base)
    for name in ("L_nu", "L_Omega", "N"):
        assert np.allclose(getattr(back, name), getattr(base, name), rtol=1e-12)
    assert np.allclose(back.K * back.phi_slope, base.K * base.phi_slope, rtol=1e-12)


def test_pid_gains_vector_round_trip():
    gains = PIDGains(kp_force=120.0, kd_force=80.0, ki_force=3.0, kp_torque=15.0, kd_torque=9.0, ki_torque=0.5)
    back = vector_to_pid(pid_to_vector(gains))
    assert np.allclose(list(vars(back).values()), list(vars(gains).values()), rtol=1e-12, atol=0)
    z = np.random.default_rng(1).normal(size=6)
    assert np.allclose(pid_to_vector(vector_to_pid(z)), z, atol=1e-12)


# ---------------------------------------- policy specs


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """Two auv-gym training runs (one trained, one its copy under another seed's name) in one folder,
    and the progress lines training printed."""
    root = tmp_path_factory.mktemp("runs")
    lines = []
    config = train("ppo", ENV, 300, 0, 2, root / "ppo_s0", progress_bar=False, n_evals=2, progress=lines.append)
    shutil.copytree(root / "ppo_s0", root / "ppo_s1")
    return root, config, lines


def test_builtins_resolve_to_their_controllers():
    for name in BUILTIN:
        r = resolve(name, ENV)
        assert r.label == name and len(r.policies) == 1 and r.options == {}
    assert isinstance(resolve("geometric", ENV).policies[0], GeometricController)
    assert isinstance(resolve("pid", ENV).policies[0], PIDController)
    assert resolve("mine=pid", ENV).label == "mine"
    assert resolve(" spaced = geometric", ENV).label == "spaced"


@pytest.mark.parametrize("env_id", ["AUVHeave-v0", "AUVSurvey-v0", "AUVAttitude-v0", "AUVTrack-v0"])
def test_builtin_tuned_table_names_the_gains_each_controller_uses(env_id):
    """Sweeps record a controller job's inputs by BUILTIN_TUNED_TABLE; it must name what _builtin reads."""
    from dataclasses import asdict

    from auv_gym.control import tuned_entry
    from auv_gym.envs.registry import make_core

    mission = make_core(env_id).mission  # AUVTrack-v0: its first reference's, as its controllers use
    for name, table in BUILTIN_TUNED_TABLE.items():
        if tuned_entry(table, mission) is None:  # AUVTrack-v0 (mission "track"): PID's and the integral law's
            if name == "pid":
                assert resolve(name, env_id).policies[0].gains == PIDGains()  # PID falls back to its defaults
            else:
                with pytest.raises(ValueError, match="no tuned"):
                    resolve(name, env_id)
            continue
        gains = resolve(name, env_id).policies[0].gains
        used = gains.to_dict() if hasattr(gains, "to_dict") else asdict(gains)
        shipped = tuned_entry(table, mission)["gains"]
        assert used.keys() == shipped.keys(), name
        for key, value in shipped.items():  # exact: the controller takes the shipped numbers as they are
            np.testing.assert_array_equal(np.asarray(used[key], float), np.asarray(value, float), f"{name} {key}")
    assert set(BUILTIN_TUNED_TABLE) <= set(BUILTIN)


def test_run_folders_and_globs_are_labelled_by_folder(runs):
    root, _, _ = runs
    assert resolve(f"ppo:{root / 'ppo_s0'}", ENV).label == "ppo:ppo_s0"
    assert resolve(str(root / "ppo_s0"), ENV).label == "ppo:ppo_s0"  # a bare path: the algorithm from the run
    assert resolve(str(root / "ppo_s0" / "model.zip"), ENV).label == "ppo:ppo_s0"  # the final model
    assert resolve(str(root / "ppo_s0" / "best_model.zip"), ENV).label == "ppo:ppo_s0/best_model"
    pooled = resolve(f"ppo:{root}/ppo_s*", ENV)
    # The pool is named by the glob's parent and pattern, not by its first match.
    assert pooled.label == f"ppo:{root.name}/ppo_s*" and len(pooled.policies) == 2
    assert resolve(f"both=ppo:{root}/ppo_s*", ENV).label == "both"
    # A path holding "=" is no label.
    odd = root.parent / f"{root.name}_lr=3e-4"
    shutil.copytree(root / "ppo_s0", odd)
    assert resolve(f"ppo:{odd}", ENV).label == f"ppo:{odd.name}"


def test_a_checkpoint_evaluates_with_its_own_normalisation(runs):
    """A checkpoint of an auv-gym run loads with the run's config and the statistics saved beside it
    (VecNormalize moves on after a checkpoint, so the final ones would misread its observations)."""
    import pickle

    root, _, _ = runs
    checkpoints = sorted((root / "ppo_s0" / "checkpoints").glob("rl_model_*_steps.zip"))
    assert checkpoints, "training wrote no checkpoint"
    first = checkpoints[0]
    resolved = resolve(f"ppo:{first}", ENV)
    assert resolved.label == f"ppo:ppo_s0/{first.stem}"
    policy = resolved.policies[0]
    saved = first.with_name(first.name.replace("rl_model_", "rl_model_vecnormalize_").replace(".zip", ".pkl"))
    with open(saved, "rb") as f:
        np.testing.assert_array_equal(policy.obs_rms.mean, pickle.load(f).obs_rms.mean)
    final = resolve(f"ppo:{root / 'ppo_s0'}", ENV).policies[0]
    assert not np.array_equal(policy.obs_rms.mean, final.obs_rms.mean)
    assert evaluate_spec(f"ppo:{first}", ENV, seeds=[1000])["summary"]["episodes"] == 1
    named = root.parent / "checkpoints"  # a run folder that happens to be called "checkpoints" is a run
    shutil.copytree(root / "ppo_s1", named, dirs_exist_ok=True)
    assert resolve(f"ppo:{named}", ENV).label == "ppo:checkpoints"
    assert resolve(f"ppo:{named / 'model.zip'}", ENV).policies[0].obs_rms is not None
    saved.rename(saved.with_suffix(".moved"))
    try:
        with pytest.raises(ValueError, match="cannot load normalisation .*rl_model_vecnormalize_"):
            resolve(f"ppo:{first}", ENV)
    finally:
        saved.with_suffix(".moved").rename(saved)


def test_pooled_glob_evaluates_every_model(runs):
    root, _, _ = runs
    result = evaluate_spec(f"ppo:{root}/ppo_s*", ENV, seeds=[1000, 1001])
    assert result["models"] == 2 and result["summary"]["episodes"] == 4
    # The two models are copies: the pool holds each seed's episode twice.
    assert np.array_equal(result["episodes"]["seed"], [1000, 1001, 1000, 1001])
    assert np.array_equal(result["episodes"]["return"][:2], result["episodes"]["return"][2:])


@pytest.mark.parametrize(
    "specs, message",
    [
        (["geometric", "pid", "fooo"], "unknown policy 'fooo'"),
        (["geometric", "geometric"], r"labels must be unique, \['geometric'\]"),
        (["a=geometric", "a=pid"], r"labels must be unique, \['a'\]"),
        (["=geometric"], "needs both a label and a spec"),
        (["ppo:no/such/run*"], "no model matches 'no/such/run\\*'"),
    ],
)
def test_bad_specs_fail_before_any_episode(specs, message, monkeypatch, tmp_path):
    """compare resolves every spec before it runs an episode or writes a file."""
    episodes = []
    monkeypatch.setattr(specs_module, "run_episodes", lambda *a, **k: episodes.append(a))
    with pytest.raises(ValueError, match=message):
        compare(ENV, specs, [1000], tmp_path / "out", progress=lambda *_: None)
    assert episodes == [] and not (tmp_path / "out").exists()


def test_trained_run_mismatches_fail(runs, tmp_path):
    root, _, _ = runs
    with pytest.raises(ValueError, match="is a ppo model, not sac"):
        resolve(f"sac:{root / 'ppo_s0'}", ENV)
    with pytest.raises(ValueError, match=f"trained on {ENV}, not AUVSurge-v0"):
        resolve(str(root / "ppo_s0"), "AUVSurge-v0")
    with pytest.raises(ValueError, match=r"labels must be unique, \['ppo:ppo_s0'\]"):
        resolve_specs([str(root / "ppo_s0"), str(root / "ppo_s0" / "model.zip")], ENV)
    # A pool whose models were trained with different env options is refused (each would need its own).
    pool = tmp_path / "pool"
    for name in ("ppo_s0", "ppo_s1"):
        shutil.copytree(root / "ppo_s0", pool / name)
    config = json.loads((pool / "ppo_s1" / "config.json").read_text())
    config["env_options"] = {"action_mode": "residual"}
    (pool / "ppo_s1" / "config.json").write_text(json.dumps(config))
    with pytest.raises(ValueError, match="pooled models differ"):
        resolve(f"ppo:{pool}/ppo_s*", ENV)
    not_a_run = tmp_path / "empty"
    not_a_run.mkdir()
    with pytest.raises(ValueError, match="neither an auv-gym run nor an rl-zoo3 run"):
        resolve(str(not_a_run), ENV)


def test_evaluate_checks_its_spec_before_any_work(monkeypatch, tmp_path, capsys):
    episodes = []
    monkeypatch.setattr(specs_module, "run_episodes", lambda *a, **k: episodes.append(a))
    out = tmp_path / "e.json"
    assert main(["evaluate", "--policy", "fooo", "--env", ENV, "--json", str(out)]) == 2
    assert episodes == [] and not out.exists()
    assert "unknown policy 'fooo'" in capsys.readouterr().err


# ---------------------------------------- metrics: one table for evaluate and compare


def _cells(line: str) -> list[str]:
    return [c.strip() for c in line.strip().strip("|").split("|")]


def test_markdown_table_structure_units_and_values():
    """A column per metric of METRICS, headed by its name and unit, mean ± std as the metric formats it
    (the numbers of the summary), rates in %, and the worst-10% column."""
    results = [evaluate_spec(s, ENV, seeds=[1000, 1001, 1002]) for s in ("geometric", "open-loop")]
    table = markdown_table(results)
    lines = table.splitlines()
    headings = _cells(lines[0])
    assert headings == ["policy", *(m.heading for m in METRICS), f"worst 10% {METRIC_BY_KEY[WORST_10].heading}"]
    units = ("RMS position error (m)", "RMS attitude error (rad)", "control energy (N^2 s)", "peak force (N)",
             "peak torque (Nm)", "success (%)")  # fmt: skip
    assert all(u in headings for u in units)
    assert set(_cells(lines[1])) == {"---"} and len(_cells(lines[1])) == len(headings)
    for line, r in zip(lines[2:4], results, strict=True):
        cells = dict(zip(headings, _cells(line), strict=True))
        s = r["summary"]
        assert cells["policy"] == r["label"]
        for m in METRICS:
            expected = (
                m.format(s[m.summary_key]) if m.rate else f"{m.format(s[m.key]['mean'])} ± {m.format(s[m.key]['std'])}"
            )
            assert cells[m.heading] == expected, m.key
        assert cells[headings[-1]] == METRIC_BY_KEY[WORST_10].format(s[WORST_10]["cvar10"])
    assert "over 3 episodes per policy" in table
    assert results[0]["summary"]["success_rate"] == 1.0 and _cells(lines[2])[headings.index("success (%)")] == "100"


def test_evaluate_and_compare_report_the_same_figures(tmp_path, capsys, monkeypatch):
    """The same policy on the same seeds: evaluate prints, under each metric's heading, the figures
    compare tables; both JSON files carry the same metric definitions and summary."""
    monkeypatch.setattr(compare_module, "_plot", lambda *a, **k: [])  # the figures are test_cli's
    args = ["--env", ENV, "--episodes", "2", "--seed", "1000"]
    assert main(["evaluate", "--policy", "geometric", "--json", str(tmp_path / "e.json"), *args]) == 0
    printed = capsys.readouterr().out
    assert main(["compare", "--policies", "geometric", "--out", str(tmp_path / "c"), *args]) == 0
    evaluated = json.loads((tmp_path / "e.json").read_text())
    compared = json.loads((tmp_path / "c" / f"{ENV}_results.json").read_text())
    assert evaluated["metrics"] == compared["metrics"] == metric_definitions()
    assert evaluated["summary"] == compared["policies"][0]["summary"]
    assert printed.splitlines()[1:] == summary_lines(evaluated["summary"])
    table = (tmp_path / "c" / f"{ENV}_table.md").read_text().splitlines()
    head = next(i for i, line in enumerate(table) if line.startswith("| policy |"))
    row = dict(zip(_cells(table[head]), _cells(table[head + 2]), strict=True))
    for m in METRICS:
        (line,) = [x for x in printed.splitlines() if x.startswith(f"  {m.heading}  ")]
        assert line.split(m.heading, 1)[1].strip().startswith(row[m.heading]), m.key  # same heading, same figures


# ---------------------------------------- training's reporting


def test_training_reports_progress_and_the_steps_that_ran(runs):
    """PPO collects whole rollouts (n_steps 256 x 2 envs): 300 steps asked, 512 ran, and the config says so;
    a line per periodic evaluation reports the evaluation and training returns."""
    root, config, lines = runs
    assert (config["timesteps"], config["requested_timesteps"]) == (512, 300)
    assert json.loads((root / "ppo_s0" / "config.json").read_text())["timesteps"] == 512
    assert len(lines) >= 2 and all("evaluation return" in x and "training episode return" in x for x in lines)


def test_train_command_prints_the_steps_that_ran(tmp_path, capsys, monkeypatch):
    import tempfile

    out, scratch = tmp_path / "run", tmp_path / "tmp"
    scratch.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(scratch))  # where SB3's default logger would make SB3-DATE
    assert main(["train", "--env", ENV, "--timesteps", "300", "--n-envs", "2", "--out", str(out), "--no-progress"]) == 0
    printed = capsys.readouterr().out
    assert "for 512 steps (300 asked" in printed and "evaluation return" in printed
    assert not list(scratch.glob("SB3-*"))  # no empty SB3-DATE folder per run


# ---------------------------------------- hyperparameter strings: literals, never code


def test_shipped_policy_kwargs_parse():
    from importlib import resources

    from torch import nn

    for algo in ("ppo", "sac", "td3"):
        table = yaml.safe_load(resources.files("baselines").joinpath("hyperparams", f"{algo}.yml").read_text())
        for env_id, entry in table.items():
            kwargs = model_kwargs(entry, 6)["policy_kwargs"]
            assert isinstance(kwargs, dict) and "net_arch" in kwargs, (algo, env_id)
    parsed = parse_literal("dict(activation_fn=nn.ELU, net_arch=dict(pi=[64], vf=[64]), ortho_init=False, x=(1, -2.5))",
                           "policy_kwargs")  # fmt: skip
    assert parsed == {
        "activation_fn": nn.ELU,
        "net_arch": {"pi": [64], "vf": [64]},
        "ortho_init": False,
        "x": (1, -2.5),
    }
    assert parse_literal("{'a': None, 'b': 'tanh'}", "k") == {"a": None, "b": "tanh"}
    assert parse_literal("th.nn.SiLU", "k") is nn.SiLU and parse_literal("torch.nn.GELU", "k") is nn.GELU
    as_text = normalize_kwargs({"normalize": "dict(norm_obs=True, norm_reward=False)"})
    assert as_text == {"norm_obs": True, "norm_reward": False}
    assert normalize_kwargs({"normalize": False}) is None and normalize_kwargs({}) == {}


@pytest.mark.parametrize(
    "text, what",
    [
        ("__import__('pathlib').Path({marker!r}).touch()", "the call"),
        ("dict(net_arch=[64], x=open({marker!r}, 'w'))", "the call open"),
        ("().__class__.__base__.__subclasses__()", "the call"),
        ("dict(activation_fn=nn.Module)", "the attribute 'nn.Module'"),
        ("dict(activation_fn=os.system)", "the attribute 'os.system'"),
        ("dict(f=lambda: 0)", "the expression"),
        ("dict(n=10**10**10)", "the expression"),
        ("dict(**{{'a': 1}})", "positional or \\*\\* arguments"),
        ("[x for x in range(3)]", "the expression"),
        ("dict(net_arch=[64, 64]", "cannot parse"),
    ],
)
def test_malicious_policy_kwargs_are_refused(text, what, tmp_path):
    """Hyperparameter strings that would run code under eval are refused with a ValueError naming the key,
    before anything runs or is written: training on such a YAML writes no file."""
    marker = tmp_path / "pwned"
    text = text.format(marker=str(marker))
    with pytest.raises(ValueError, match=f"policy_kwargs: .*{what}"):
        parse_literal(text, "policy_kwargs")
    conf = tmp_path / "ppo.yml"
    conf.write_text(yaml.safe_dump({ENV: {"n_envs": 2, "n_steps": 256, "policy_kwargs": text}}))
    with pytest.raises(ValueError, match="policy_kwargs"):
        train("ppo", ENV, 300, 0, None, tmp_path / "run", hyperparams=str(conf), progress_bar=False)
    assert not marker.exists() and not (tmp_path / "run").exists()


# ---------------------------------------- the almost-global study, the CLI's help


def test_small_almost_global_study_converges():
    """Eight uniformly random initial attitudes (up to near pi), the thesis' gains and velocity errors:
    all reach an attitude error below 1e-3 rad in 20 s (measured: the slowest ends near 1e-7 rad)."""
    r = almost_global("heave", 8, seed=0, duration=20.0)
    assert r["samples"] == 8 and r["duration_s"] == pytest.approx(20.0)
    assert max(r["initial_angle_rad"]) > 2.5  # the draw reaches far from the identity
    assert r["converged_fraction"] == 1.0 and max(r["final_angle_rad"]) < CONVERGED_RAD


def _subparsers(parser):
    import argparse

    (action,) = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    return action.choices


def test_help_texts_show_no_rst_markup():
    parser = build_parser()
    texts = [parser.format_help()] + [p.format_help() for p in _subparsers(parser).values()]
    assert len(texts) > 8
    for text in texts:
        assert "``" not in text and ":mod:`" not in text and ":func:`" not in text and ":class:`" not in text
    assert plain_text("``a`` and :mod:`b.c`, :class:`~d.E`, `f`") == "a and b.c, E, f"
