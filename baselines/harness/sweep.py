"""Sweeps on Ray: a grid of training runs that runs on a laptop or a cluster, resumes, survives
failures, and ends in a results page (``auv-gym sweep``; the spec format is in docs/sweeps.md).

The rooms of a sweep: the spec, its jobs and their completion markers (:mod:`~baselines.harness.sweep_spec`),
the Ray runtime it shares with ``auv-gym tune-rl`` (:mod:`~baselines.harness.ray_runtime`), the results
(:mod:`~baselines.harness.aggregates`), and here the task and the driver.

Every job is one Ray task (:func:`execute_job`). The task trains in a scratch folder on its worker and
returns the files; the driver installs them (one rename, :func:`install`) and then writes the job's
completion marker, so a re-run skips it and the nodes of a cluster need no shared file system.

Failures: an exception inside a job is retried ``retries`` times by the driver; a worker that dies is
retried ``retries`` times by Ray (``max_retries``); a job that still fails is reported and the others
go on. Ctrl-C (SIGINT) or SIGTERM cancels the pending tasks, shuts Ray down and leaves every finished
job intact, also for a sweep started in the background (:func:`_stop_signals_interrupt`).

When the jobs end, :func:`~baselines.harness.aggregates.aggregate` turns every completed job's
evaluation into ``summary.json`` (entries in the format of docs/results/summary.json: IQM and 95 %
stratified-bootstrap CIs over training seeds, by ``rliable``), ``results.md`` (one table per env and
evaluation world) and learning curves under ``figures/``.
"""

from __future__ import annotations

import contextlib
import fnmatch
import os
import shutil
import signal
import sys
import tempfile
import threading
import time
from collections import deque
from datetime import datetime, timezone
from pathlib import Path

from auv_gym.validation import positive_int

from ..io import write_atomic, write_json_atomic
from .aggregates import aggregate, iqm_ci, results_tables
from .ray_runtime import RAY_TEMP_DIR, check_address, init_ray, limit_threads
from .sweep_spec import (
    MARKER,
    Job,
    SpecError,
    Sweep,
    config_hash,
    evaluation_seeds_of,
    job_inputs,
    job_status,
    load_sweep,
    trained_inputs,
)
from .worlds import disturbance_options

# The driver's own names, and those of its rooms that users import from here (``sweep.load_sweep``...).
__all__ = [
    "MARKER",
    "RAY_TEMP_DIR",
    "SpecError",
    "aggregate",
    "check_address",
    "config_hash",
    "execute_job",
    "init_ray",
    "install",
    "iqm_ci",
    "job_inputs",
    "job_status",
    "load_sweep",
    "results_tables",
    "run_sweep",
]


# --------------------------------------------------------------------------- the Ray task


def _evaluate_worlds(spec: str, env: str, evaluate: dict, env_options: dict) -> dict:
    from .specs import evaluate_spec

    seeds = evaluation_seeds_of(evaluate)
    out = {}
    for world in evaluate["worlds"]:
        extra = {**env_options, **disturbance_options(world)}
        r = evaluate_spec(spec, env, seeds, extra_options=extra or None)
        out[world] = {
            "seeds": seeds,
            "summary": r["summary"],
            "episodes": {k: v.tolist() for k, v in r["episodes"].items()},
        }
    return out


def execute_job(config: dict, attempt: int = 0, cpus: float = 1.0, keep_checkpoints: bool = False,
                inject: dict | None = None, command: str | None = None,
                tuned_gains: dict | None = None) -> dict:  # fmt: skip
    """Run one job (the body of its Ray task) in a scratch folder and return ``{"files": {relative path:
    bytes}, "wall_time_s": float, "inputs": the tuned gains it read (see job_inputs)}``; ``attempt``
    counts the driver's retries (0 first), ``inject`` the test-only failures of the spec, ``command``
    the sweep command a trained agent's provenance records (the worker's own argv says nothing),
    ``tuned_gains`` the spec's tuned-gains table (None: the shipped one), which every reader of tuned gains
    in the job then reads (:func:`auv_gym.control.using_tuned_table`)."""
    from auv_gym.control import using_tuned_table

    with using_tuned_table(tuned_gains):
        return _execute(config, attempt, cpus, keep_checkpoints, inject or {}, command)


