"""Atomic result writing: file modes honour the umask, and SIGTERM mid-write leaves no temporary file."""

import os
import subprocess
import sys
import textwrap

from baselines.io import write_atomic, write_json_atomic


def test_written_files_honour_the_umask(tmp_path):
    previous = os.umask(0o027)
    try:
        path = write_json_atomic(tmp_path / "a.json", {"x": 1})
    finally:
        os.umask(previous)
    assert (os.stat(path).st_mode & 0o777) == 0o640


def test_overwrite_keeps_content_whole(tmp_path):
    write_atomic(tmp_path / "a.txt", "old")
    write_atomic(tmp_path / "a.txt", "new")
    assert (tmp_path / "a.txt").read_text() == "new" and not list(tmp_path.glob(".*.tmp"))


def test_sigterm_during_a_write_leaves_no_temporary_file(tmp_path):
    """A child writes a large payload through a stream that stalls; SIGTERM arrives mid-write. The
    target keeps its old content and no ``.NAME.*.tmp`` is left behind."""
    target = tmp_path / "out.txt"
    target.write_text("old")
    script = textwrap.dedent(f"""
        import os, signal, sys, threading
        from baselines import io

        real_fdopen = os.fdopen

        def slow_fdopen(fd, mode):
            f = real_fdopen(fd, mode)
            write = f.write

            def stalled(data):
                write(data[:10])
                f.flush()
                print("writing", flush=True)
                threading.Event().wait(30)  # SIGTERM arrives here
                return write(data[10:])

            f.write = stalled
            return f

        io.os.fdopen = slow_fdopen
        io.write_atomic({str(target)!r}, "x" * 100000)
    """)
    child = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert child.stdout.readline().strip() == "writing"
    child.terminate()
    child.wait(timeout=30)
    assert child.returncode != 0
    assert target.read_text() == "old"
    assert not list(tmp_path.glob(".out.txt.*")), list(tmp_path.iterdir())
