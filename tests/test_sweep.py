"""Sweeps on Ray (auv-gym sweep) and the hyperparameter search (auv-gym tune-rl), on a local Ray of 2 CPUs:
a 4-run grid completes, a failing run is retried, a worker death is retried, a re-run skips everything in
seconds, Ctrl-C keeps finished runs, and every bad input is a one-line error with exit 2 before Ray starts."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from baselines.cli import main
from baselines.harness import aggregates, ray_runtime
from baselines.harness import sweep as sw

ROOT = Path(__file__).resolve().parents[1]
SMOKE = ROOT / "sweeps" / "smoke.yml"
SMOKE_RUNS = [f"ppo/{m}/AUVHeave-v0/nominal/seed{s}" for m in ("direct", "residual") for s in (0, 1)]


def write_spec(tmp_path, name="spec.yml", **spec) -> Path:
    base = {"algos": ["ppo"], "envs": ["AUVHeave-v0"], "seeds": [0], "timesteps": 1024, "n_envs": 4, "n_evals": 1,
            "evaluate": {"episodes": 2}}  # fmt: skip
    base.update(spec)
    path = tmp_path / name
    path.write_text(yaml.safe_dump({k: v for k, v in base.items() if v is not None}))
    return path


# --------------------------------------------------------------------------- no Ray needed


@pytest.fixture
def no_ray(monkeypatch):
    """Fail the test if anything tries to start or join Ray."""

    def refuse(*args, **kwargs):
        raise AssertionError("Ray was started")

    monkeypatch.setattr(sw, "init_ray", refuse)


BAD_SPECS = [
    ({"algoz": ["ppo"]}, "unknown key 'algoz'"),
    ({"algos": []}, "algos must be a non-empty list"),
    ({"exclude": [{"algo": "ppo"}]}, "the grid is empty"),
    ({"timesteps": 0}, "timesteps must be an integer >= 1"),
    ({"timesteps": {"ppo": -5}}, "timesteps.ppo must be an integer >= 1"),
    ({"resources": {"cpus": 0}}, "resources.cpus must be a finite number > 0"),
    ({"resources": {"gpus": 1}}, "unknown key resources.gpus"),
    ({"algos": ["a2c"]}, "algos: unknown algorithm 'a2c'"),
    ({"envs": ["AUVFoo-v0"]}, "envs: unknown environment 'AUVFoo-v0'"),
    ({"modes": ["hybrid"]}, "modes: unknown mode 'hybrid'"),
    ({"worlds": ["mars"]}, "worlds: unknown world 'mars'"),
    ({"evaluate": {"episodes": 0}}, "evaluate.episodes must be an integer >= 1"),
    ({"hyperparams": {"ppo": {"learning_rat": 1e-3}}}, "unknown key hyperparams.ppo.learning_rat"),
    ({"hyperparams": {"ppo": "missing.yml"}}, "hyperparams.ppo: no file"),
    ({"retries": -1}, "retries must be an integer >= 0"),
]


@pytest.mark.parametrize(("spec", "message"), BAD_SPECS, ids=[m.split(" ")[0] for _, m in BAD_SPECS])
def test_bad_spec_is_one_line_exit_2_nothing_started(tmp_path, capsys, no_ray, spec, message):
    out = tmp_path / "out"
    rc = main(["sweep", str(write_spec(tmp_path, **spec)), "--out", str(out), "--no-progress"])
    err = capsys.readouterr().err
    assert rc == 2
    assert err.count("\n") == 1 and err.startswith("auv-gym: error: ") and message in err, err
    assert not out.exists()


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--address", "ray://127.0.0.1:1"], "--address ray://127.0.0.1:1: unreachable"),
        (["--address", "nonsense"], "--address must be auto, HOST:PORT or ray://HOST:PORT"),
        (["--num-cpus", "1"], "resources.cpus = 2 exceeds the 1 CPUs"),
        (["--max-concurrent", "0"], "--max-concurrent: must be > 0"),
    ],
)
def test_bad_arguments_are_one_line_exit_2(tmp_path, capsys, no_ray, args, message):
    out = tmp_path / "out"
    spec = write_spec(tmp_path, resources={"cpus": 2})
    assert main(["sweep", str(spec), "--out", str(out), "--no-progress", *args]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err, err
    assert not out.exists()


def test_missing_and_invalid_yaml(tmp_path, capsys, no_ray):
    assert main(["sweep", str(tmp_path / "none.yml"), "--out", str(tmp_path / "o")]) == 2
    assert "no sweep spec at" in capsys.readouterr().err
    bad = tmp_path / "bad.yml"
    bad.write_text("algos: [ppo\n")
    assert main(["sweep", str(bad), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "is not valid YAML" in err


def test_dry_run_prints_the_grid_and_starts_nothing(tmp_path, capsys, no_ray):
    assert main(["sweep", str(SMOKE), "--out", str(tmp_path / "o"), "--dry-run"]) == 0
    text = capsys.readouterr().out
    assert all(run in text for run in SMOKE_RUNS) and "5 jobs: 0 done, 0 stale (rerun), 5 to run" in text
    assert not (tmp_path / "o").exists()


def test_benchmark_spec_is_the_grid_of_the_comparison():
    s = sw.load_sweep(ROOT / "sweeps" / "benchmark.yml")
    train = [j.config for j in s.jobs if j.kind == "train"]
    # direct: 3 algos x 4 envs; residual: ppo, sac x 3 SE(3) envs; x 2 training worlds x 5 seeds
    assert len(train) == (3 * 4 + 2 * 3) * 2 * 5
    assert not any(c["mode"] == "residual" and (c["algo"] == "td3" or c["env"] == "AUVAttitude-v0") for c in train)
    assert sum(j.kind == "controller" for j in s.jobs) == 5 * 4  # every controller on every mission
    assert {c["seed"] for c in train} == set(range(5)) and {c["world"] for c in train} == {"nominal", "ocean-train"}
    assert train[0]["evaluate"] == {"episodes": 20, "seed": 1000, "worlds": ["nominal", "ocean"]}


def test_config_hash_is_canonical_and_markers_decide_the_status(tmp_path):
    assert sw.config_hash({"a": 1, "b": [1, 2]}) == sw.config_hash({"b": [1, 2], "a": 1})
    assert sw.config_hash({"a": 1}) != sw.config_hash({"a": 2})
    job = sw.load_sweep(write_spec(tmp_path)).jobs[0]
    assert sw.job_status(tmp_path, job) == "todo"
    (tmp_path / job.path).mkdir(parents=True)
    (tmp_path / job.path / sw.MARKER).write_text(json.dumps({"config_hash": job.hash}))
    assert sw.job_status(tmp_path, job) == "done"
    (tmp_path / job.path / sw.MARKER).write_text(json.dumps({"config_hash": "0" * 64}))
    assert sw.job_status(tmp_path, job) == "stale"
    (tmp_path / job.path / sw.MARKER).write_text("{trunc")
    assert sw.job_status(tmp_path, job) == "stale"


def test_hyperparams_file_and_overrides_enter_the_config(tmp_path):
    (tmp_path / "hp.yml").write_text(yaml.safe_dump({"AUVHeave-v0": {"n_envs": 2, "learning_rate": 1e-4}}))
    s = sw.load_sweep(write_spec(tmp_path, modes=["direct", "residual"], n_envs=None,
                                 hyperparams={"ppo": "hp.yml", "ppo/residual": {"gamma": 0.95}}))  # fmt: skip
    direct, residual = (j.config for j in s.jobs)
    assert direct["hyperparams"] == {"n_envs": 2, "learning_rate": 1e-4} and direct["n_envs"] == 2
    assert residual["hyperparams"]["gamma"] == 0.95 and residual["n_envs"] == 16  # shipped entry + override


def test_iqm_is_rliables_and_the_ci_is_reproducible():
    from rliable import metrics

    rng = np.random.default_rng(0)
    for n in range(1, 12):
        x = rng.normal(size=(n, 1))
        # same trimmed values, summed in another order: equal to rounding (1e-12)
        assert abs(aggregates.iqm(x) - metrics.aggregate_iqm(x)) < 1e-12
    scores = [10.0, 12.0, 11.0, 30.0, 9.0]
    point, ci = sw.iqm_ci(scores)
    assert point == pytest.approx(11.0, abs=1e-12)  # trims 9 and 30: mean of 10, 11, 12
    assert ci[0] <= point <= ci[1] and (point, ci) == sw.iqm_ci(scores)


# --------------------------------------------------------------------------- on a local Ray of 2 CPUs


@pytest.fixture(scope="module")
def local_ray():
    """One local Ray of 2 CPUs for the module (sweeps reuse an initialised Ray and leave it running)."""
    import ray

    assert ray_runtime.init_ray(None, 2)  # the local Ray a sweep starts, here for the whole module
    yield
    ray.shutdown()


@pytest.fixture(scope="module")
def smoke_out(local_ray, tmp_path_factory):
    out = tmp_path_factory.mktemp("smoke")
    start = time.time()
    assert main(["sweep", str(SMOKE), "--out", str(out), "--no-progress"]) == 0
    print(f"smoke sweep: {time.time() - start:.0f} s")
    return out


def test_grid_of_four_runs_completes(smoke_out):
    s = sw.load_sweep(SMOKE)
    for job in s.jobs:
        folder = smoke_out / job.path
        assert json.loads((folder / sw.MARKER).read_text())["config_hash"] == job.hash
        assert (folder / "evaluation.json").exists()
    for run in SMOKE_RUNS:
        folder = smoke_out / run
        assert (folder / "model.zip").exists() and (folder / "config.json").exists()
        assert not (folder / "checkpoints").exists()  # dropped unless the spec keeps them
        config = json.loads((folder / "config.json").read_text())
        assert config["timesteps"] == 2048
        # The sweep's command, not the Ray worker's argv, is what the agent's provenance records.
        assert config["provenance"]["command"] == f"auv-gym sweep {SMOKE} --out {smoke_out} (job {run})"
    summary = json.loads((smoke_out / "summary.json").read_text())
    by_policy = {e["policy"]: e for e in summary["entries"]}
    assert set(by_policy) == {"ppo", "ppo-residual", "geometric-tuned"}
    ppo = by_policy["ppo"]
    assert ppo["train_seeds"] == [0, 1] and ppo["eval_seeds"] == [1000, 1001, 1002] and len(ppo["per_seed_return"]) == 2
    assert ppo["agents"] == SMOKE_RUNS[:2] and ppo["ci95_return"][0] <= ppo["iqm_return"] <= ppo["ci95_return"][1]
    assert by_policy["geometric-tuned"]["algo"] is None and by_policy["geometric-tuned"]["train_seeds"] is None
    for key in ("iqm_rms_position_error", "ci95_rms_attitude_error", "per_seed_rms_attitude_error"):
        assert key in ppo
    text = (smoke_out / "results.md").read_text()
    assert "| ppo-residual | nominal | 2 |" in text and "figures/AUVHeave-v0_learning_curves.png" in text
    assert (smoke_out / "figures" / "AUVHeave-v0_learning_curves.png").exists()


def test_rerun_skips_everything_and_recomputes_nothing(smoke_out, monkeypatch, capsys):
    """What makes a re-run take seconds, checked as events (a wall-clock bound would race a loaded
    machine): nothing trains, and the unchanged results are neither recomputed nor rewritten."""
    monkeypatch.setattr(sw, "init_ray", lambda *a: pytest.fail("a re-run started Ray"))
    monkeypatch.setattr(aggregates, "summary_entries", lambda *a: pytest.fail("a re-run recomputed the results"))
    written = {name: (smoke_out / name).stat().st_mtime_ns for name in ("summary.json", "results.md")}
    report = sw.run_sweep(SMOKE, smoke_out, progress=False)
    assert report["done"] == 0 and report["skipped"] == 5 and not report["failed"]
    assert {name: (smoke_out / name).stat().st_mtime_ns for name in written} == written
    assert "5 skipped" in capsys.readouterr().out


def test_retuned_gains_make_exactly_the_jobs_that_read_them_stale(smoke_out, monkeypatch):
    """Each marker records the tuned gains its job read (a spec's hash cannot see them); new gains for the
    heave law make geometric-tuned and the residual runs stale, and leave the direct runs done."""
    import copy

    from auv_gym import control

    s = sw.load_sweep(SMOKE)
    heave = control.tuned_table()["geometric"]["heave"]["gains"]
    marker = json.loads((smoke_out / "controllers/geometric-tuned/AUVHeave-v0" / sw.MARKER).read_text())
    assert marker["inputs"] == {"tuned_gains": {"geometric": heave}}
    residual = json.loads((smoke_out / SMOKE_RUNS[2] / sw.MARKER).read_text())
    assert residual["inputs"] == {"residual_gains": heave}  # as training recorded it in config.json
    assert json.loads((smoke_out / SMOKE_RUNS[0] / sw.MARKER).read_text())["inputs"] == {}
    table = copy.deepcopy(control.tuned_table())
    table["geometric"]["heave"]["gains"]["K"] = [1.0, 2.0, 3.5]
    monkeypatch.setattr(control, "tuned_table", lambda: table)
    stale = {j.path for j in s.jobs if sw.job_status(smoke_out, j) == "stale"}
    assert stale == {"controllers/geometric-tuned/AUVHeave-v0", *SMOKE_RUNS[2:]}  # the residual runs
    assert all(sw.job_status(smoke_out, j) == "done" for j in s.jobs if j.path not in stale)


def test_job_inputs_name_the_table_each_job_reads(tmp_path, monkeypatch):
    """PID and geometric-integral read their tables by mission name, the geometric laws by gain set; a
    residual run whose spec names its gains, and a direct run, read none. A marker from before markers
    recorded inputs is judged by the run's config.json (training records the base law there); an old
    tuned controller's is unknown, so it reruns."""
    from auv_gym import control

    table = {"pid": {"surge": {"gains": {"kp_force": 1.0}}}, "geometric": {"survey": {"gains": {"K": [1, 2, 3]}}}}
    monkeypatch.setattr(control, "tuned_table", lambda: table)
    controller = {"kind": "controller", "env": "AUVSurge-v0", "env_options": {}}
    assert sw.job_inputs({**controller, "policy": "pid"}) == {"tuned_gains": {"pid": {"kp_force": 1.0}}}
    integral = {**controller, "policy": "geometric-integral"}
    assert sw.job_inputs(integral) == {"tuned_gains": {"geometric-integral": None}}
    assert sw.job_inputs({**controller, "policy": "geometric"}) == {}
    run = {"kind": "train", "env": "AUVSurvey-v0", "env_options": {}, "mode": "residual"}
    assert sw.job_inputs(run) == {"residual_gains": {"K": [1, 2, 3]}}
    assert sw.job_inputs({**run, "env_options": {"residual_gains": "thesis"}}) == {}
    assert sw.job_inputs({**run, "mode": "direct"}) == {}
    thesis = control.GeometricGains.thesis("heave").to_dict()
    assert sw.job_inputs({**run, "env": "AUVHeave-v0"}) == {"residual_gains": thesis}  # none ship: the thesis'
    # Old markers (no "inputs"): a residual run by its config.json, a tuned controller reruns.
    spec = write_spec(tmp_path, modes=["residual"], envs=["AUVSurvey-v0"], controllers=["pid", "open-loop"])
    jobs = {j.path: j for j in sw.load_sweep(spec).jobs}
    for path, job in jobs.items():
        (tmp_path / path).mkdir(parents=True)
        (tmp_path / path / sw.MARKER).write_text(json.dumps({"config_hash": job.hash}))
    run_folder = tmp_path / "ppo/residual/AUVSurvey-v0/nominal/seed0"
    (run_folder / "config.json").write_text(json.dumps({"env_options": {"residual_gains": {"K": [1, 2, 3]}}}))
    status = {path: sw.job_status(tmp_path, job) for path, job in jobs.items()}
    assert status == {"controllers/pid/AUVSurvey-v0": "stale", "controllers/open-loop/AUVSurvey-v0": "done",
                      "ppo/residual/AUVSurvey-v0/nominal/seed0": "done"}  # fmt: skip
    (run_folder / "config.json").write_text(json.dumps({"env_options": {"residual_gains": {"K": [1, 2, 4]}}}))
    assert sw.job_status(tmp_path, jobs["ppo/residual/AUVSurvey-v0/nominal/seed0"]) == "stale"


def test_job_inputs_of_the_tuned_nmpc_are_its_settings(tmp_path, monkeypatch):
    """``nmpc-tuned`` reads its mission's entry of baselines/policies/nmpc_tuned.json: a job records it (None
    where none ships, or for another vehicle than ODIN), so re-tuning the NMPC reruns its jobs."""
    from baselines.policies import nmpc

    settings = {"horizon": 6, "step": 0.2}
    table = tmp_path / "nmpc_tuned.json"
    table.write_text(json.dumps({"nmpc": {"heave": {"settings": settings}}}))
    monkeypatch.setattr(nmpc, "TUNED_SETTINGS_FILE", table)
    job = {"kind": "controller", "policy": "nmpc-tuned", "env_options": {}}
    assert sw.job_inputs({**job, "env": "AUVHeave-v0"}) == {"nmpc_settings": settings}
    assert sw.job_inputs({**job, "env": "AUVHeaveGlobal-v0"}) == {"nmpc_settings": settings}
    assert sw.job_inputs({**job, "env": "AUVSurge-v0"}) == {"nmpc_settings": None}
    assert sw.job_inputs({**job, "env": "BlueROV2Heave-v0"}) == {"nmpc_settings": None}
    assert sw.job_inputs({**job, "env": "AUVHeave-v0", "policy": "nmpc"}) == {}


def test_spec_tuned_gains_table_is_what_the_jobs_read(tmp_path):
    """A spec's ``tuned_gains`` file replaces the shipped table for its jobs: the inputs a job records are the
    file's entries, and a controller job flies them (PID's heave gains doubled: another return on the same
    seed; the shipped entry copied into the file: the same return bit for bit). A file without an entry a
    tuned controller or a residual base law needs, or one that is not JSON, is refused naming the key."""
    from auv_gym.control import tuned_table

    def first_return(result):
        return json.loads(result["files"]["evaluation.json"])["worlds"]["nominal"]["episodes"]["return"][0]

    shipped = tuned_table()
    changed = json.loads(json.dumps(shipped))
    gains = changed["pid"]["heave"]["gains"]
    gains.update({k: 2.0 * v for k, v in gains.items() if k.startswith("kp")})
    (tmp_path / "same.json").write_text(json.dumps(shipped))
    (tmp_path / "changed.json").write_text(json.dumps(changed))
    returns = {}
    for name in ("same", "changed"):
        spec = write_spec(tmp_path, algos=None, envs=["AUVHeave-v0"], controllers=["pid"], tuned_gains=f"{name}.json",
                          evaluate={"episodes": 1})  # fmt: skip
        (job,) = sw.load_sweep(spec).jobs
        inputs = sw.job_inputs(job.config, job.tuned_gains)
        assert inputs == {"tuned_gains": {"pid": (shipped if name == "same" else changed)["pid"]["heave"]["gains"]}}
        result = sw.execute_job(job.config, tuned_gains=job.tuned_gains)
        assert result["inputs"] == inputs
        returns[name] = first_return(result)
    assert first_return(sw.execute_job(job.config)) == returns["same"]  # no table: the shipped one
    assert returns["changed"] != returns["same"]
    del changed["pid"]["heave"]
    (tmp_path / "gap.json").write_text(json.dumps(changed))
    (tmp_path / "bad.json").write_text("{not json")
    for name, message in (("gap", "no 'pid' entry for AUVHeave-v0"), ("bad", "cannot read"), ("none", "cannot read")):
        spec = write_spec(tmp_path, algos=None, envs=["AUVHeave-v0"], controllers=["pid"], tuned_gains=f"{name}.json")
        with pytest.raises(sw.SpecError, match=f"tuned_gains: .*{message}"):
            sw.load_sweep(spec)
    (tmp_path / "no_geometric.json").write_text(json.dumps({k: v for k, v in shipped.items() if k != "geometric"}))
    spec = write_spec(tmp_path, modes=["residual"], envs=["AUVHeave-v0"], tuned_gains="no_geometric.json")
    with pytest.raises(sw.SpecError, match="no 'geometric' entry for AUVHeave-v0"):  # the residual's base law
        sw.load_sweep(spec)


def test_summary_follows_a_job_rerun_for_new_gains(tmp_path):
    """A job rerun because its tuned gains changed keeps its hash; the summary must still be rebuilt from it
    (its state counts the gains each done job read), not kept as it was."""
    from auv_gym.control import tuned_table
    from baselines.harness.aggregates import aggregate

    table = json.loads(json.dumps(tuned_table()))
    spec = write_spec(tmp_path, algos=None, envs=["AUVHeave-v0"], controllers=["pid"], tuned_gains="gains.json",
                      evaluate={"episodes": 1})  # fmt: skip
    out = tmp_path / "out"
    means = []
    for scale in (1.0, 2.0):
        gains = table["pid"]["heave"]["gains"]
        gains.update({k: scale * v for k, v in gains.items() if k.startswith("kp")})
        (tmp_path / "gains.json").write_text(json.dumps(table))
        sweep = sw.load_sweep(spec)
        (job,) = sweep.jobs
        assert sw.job_status(out, job) == ("todo" if scale == 1.0 else "stale")
        sw.install(out, job, sw.execute_job(job.config, tuned_gains=job.tuned_gains), attempts=1)
        (entry,) = aggregate(sweep, out)["entries"]
        means.append(entry["mean_return"])
    assert means[0] != means[1]


def test_failing_run_is_retried_then_completes(local_ray, tmp_path):
    spec = write_spec(tmp_path, controllers=["geometric"], retries=1, _fail_once=["ppo/*"])
    report = sw.run_sweep(spec, tmp_path / "out", progress=False)
    assert report["done"] == 2 and not report["failed"]
    marker = json.loads((tmp_path / "out/ppo/direct/AUVHeave-v0/nominal/seed0" / sw.MARKER).read_text())
    assert marker["attempts"] == 2
    assert json.loads((tmp_path / "out/controllers/geometric/AUVHeave-v0" / sw.MARKER).read_text())["attempts"] == 1


def test_run_failing_past_its_retries_is_reported_and_the_others_finish(local_ray, tmp_path, capsys):
    spec = write_spec(tmp_path, algos=None, controllers=["geometric", "pid"], retries=0,
                      _fail_once=["controllers/pid/*"])  # fmt: skip
    out = tmp_path / "out"
    with pytest.raises(SystemExit) as exc:  # exit 1: the sweep ran, a job failed
        main(["sweep", str(spec), "--out", str(out), "--no-progress"])
    assert exc.value.code == 1
    assert "failed: controllers/pid/AUVHeave-v0: RuntimeError: injected failure" in capsys.readouterr().out
    assert (out / "controllers/geometric/AUVHeave-v0" / sw.MARKER).exists()
    assert not (out / "controllers/pid/AUVHeave-v0").exists()
    summary = json.loads((out / "summary.json").read_text())
    assert [e["policy"] for e in summary["entries"]] == ["geometric"] and summary["failed"][0][0].startswith("contr")


def test_worker_death_is_retried_by_ray(local_ray, tmp_path):
    spec = write_spec(tmp_path, algos=None, controllers=["geometric"], retries=1, _crash_once=True)
    report = sw.run_sweep(spec, tmp_path / "out", progress=False)
    assert report["done"] == 1 and not report["failed"]
    assert list((tmp_path / "out").glob(".crash_once-*"))  # the first attempt did die


def _thread_niceness() -> set:
    """The nice values of this process's threads (field 19 of /proc/PID/task/TID/stat)."""
    tasks = Path(f"/proc/{os.getpid()}/task")
    return {int((t / "stat").read_text().rsplit(")", 1)[1].split()[16]) for t in tasks.iterdir()}


@pytest.mark.skipif(not Path("/proc/self/task").exists(), reason="Linux /proc")
def test_ray_workers_run_at_the_drivers_niceness(local_ray):
    """Ray's default starts some worker threads at nice 15 (a trial's training thread among them), which
    starved trials beside any ordinary process; init_ray sets RAY_worker_niceness=0 (ray_runtime._ray_env)."""
    import ray

    assert ray.get(ray.remote(_thread_niceness).remote()) == {os.nice(0)}


def _ignore_sigint() -> None:
    """In the child, before exec: SIGINT ignored, as a shell starts a command in the background (and as a
    pytest-xdist worker's children inherit it). Python then installs no Ctrl-C handler of its own: the
    sweep's driver must install one."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def test_sigterm_and_sigint_raise_keyboard_interrupt_in_the_driver_and_the_handlers_come_back():
    """The driver's signal handlers (in-process): SIGTERM, and SIGINT even where it was ignored, raise
    KeyboardInterrupt while the jobs run; the previous handlers are restored after."""
    before = signal.signal(signal.SIGINT, signal.SIG_IGN)
    term = signal.getsignal(signal.SIGTERM)
    try:
        for sig in (signal.SIGINT, signal.SIGTERM):
            with pytest.raises(KeyboardInterrupt, match=signal.Signals(sig).name):
                with sw._stop_signals_interrupt():
                    os.kill(os.getpid(), sig)
                    time.sleep(5)  # the handler runs between bytecodes: at once
        assert signal.getsignal(signal.SIGINT) is signal.SIG_IGN and signal.getsignal(signal.SIGTERM) is term
    finally:
        signal.signal(signal.SIGINT, before)


@pytest.mark.slow
def test_ctrl_c_stops_cleanly_and_keeps_finished_runs(tmp_path):
    """SIGINT after the first run finished: that run is kept, the one in flight is cancelled, exit 130;
    the sweep starts with SIGINT ignored, as one started in the background (``auv-gym sweep ... &``).
    The second run asks for 10M steps (an hour on this machine), so it is still training when the signal
    arrives however loaded the machine is: the test waits for an event, never for a duration."""
    spec = write_spec(tmp_path, envs=["AUVHeave-v0", "AUVSurge-v0"], controllers=["geometric"],
                      timesteps={"ppo": {"AUVHeave-v0": 1024, "AUVSurge-v0": 10_000_000}})  # fmt: skip
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "baselines.cli", "sweep", str(spec), "--out", str(out), "--no-progress",
           "--max-concurrent", "1", "--num-cpus", "1"]  # fmt: skip
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, cwd=tmp_path,
                            preexec_fn=_ignore_sigint)  # fmt: skip
    first = out / "ppo/direct/AUVHeave-v0/nominal/seed0" / sw.MARKER
    deadline = time.time() + 240
    while not first.exists() and proc.poll() is None and time.time() < deadline:
        time.sleep(0.2)
    assert first.exists(), proc.stdout.read() if proc.poll() is not None else "first run not done in 240 s"
    proc.send_signal(signal.SIGINT)
    output, _ = proc.communicate(timeout=300)  # a loaded machine shuts Ray down slowly
    assert proc.returncode == 130, output
    assert "interrupted" in output and "run the same command again to resume" in output
    statuses = {j.path: sw.job_status(out, j) for j in sw.load_sweep(spec).jobs}
    assert statuses["ppo/direct/AUVHeave-v0/nominal/seed0"] == "done"
    assert statuses["ppo/direct/AUVSurge-v0/nominal/seed0"] == "todo"  # cancelled, not half-written
    assert not list(out.rglob("*.partial"))


def test_the_second_editions_publisher_ships_refreshes_and_restores(smoke_out, tmp_path, monkeypatch):
    """scripts/publish_edition2.py on the smoke sweep, in a scratch repository: every finished agent is
    shipped acting-only under agents/edition2/NAME/, an evaluation that lacks the final-window metrics
    is re-evaluated to exactly what the sweep records today, the page's block and the summary are
    written, and --restore gives an empty runs folder the shipped runs as done."""
    import shutil

    from baselines.studies import publish_benchmark, publish_edition2

    root = tmp_path / "repo"
    for where, value in (("SPECS", root / "sweeps" / "edition2"), ("RUNS", root / "runs" / "edition2"),
                         ("RESULTS", root / "docs" / "results" / "edition2"), ("PAGE", root / "docs" / "edition2.md"),
                         ("REPO_ROOT", root)):  # fmt: skip
        monkeypatch.setattr(publish_edition2, where, value)
    monkeypatch.setattr(publish_benchmark, "REPO_ROOT", root)
    (root / "sweeps" / "edition2").mkdir(parents=True)
    shutil.copy2(SMOKE, root / "sweeps" / "edition2" / "smoke.yml")
    runs = root / "runs" / "edition2" / "smoke"
    shutil.copytree(smoke_out, runs)
    page = root / "docs" / "edition2.md"
    page.parent.mkdir(parents=True)
    page.write_text(f"# page\n\n{publish_edition2.BEGIN}\n{publish_edition2.END}\n")
    evaluation = runs / "controllers/geometric-tuned/AUVHeave-v0/evaluation.json"
    recorded = json.loads(evaluation.read_text())
    stale = json.loads(evaluation.read_text())
    for world in stale["worlds"].values():
        world["episodes"] = {
            k: v for k, v in world["episodes"].items() if not k.startswith(("success_window", "window_"))
        }
    evaluation.write_text(json.dumps(stale))

    publish_edition2.main(["smoke"])
    assert json.loads(evaluation.read_text()) == recorded  # the refresh is the evaluation the sweep makes
    for run in SMOKE_RUNS:
        shipped = root / "agents" / "edition2" / "smoke" / run
        assert {p.name for p in shipped.iterdir()} == set(publish_benchmark.AGENT_FILES)
    summary = json.loads((root / "docs/results/edition2/smoke/summary.json").read_text())
    assert summary["spec"] == "sweeps/edition2/smoke.yml" and summary["done"] == 5
    assert all(a.startswith("agents/edition2/smoke/") for e in summary["entries"] for a in e["agents"] or [])
    text = page.read_text()
    assert "### smoke: smoke test" in text and "| geometric-tuned |" in text and text.startswith("# page")

    shutil.rmtree(runs)
    publish_edition2.main(["smoke", "--restore"])
    statuses = {j.path: sw.job_status(runs, j) for j in sw.load_sweep(root / "sweeps" / "edition2" / "smoke.yml").jobs}
    assert [p for p, status in statuses.items() if status == "done"] == SMOKE_RUNS  # controllers rerun in seconds


# --------------------------------------------------------------------------- tune-rl


@pytest.mark.slow
def test_tune_rl_trains_every_seed_and_writes_an_rl_zoo3_file_that_train_reads(local_ray, tmp_path, capsys):
    """One search end to end (one Ray Tune run serves every check: each costs 30-40 s on the CI machine):
    with the second edition's seeds per trial every trial trains all its seeds (no early stop), its
    score the mean of their final validation returns, the record counts trials x seeds training runs,
    and the rl-zoo3 file it writes keeps the other envs' entries and is what ``train`` reads. The first
    edition's ASHA path differs only in its scheduler (test_tune_rl_never_prunes_before_the_first_gradient_step)."""
    from baselines.harness.training import load_hyperparams, model_kwargs

    out = tmp_path / "ppo.yml"
    out.write_text(yaml.safe_dump({"AUVSurge-v0": {"n_envs": 8}}))  # another env's entry is kept
    rc = main(["tune-rl", "--algo", "ppo", "--env", "AUVHeave-v0", "--trials", "1", "--timesteps", "2048",
               "--seeds-per-trial", "2", "--duration", "4", "--out", str(out)])  # fmt: skip
    assert rc == 0
    table = yaml.safe_load(out.read_text())
    assert set(table) == {"AUVHeave-v0", "AUVSurge-v0"}
    hp = load_hyperparams("ppo", "AUVHeave-v0", out)
    assert hp["n_envs"] == 16 and "learning_rate" in hp
    assert "net_arch" in model_kwargs(hp, 6)["policy_kwargs"]
    record = json.loads((tmp_path / "ppo_AUVHeave-v0_trials.json").read_text())
    assert record["validation_seeds"] == list(range(500, 510)) and len(record["trials"]) == 1
    assert not (tmp_path / "ppo_AUVHeave-v0_trials.partial.json").exists()  # kept while it ran, gone at its end
    assert record["best"] == table["AUVHeave-v0"]
    budget = record["budget"]
    assert budget["seeds_per_trial"] == 2 and budget["training_runs"] == 2 and budget["asha_grace_reports"] is None
    assert budget["wall_time_s"] > 0 and budget["tpe_startup_trials"] == 1
    assert budget["validation_episodes"] == 2 * 10  # each run scored on the 10 validation seeds at its end
    for t in record["trials"]:
        assert t["reports"] == 2 and t["timesteps"] >= 2 * 2048  # one report per seed trained
        assert len(t["seed_returns"]) == 2 and t["val_return"] == pytest.approx(np.mean(t["seed_returns"]))
    # Trials train and validate on 4 s episodes (80 control steps), and the budget counts in them.
    assert record["env_options"] == {"duration": 4.0} and budget["episode_steps"] == 80
    assert budget["train_episodes_approx"] == budget["env_steps"] // 80


def test_tune_rl_never_prunes_before_the_first_gradient_step():
    """ASHA's grace period ends at the first report after every configuration's first update: PPO's
    longest rollout (512 steps x n_envs), SAC's and TD3's latest learning_starts (10,000) plus a step."""
    from ray.tune.schedulers import ASHAScheduler, FIFOScheduler

    from baselines.harness.tune_rl import first_update, grace_reports, startup_trials, trial_scheduler

    assert first_update("ppo", 16) == 512 * 16 and first_update("sac", 4) == 10_004 == first_update("td3", 4)
    for algo, n_envs, timesteps, reports in (("ppo", 16, 200_000, 10), ("sac", 4, 80_000, 5), ("td3", 4, 20_000, 8)):
        grace = grace_reports(algo, n_envs, timesteps, reports)
        if grace < reports:  # ASHA may cut at the end of the grace period: after the first update
            assert grace * (timesteps // reports) > first_update(algo, n_envs)
    assert grace_reports("td3", 4, 20_000, 8) == 5  # 2,500 steps per report: the first after 10,004 is the 5th
    assert [startup_trials(n) for n in (1, 4, 8, 32, 100)] == [1, 1, 2, 8, 10]  # always fewer than the trials
    # (but one trial: it is its own start-up)
    # The scheduler a search runs under: ASHA's only cut at that grace report; FIFO with several seeds.
    asha = trial_scheduler("td3", 4, 20_000, 8, seeds_per_trial=1)
    assert isinstance(asha, ASHAScheduler) and asha._max_t == 8  # private: pinned to the installed Ray
    assert [milestone for milestone, _ in asha._brackets[0]._rungs] == [5]
    assert isinstance(trial_scheduler("td3", 4, 20_000, 8, seeds_per_trial=3), FIFOScheduler)


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--trials", "0"], "--trials: must be > 0"),
        (["--seeds-per-trial", "0"], "--seeds-per-trial: must be > 0"),
        (["--env", "AUVFoo-v0"], "unknown environment 'AUVFoo-v0'"),
        (["--address", "ray://127.0.0.1:1"], "--address ray://127.0.0.1:1: unreachable"),
        (["--timesteps", "10"], "--timesteps must be >= reports x n_envs"),
        (["--disturbances", "mars"], "--disturbances: unknown world 'mars'"),
        (["--duration", "-1"], "--duration must be"),
        (["--duration", "0.01"], "--duration: duration (0.01 s) must be at least control_dt"),
    ],
)
def test_tune_rl_bad_input(tmp_path, capsys, monkeypatch, args, message):
    monkeypatch.setattr(ray_runtime, "init_ray", lambda *a: pytest.fail("Ray was started"))
    base = {"--algo": "ppo", "--env": "AUVHeave-v0", "--trials": "2", "--out": str(tmp_path / "x.yml")}
    for flag, value in zip(args[::2], args[1::2], strict=True):
        base[flag] = value
    assert main(["tune-rl", *[x for kv in base.items() for x in kv]]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err, err
    assert not (tmp_path / "x.yml").exists()


def test_cluster_recipe_is_a_valid_ray_up_config():
    """docs/cluster.yaml passes the cluster launcher's own schema check, after it fills in Ray's defaults
    (the functions `ray up` calls; private, so this pins the recipe to the installed Ray)."""
    from ray.autoscaler._private.util import prepare_config, validate_config

    config = prepare_config(yaml.safe_load((ROOT / "docs" / "cluster.yaml").read_text()))
    validate_config(config)
    assert config["provider"]["type"] == "aws" and any("[rl,plot,ray]" in c for c in config["setup_commands"])
