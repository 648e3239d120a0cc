"""Where a command writes: checked before anything is simulated, held by one run, invalidated
when the run starts stepping.

An output path must be writable, must not be a directory (or, for a folder of outputs, a file)
and must not be one of the run's inputs (the SSP, a parameter set, measured data) nor lie inside
an input folder. A run holds an exclusive lock on ``<out>.lock`` (`output_lock`) from before it
checks anything else until it ends: a second run on the same path is refused at once, naming
the run that holds it. A run refused for any reason changes no file. When a run starts stepping,
the files an earlier run left at the same path (the status sidecar, the summary, the plot) are
removed, so a run that fails, is interrupted or killed never leaves a file that passes for its
result; the CSV itself says ``running`` until the run ends (``master.series_files``).
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import os
import time
from collections.abc import Iterable, Iterator
from pathlib import Path


class OutputError(ValueError):
    """An output path that cannot or must not be written; the message says why."""


def _nearest_existing(path: Path) -> Path:
    while not path.exists() and path != path.parent:
        path = path.parent
    return path


def _check_not_an_input(path: Path, inputs: Iterable[Path | str], what: str) -> None:
    resolved = path.resolve()
    for item in inputs:
        source = Path(item).resolve()
        if resolved == source or (source.is_dir() and resolved.is_relative_to(source)):
            raise OutputError(f"{what} {path} is one of the run's inputs ({item}); choose another path")


def _check_writable(folder: Path, path: Path, what: str) -> None:
    existing = _nearest_existing(folder)
    if not existing.is_dir():
        raise OutputError(f"{what} {path}: {existing} is a file, not a folder")
    if not os.access(existing, os.W_OK | os.X_OK):
        raise OutputError(f"{what} {path}: {existing} is not writable")


def check_output_file(path: Path | str, inputs: Iterable[Path | str] = (), what: str = "--out") -> Path:
    """``path`` as a file to write, or OutputError naming the problem."""
    path = Path(path)
    if path.is_dir():
        hint = f"give a file name such as {path / 'run.csv'}" if what == "--out" else "move it away"
        raise OutputError(f"{what} {path} is a directory; {hint}")
    if path.exists() and not os.access(path, os.W_OK):
        raise OutputError(f"{what} {path} exists and is not writable")
    _check_writable(path.parent, path, what)
    _check_not_an_input(path, inputs, what)
    return path


def check_output_folder(path: Path | str, inputs: Iterable[Path | str] = (), what: str = "--out") -> Path:
    """``path`` as a folder of outputs, or OutputError naming the problem."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise OutputError(f"{what} {path} is a file; give a folder")
    _check_writable(path, path, what)
    _check_not_an_input(path, inputs, what)
    return path


def invalidate(paths: Iterable[Path]) -> None:
    """Remove what an earlier run wrote at these paths (missing ones are fine)."""
    for path in paths:
        Path(path).unlink(missing_ok=True)


def lock_path(path: Path) -> Path:
    return Path(path).with_name(Path(path).name + ".lock")


def _holder(fd: int) -> str:
    """Who holds a lock, as its holder wrote it into the lock file."""
    try:
        data = json.loads(os.pread(fd, 4096, 0).decode() or "{}")
        return f"pid {data['pid']}, started {data['started']}: {data['command']}"
    except (OSError, ValueError, KeyError, TypeError):
        return "a process that has not said who it is yet"


@contextlib.contextmanager
def output_lock(path: Path | str, command: str, what: str = "--out") -> Iterator[Path]:
    """Hold an exclusive lock on ``<path>.lock`` (flock: released by the system however the
    process ends) with this process's pid, start time and ``command`` in it; OutputError naming
    the holder when another process holds it. The lock file is removed when the block ends, and
    so are the folders made for it that stayed empty (a refused run leaves none)."""
    lock = lock_path(Path(path))
    made = [p for p in (lock.parent, *lock.parent.parents) if not p.exists()]  # deepest first
    lock.parent.mkdir(parents=True, exist_ok=True)
    try:
        with _locked(lock, command, what, path):
            yield lock
    finally:
        for folder in made:
            try:
                folder.rmdir()
            except OSError:
                break  # not empty: the run wrote there


@contextlib.contextmanager
def _locked(lock: Path, command: str, what: str, path: Path | str) -> Iterator[None]:
    while True:
        fd = os.open(lock, os.O_RDWR | os.O_CREAT, 0o666)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = _holder(fd)
            os.close(fd)
            raise OutputError(
                f"{what} {path} is being written by another run ({holder}); wait for it to end or"
                f" choose another {what}"
            ) from None
        try:
            same = os.fstat(fd).st_ino == os.stat(lock).st_ino
        except FileNotFoundError:
            same = False
        if same:
            break
        os.close(fd)  # its holder removed that file as we opened it: lock the one there now
    try:
        started = time.strftime("%Y-%m-%d %H:%M:%S", time.localtime())
        record = json.dumps({"pid": os.getpid(), "started": started, "command": command})
        os.ftruncate(fd, 0)
        os.pwrite(fd, record.encode() + b"\n", 0)
        yield
    finally:
        with contextlib.suppress(OSError):
            os.unlink(lock)
        os.close(fd)