def _execute(config: dict, attempt: int, cpus: float, keep_checkpoints: bool, inject: dict, command) -> dict:
    import yaml

    if inject.get("fail_once") and attempt == 0:
        raise RuntimeError("injected failure (_fail_once) on the first attempt")
    if inject.get("crash_once"):
        flag = Path(inject["crash_once"])
        if not flag.exists():
            flag.write_text("crashed once\n")
            os._exit(1)  # a worker death, as an OOM kill or a lost node would be
    limit_threads(cpus)
    start, inputs = time.time(), job_inputs(config)  # a controller's gains as it reads them
    stage = Path(tempfile.mkdtemp(prefix="auv-gym-job-"))
    try:
        env, env_options = config["env"], dict(config["env_options"])
        if config["kind"] == "train":
            from .training import train

            hp_file = stage / "hyperparams.yml"
            write_atomic(hp_file, yaml.safe_dump({env: config["hyperparams"]}, sort_keys=False))
            options = dict(env_options)
            if config["mode"] != "direct":
                options["action_mode"] = config["mode"]
            options.update(disturbance_options(config["world"]))
            train(config["algo"], env, config["timesteps"], config["seed"], config["n_envs"], stage, options,
                  str(hp_file), progress_bar=False, n_evals=config["n_evals"], command=command)  # fmt: skip
            inputs = trained_inputs(stage, config)  # the base law as training recorded it
            if not keep_checkpoints:
                shutil.rmtree(stage / "checkpoints", ignore_errors=True)
            spec = f"{config['algo']}:{stage}"
        else:
            spec = config["policy"]
        evaluation = _evaluate_worlds(spec, env, config["evaluate"], env_options)
        write_json_atomic(stage / "evaluation.json", {"config_hash": config_hash(config), "worlds": evaluation})
        files = {p.relative_to(stage).as_posix(): p.read_bytes() for p in sorted(stage.rglob("*")) if p.is_file()}
    finally:
        shutil.rmtree(stage, ignore_errors=True)
    return {"files": files, "wall_time_s": time.time() - start, "inputs": inputs}


def _job_command(sweep: Sweep, out: Path, job: Job) -> str:
    """The command that ran ``job``, as its agent's provenance records it."""
    return f"auv-gym sweep {sweep.spec_path} --out {out} (job {job.path})"


def install(out: Path, job: Job, result: dict, attempts: int) -> None:
    """Write a finished job's files into its folder (staged, then renamed into place), then its marker."""
    final = out / job.path
    stage = final.parent / f".{final.name}.partial"
    shutil.rmtree(stage, ignore_errors=True)
    for rel, data in result["files"].items():
        target = stage / rel
        target.parent.mkdir(parents=True, exist_ok=True)
        target.write_bytes(data)
    if final.exists():
        shutil.rmtree(final)
    os.replace(stage, final)
    marker = {"config_hash": job.hash, "config": job.config, "attempts": attempts, "wall_time_s": result["wall_time_s"],
              "finished_utc": datetime.now(timezone.utc).isoformat(timespec="seconds")}  # fmt: skip
    if "inputs" in result:  # (a worker of an older version returns none: the status then reads config.json)
        marker["inputs"] = result["inputs"]
    write_json_atomic(final / MARKER, marker)


# --------------------------------------------------------------------------- the driver


def _error_line(exc: BaseException) -> str:
    """The last line of a task's error (its exception), for a one-line report."""
    cause = getattr(exc, "cause", None) or exc
    text = f"{type(cause).__name__}: {cause}" if not isinstance(cause, str) else cause
    lines = [line for line in str(text).splitlines() if line.strip()]
    return lines[-1].strip() if lines else type(exc).__name__


