"""Atomic result writing and run provenance (command line, versions, seeds, machine)."""

from __future__ import annotations

import json
import os
import platform
import signal
import sys
import tempfile
import threading
from datetime import datetime, timezone
from pathlib import Path


def _umask() -> int:
    """The process's umask: from /proc on Linux (no side effect), else by setting and restoring it."""
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except OSError:
        pass
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


class _TerminateAsInterrupt:
    """While active (main thread only), SIGTERM raises KeyboardInterrupt, so that a write interrupted by
    SIGTERM cleans up exactly as one interrupted by Ctrl-C; the previous handler is restored after."""

    def __enter__(self):
        self._previous = None
        if threading.current_thread() is threading.main_thread():
            self._previous = signal.getsignal(signal.SIGTERM)
            if self._previous in (signal.SIG_DFL, None):
                signal.signal(signal.SIGTERM, self._raise)
            else:
                self._previous = None  # the program handles SIGTERM itself: leave it alone
        return self

    @staticmethod
    def _raise(signum, frame):
        raise KeyboardInterrupt(f"signal {signum}")

    def __exit__(self, *exc):
        if self._previous is not None:
            signal.signal(signal.SIGTERM, self._previous)
        return False


def write_atomic(path: str | os.PathLike, data: str | bytes) -> Path:
    """Write ``data`` to ``path`` via a temporary file in the same folder and a rename, so a reader
    never sees a half-written file (and an interrupted run, by Ctrl-C or SIGTERM, leaves the old one
    intact and no temporary file behind). The file gets the mode any new file of the user gets
    (0666 less the umask), not the temporary file's 0600."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    mode = "wb" if isinstance(data, bytes) else "w"
    with _TerminateAsInterrupt():
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
        try:
            with os.fdopen(fd, mode) as f:
                f.write(data)
            os.chmod(tmp, 0o666 & ~_umask())
            os.replace(tmp, path)
        except BaseException:
            if os.path.exists(tmp):
                os.unlink(tmp)
            raise
    return path


def write_json_atomic(path, obj) -> Path:
    """:func:`write_atomic` of ``obj`` as indented JSON."""
    return write_atomic(path, json.dumps(obj, indent=2, sort_keys=False) + "\n")


def save_figure_atomic(fig, path, **kwargs) -> Path:
    """Save a matplotlib figure atomically (PNG unless the suffix says otherwise)."""
    import io

    buf = io.BytesIO()
    fig.savefig(buf, format=Path(path).suffix.lstrip(".") or "png", **kwargs)
    return write_atomic(path, buf.getvalue())


def cpu_model() -> str:
    """The CPU's model name (``/proc/cpuinfo`` on Linux; ``platform.processor()`` elsewhere): results that
    depend on the instruction set (a network's float32 arithmetic, throughput) name it."""
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def provenance(seeds=None, command: str | None = None) -> dict:
    """What produced a result: command line, package versions, seeds, machine, time (UTC). ``command``:
    the command to record when this process's own is not it (a sweep's job runs in a Ray worker)."""
    versions = {}
    for name in ("auv_gym", "numpy", "scipy", "numba", "gymnasium", "stable_baselines3", "torch"):
        module = sys.modules.get(name)
        if module is None:
            try:
                module = __import__(name)
            except ImportError:
                continue
        versions[name] = getattr(module, "__version__", "unknown")
    return {
        "command": command or " ".join([Path(sys.argv[0]).name] + sys.argv[1:]),
        "versions": versions,
        "python": platform.python_version(),
        "machine": f"{platform.system()} {platform.machine()}, {os.cpu_count()} cores",
        "cpu": cpu_model(),
        "seeds": seeds,
        "created_utc": datetime.now(timezone.utc).isoformat(timespec="seconds"),
    }
