"""A disk that fills up during a run: one line saying so, exit status 1, and a time series that
ends with whole rows and says ``failed`` (its status line is rewritten in place, which needs no
free space), never ``running``. Once by fault injection (the writer gets ENOSPC), once on a real
tiny filesystem when this machine lets the test mount one."""

from __future__ import annotations

import errno
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from master.observers import read_csv, read_status
from nibble.cli import main

REPO = Path(__file__).resolve().parents[2]
#: What the injected disk takes of the CSV before it is full: the status line, the header and
#: the start row, then part of the first chunk.
DISK_BYTES = 20_000


def test_a_full_disk_ends_the_run_failed_with_one_line(tmp_path, monkeypatch, capsys):
    out = tmp_path / "run.csv"
    real_write = os.write
    taken = [0]

    def write(fd: int, data) -> int:
        if os.readlink(f"/proc/self/fd/{fd}") != str(out):
            return real_write(fd, data)
        room = DISK_BYTES - taken[0]
        if room <= 0:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        done = real_write(fd, bytes(memoryview(data)[:room]))
        taken[0] += done
        return done

    monkeypatch.setattr(os, "write", write)
    code = main(["run", "--duration", "3", "--plot", "--out", str(out)])
    error = capsys.readouterr().err
    assert code == 1, error
    assert len(error.strip().splitlines()) == 1 and "No space left on device" in error, error
    status, reason = read_status(out)
    assert status == "failed" and "No space left on device" in reason
    content = read_csv(out)  # whole rows only: every one reads back
    assert 0 < len(content.time) < 3 / 5e-4 and np.all(np.diff(content.time) > 0)
    assert not (tmp_path / "run.summary.json").exists() and not (tmp_path / "run.png").exists()


def _mount_namespace() -> str | None:
    """Why a tiny filesystem cannot be mounted here (None: it can)."""
    if os.geteuid() != 0 or shutil.which("unshare") is None:
        return "needs root and unshare(1) to mount a tmpfs"
    probe = subprocess.run(
        ["unshare", "--mount", "sh", "-c", "mount -t tmpfs -o size=64k tmpfs /mnt"],
        capture_output=True,
        text=True,
    )
    return None if probe.returncode == 0 else f"mounting a tmpfs is not permitted: {probe.stderr.strip()}"


@pytest.mark.subprocess
def test_a_run_on_a_real_full_filesystem_ends_failed_with_one_line(tmp_path):
    why = _mount_namespace()
    if why:
        pytest.skip(why)
    disk = tmp_path / "disk"
    disk.mkdir()
    tmpdir = tmp_path / "tmpdir"
    tmpdir.mkdir()
    # A mount namespace of its own: the 64 KiB tmpfs exists for this shell and its children only
    # and vanishes with them, whatever happens to the test; the shell reports what the disk holds.
    script = (
        'mount -t tmpfs -o size=64k tmpfs "$0" || exit 99; "$@"; code=$?; '
        'echo "--- $(head -n 1 "$0/run.csv" | tr -s " ")"; ls "$0"; exit $code'
    )
    command = [sys.executable, "-m", "nibble.cli", "run", "--duration", "2", "--out", str(disk / "run.csv")]
    done = subprocess.run(
        ["unshare", "--mount", "sh", "-c", script, str(disk), *command],
        capture_output=True,
        text=True,
        cwd=REPO,
        env={**os.environ, "TMPDIR": str(tmpdir), "PYTHONPATH": str(REPO), "MPLBACKEND": "Agg"},
        timeout=300,
    )
    assert done.returncode == 1, done.stdout + done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "No space left on device" in lines[0], done.stderr
    report = done.stdout.split("--- ", 1)[1].splitlines()
    assert report[0].startswith("# status: failed: No space left on device"), report
    assert "run.summary.json" not in report[1:]
    assert not list(tmpdir.iterdir())