def _print_grid(sweep: Sweep, statuses: dict, echo) -> None:
    echo(f"{'#':>4}  {'status':6}  {'timesteps':>9}  folder")
    for i, job in enumerate(sweep.jobs):
        steps = job.config.get("timesteps", "-")
        echo(f"{i:>4}  {statuses[job.path]:6}  {steps:>9}  {job.path}")
    counts = {s: sum(v == s for v in statuses.values()) for s in ("done", "stale", "todo")}
    echo(f"{len(sweep.jobs)} jobs: {counts['done']} done, {counts['stale']} stale (rerun), {counts['todo']} to run")


def run_sweep(spec_path, out, *, address=None, max_concurrent=None, dry_run=False, num_cpus=None, progress=True,
              echo=print) -> dict:  # fmt: skip
    """Run (or resume) the sweep of ``spec_path`` into ``out``, then aggregate it.

    Args:
        spec_path (str | os.PathLike): the YAML spec (:data:`SPEC_KEYS`).
        out (str | os.PathLike): output directory: job folders, ``summary.json``, ``results.md``, ``figures/``.
        address (str | None): None (a local Ray, started in-process), ``"auto"`` or ``"ray://HOST:10001"``.
        max_concurrent (int | None): at most this many jobs in flight (default: as many as Ray's CPUs allow).
        dry_run (bool): print the grid and each job's status, start nothing.
        num_cpus (int | None): CPUs of the local Ray (default: this machine's); ignored with ``address``.
        progress (bool): show the live bar.
        echo (Callable[[str], None]): where lines go.

    Returns:
        ``{"jobs", "done", "skipped", "failed": [[path, error], ...], "interrupted", "wall_time_s"}``.
    """
    start = time.time()
    sweep = load_sweep(spec_path)  # validates the whole spec before anything starts
    if max_concurrent is not None:
        max_concurrent = positive_int(max_concurrent, "--max-concurrent")
    if address is None:
        num_cpus = positive_int(num_cpus, "--num-cpus") if num_cpus is not None else os.cpu_count() or 1
        if sweep.cpus > num_cpus:
            raise SpecError(f"sweep spec {spec_path}: resources.cpus = {sweep.cpus:g} exceeds the {num_cpus} CPUs of "
                            f"the local Ray (--num-cpus)")  # fmt: skip
    elif not isinstance(address, str):
        raise ValueError(f"--address must be a string, got {address!r}")
    out = Path(out)
    statuses = {job.path: job_status(out, job) for job in sweep.jobs}
    if dry_run:
        _print_grid(sweep, statuses, echo)
        return {"jobs": len(sweep.jobs), "done": 0, "skipped": 0, "failed": [], "interrupted": False,
                "wall_time_s": time.time() - start}  # fmt: skip
    todo = [job for job in sweep.jobs if statuses[job.path] != "done"]
    report = {"jobs": len(sweep.jobs), "done": 0, "skipped": len(sweep.jobs) - len(todo), "failed": [],
              "interrupted": False}  # fmt: skip
    if todo:
        check_address(address)
        started = init_ray(address, num_cpus)
        try:
            out.mkdir(parents=True, exist_ok=True)
            # Cancel on Ctrl-C unless this call started a local Ray (its shutdown ends the workers).
            local = started and address is None
            with _stop_signals_interrupt():
                _drive(sweep, todo, out, max_concurrent, report, progress, echo, cancel_on_interrupt=not local)
        finally:
            if started:
                import ray

                ray.shutdown()
    if report["interrupted"]:
        report["wall_time_s"] = time.time() - start
        echo(f"interrupted after {report['wall_time_s']:.0f} s: {report['done']} jobs finished and kept; run the "
             f"same command again to resume")  # fmt: skip
        return report
    aggregate(sweep, out, report)
    report["wall_time_s"] = time.time() - start
    echo(
        f"sweep {spec_path}: {len(sweep.jobs)} jobs: {report['done']} run, {report['skipped']} skipped (done "
        f"before), {len(report['failed'])} failed, in {report['wall_time_s']:.0f} s; results in {out / 'results.md'}"
    )
    for path, error in report["failed"]:
        echo(f"  failed: {path}: {error}")
    return report


