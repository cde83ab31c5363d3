"""The Ray runtime that sweeps (:mod:`baselines.harness.sweep`) and the hyperparameter search
(:mod:`baselines.harness.tune_rl`) share: checking a cluster address, starting or joining Ray, and
keeping a worker's threads to its CPU share.
"""

from __future__ import annotations

import os
import socket

RAY_TEMP_DIR = "/tmp/ray"
"""Where a local Ray keeps its temporary files."""


def check_address(address: str | None) -> None:
    """``ValueError`` (one line, naming ``--address``) unless ``address`` is None, ``auto``, or a
    ``HOST:PORT`` / ``ray://HOST:PORT`` that accepts a TCP connection within 5 s."""
    if address is None or address == "auto":
        return
    hostport = address[len("ray://") :] if address.startswith("ray://") else address
    host, sep, port = hostport.rpartition(":")
    if not sep or not host or not port.isdigit():
        raise ValueError(f"--address must be auto, HOST:PORT or ray://HOST:PORT, got {address!r}")
    try:
        socket.create_connection((host, int(port)), timeout=5).close()
    except OSError as exc:
        raise ValueError(f"--address {address}: unreachable ({exc.strerror or exc})") from None


def _ray_env() -> None:
    """Ray's settings for a local Ray, read when it starts (each left as the caller set it)."""
    os.environ.setdefault("RAY_DISABLE_USAGE_STATS", "1")
    os.environ.setdefault("RAY_DEDUP_LOGS", "1")
    # Ray starts its workers' threads at nice 15, the training thread of a Tune trial among them (measured:
    # 4 of a trial worker's 23 threads), so any ordinary process beside a sweep or a search took nearly all
    # the CPU from it (a trial at 7 % of a core beside two nice-0 jobs here). At 0 runs share the cores
    # fairly, and a run's wall time says what it cost.
    os.environ.setdefault("RAY_worker_niceness", "0")


def init_ray(address: str | None, num_cpus: int | None) -> bool:
    """Start a local Ray (``address`` None: in-process, no dashboard, ``num_cpus`` CPUs, temp files
    under :data:`RAY_TEMP_DIR`) or join the cluster at ``address``; reuse a Ray already initialised in
    this process. Returns whether this call started it (and so must shut it down)."""
    import logging

    import ray

    if ray.is_initialized():
        return False
    _ray_env()
    try:
        if address is None:
            ray.init(address="local", num_cpus=num_cpus, include_dashboard=False, _temp_dir=RAY_TEMP_DIR,
                     log_to_driver=False, logging_level=logging.WARNING)  # fmt: skip
        else:
            ray.init(address=address, log_to_driver=False, logging_level=logging.WARNING)
    except (ConnectionError, RuntimeError) as exc:
        raise ValueError(f"--address {address}: cannot join a Ray cluster ({' '.join(str(exc).split())})") from None
    return True


def limit_threads(cpus: float) -> None:
    """One run's torch and numba threads to its CPU share (Ray reserves CPUs, it does not pin them), and at one
    CPU XLA's too, as scripts/bench_offpolicy.py measured SBX (only where JAX has not yet started its CPU backend)."""
    import numba
    import torch

    n = max(1, int(cpus))
    torch.set_num_threads(n)
    numba.set_num_threads(min(n, numba.config.NUMBA_NUM_THREADS))
    if n == 1:  # SBX agents: read by XLA's CPU backend when JAX first computes in this process
        os.environ.setdefault("XLA_FLAGS", "--xla_cpu_multi_thread_eigen=false intra_op_parallelism_threads=1")