@contextlib.contextmanager
def _stop_signals_interrupt():
    """While the jobs run, SIGINT and SIGTERM both raise KeyboardInterrupt in the driver (the previous
    handlers come back after): the same clean stop for Ctrl-C, for ``kill PID``, and for a sweep that
    a shell started in the background, which starts with SIGINT ignored, so that Python never installs
    its own Ctrl-C handler. Signal handlers belong to the main thread; elsewhere nothing changes."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def interrupt(signum, frame):
        raise KeyboardInterrupt(signal.Signals(signum).name)

    previous = {sig: signal.signal(sig, interrupt) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


def _drive(sweep: Sweep, todo: list[Job], out: Path, max_concurrent, report: dict, progress: bool, echo,
           cancel_on_interrupt: bool) -> None:  # fmt: skip
    """Submit the jobs to Ray, at most ``max_concurrent`` at a time, retry, install, show progress."""
    import ray
    from ray.exceptions import RayError, RayTaskError
    from tqdm import tqdm

    remote = ray.remote(execute_job)
    capacity = max(1, int(ray.cluster_resources().get("CPU", 1) // sweep.cpus))
    limit = min(max_concurrent or len(todo), len(todo))
    queue = deque((job, 0) for job in todo)
    pending: dict = {}
    bar = tqdm(total=len(todo), unit="run", desc="sweep", disable=not progress, dynamic_ncols=True, file=sys.stderr)
    say = bar.write if progress else echo

    def submit(job: Job, attempt: int) -> None:
        matches = lambda key: any(fnmatch.fnmatch(job.path, p) for p in sweep.inject.get(key, []))  # noqa: E731
        inject = {"fail_once": matches("fail_once")}
        if matches("crash_once"):  # the flag file tells the retry that the first attempt crashed
            inject["crash_once"] = str((out / f".crash_once-{job.hash[:16]}").resolve())
        cpus = sweep.cpus if job.kind == "train" else min(sweep.cpus, 1.0)
        ref = remote.options(num_cpus=cpus, max_retries=sweep.retries, retry_exceptions=False).remote(
            job.config, attempt, cpus, sweep.keep_checkpoints, inject, _job_command(sweep, out, job), job.tuned_gains
        )
        pending[ref] = (job, attempt)

    def show() -> None:
        running = min(len(pending), capacity)
        bar.set_postfix_str(f"running {running}, queued {len(queue) + len(pending) - running}, "
                            f"failed {len(report['failed'])}")  # fmt: skip

    try:
        while queue or pending:
            while queue and len(pending) < limit:
                submit(*queue.popleft())
            show()
            ready, _ = ray.wait(list(pending), num_returns=1, timeout=1.0)
            for ref in ready:
                job, attempt = pending.pop(ref)
                try:
                    result = ray.get(ref)
                    install(out, job, result, attempt + 1)
                except RayTaskError as exc:  # the job raised: the driver retries it
                    if attempt < sweep.retries:
                        say(f"retrying {job.path} (attempt {attempt + 2}/{sweep.retries + 1}): {_error_line(exc)}")
                        queue.appendleft((job, attempt + 1))
                        continue
                    report["failed"].append([job.path, _error_line(exc)])
                except (RayError, OSError) as exc:  # its worker died (Ray retried it) or it could not be written
                    report["failed"].append([job.path, _error_line(exc)])
                else:
                    report["done"] += 1
                    say(f"done {job.path} in {result['wall_time_s']:.0f} s")
                bar.update(1)
                show()
    except KeyboardInterrupt:
        report["interrupted"] = True
        # Nothing a cancelled job did reaches ``out`` (the driver installs results), so cancelling only
        # frees the workers. A local Ray's shutdown ends them; a cluster's are asked to stop. Never
        # force=True: a force-kill racing the task's own completion trips a Ray CHECK and aborts the driver.
        if cancel_on_interrupt:
            for ref in pending:
                ray.cancel(ref, force=False)
        pending.clear()
    finally:
        bar.close()
