"""Code that may kill its process, run in a child: an FMU's binary and a whole supervised run.

The FMUs run in the master's own process (FMI has no other way), so a unit whose binary is
truncated or corrupt, or that faults in a step, ends the process with a signal (SIGBUS,
SIGSEGV) that no Python code survives. Two defences, both on a forked child (a fork costs
milliseconds, no new interpreter):

* `try_load`: extract, load and instantiate one FMU in a child and report how that ended
  (``nibble check``; and, after a supervised run died, which unit it was);
* `supervised`: run a function in a child in its own temporary folder; when the child dies of
  a signal, the parent reports the signal by name, marks the run's file ``failed`` and removes
  the folder. Ctrl-C and SIGTERM sent to the parent are passed on to the child once each; a
  parent killed outright takes the child with it (``PR_SET_PDEATHSIG``).
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import shutil
import signal
import sys
import tempfile
import traceback
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

#: What a unit's binary most likely is when loading it kills the process with these signals.
CAUSES = {
    signal.SIGBUS: "its binary is truncated or corrupt",
    signal.SIGSEGV: "its code accessed invalid memory",
    signal.SIGILL: "its binary is not for this processor",
    signal.SIGABRT: "it aborted",
    signal.SIGFPE: "it divided by zero",
}


def signal_name(number: int) -> str:
    """``SIGBUS (bus error)``: the name and what the system calls it."""
    try:
        name = signal.Signals(number).name
    except ValueError:
        return f"signal {number}"
    description = signal.strsignal(number) or ""
    return f"{name} ({description.lower()})" if description else name


@dataclass(frozen=True)
class Ending:
    """How a child ended: its exit status, or the signal that killed it, and what it said."""

    code: int | None
    signal: int | None
    message: str = ""

    @property
    def ok(self) -> bool:
        return self.code == 0

    def load_problem(self) -> str | None:
        """What the ending of `try_load` says of the FMU (None: it loaded)."""
        if self.ok:
            return None
        if self.signal is None:
            return f"cannot be loaded and instantiated: {self.describe()}"
        cause = CAUSES.get(self.signal, "it crashed")  # type: ignore[call-overload]
        return f"loading and instantiating it kills the process, {signal_name(self.signal)}: {cause}"

    def describe(self) -> str:
        if self.signal is not None:
            return f"died of {signal_name(self.signal)}"
        return self.message or f"exit status {self.code}"


def _die_with_parent(parent: int) -> None:
    """In a child: the kernel kills it when the parent dies (Linux; elsewhere nothing)."""
    with contextlib.suppress(OSError, AttributeError):
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
    if os.getppid() != parent:  # the parent died before the call took effect
        os._exit(128 + signal.SIGKILL)


def _fork(work: Callable[[], int], supervise: bool) -> tuple[int, int]:
    """Start ``work()`` in a child; returns (pid, read end of a pipe with the error it raised).
    ``supervise``: the child gets a process group of its own and shows a traceback as an
    uncaught error would."""
    read, write = os.pipe()
    parent = os.getpid()
    sys.stdout.flush()
    sys.stderr.flush()
    pid = os.fork()
    if pid:
        os.close(write)
        if supervise:  # also here: no Ctrl-C may reach the child before its own call
            with contextlib.suppress(OSError):
                os.setpgid(pid, pid)
        return pid, read
    code = 1  # the child: never returns into the parent's code
    try:
        os.close(read)
        if supervise:
            os.setpgid(0, 0)  # Ctrl-C reaches the parent, which passes it on once
        _die_with_parent(parent)
        code = work()
    except BaseException as error:  # noqa: BLE001 - told to the parent, as an uncaught error would be
        text = f"{type(error).__name__}: {error}" if str(error) else type(error).__name__
        os.write(write, text.encode(errors="replace")[:4000])
        if supervise:
            traceback.print_exc()
    finally:
        with contextlib.suppress(BaseException):
            sys.stdout.flush()
            sys.stderr.flush()
        os._exit(code)


def _wait(pid: int, read: int) -> Ending:
    with os.fdopen(read, "rb") as pipe:
        message = pipe.read().decode(errors="replace").strip()
    _, status = os.waitpid(pid, 0)
    if os.WIFSIGNALED(status):
        return Ending(None, os.WTERMSIG(status), message)
    return Ending(os.WEXITSTATUS(status), None, message)


def try_load(fmu_path: Path | str, name: str = "check") -> Ending:
    """Extract, load and instantiate an FMU in a child, then free it: how the child ended."""
    scratch = Path(tempfile.mkdtemp(prefix="nibble-load-"))

    def load() -> int:
        from master.execution import instantiate

        instance = instantiate(Path(fmu_path), name, scratch / "fmu")
        instance.release()
        return 0

    try:
        return _wait(*_fork(load, supervise=False))
    finally:
        shutil.rmtree(scratch, ignore_errors=True)


@contextlib.contextmanager
def _forwarding(child: int) -> Iterator[None]:
    """While the child runs, SIGINT and SIGTERM to this process go to the child instead."""

    def forward(number: int, _frame: object) -> None:
        with contextlib.suppress(ProcessLookupError):
            os.kill(child, number)

    previous = {n: signal.signal(n, forward) for n in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for number, handler in previous.items():
            signal.signal(number, handler)


def supervised(work: Callable[[], int]) -> Ending:
    """``work()`` in a child with a temporary folder of its own (TMPDIR), removed however the
    child ends; its exit status, or the signal that killed it."""
    scratch = tempfile.mkdtemp(prefix="nibble-run-")

    def child() -> int:
        os.environ["TMPDIR"] = tempfile.tempdir = scratch
        return work()

    try:
        pid, read = _fork(child, supervise=True)
        with _forwarding(pid):
            return _wait(pid, read)
    finally:
        shutil.rmtree(scratch, ignore_errors=True)


def unit_that_dies(system_path: Path) -> str | None:
    """Which unit of a system kills the process that loads and instantiates it (each tried in a
    child of its own), said as an error message; None when every unit loads."""
    from master.ssp import open_system

    with open_system(system_path) as system:
        for component in system.components:
            fmu = system.fmu_path(component)
            ending = try_load(fmu, component.name)
            if ending.signal is not None:
                return f"unit {component.name} ({fmu.name}): {ending.load_problem()}"
    return None


def _identity(path: Path) -> tuple[int, int] | None:
    with contextlib.suppress(OSError):
        st = os.stat(path)
        return st.st_ino, st.st_mtime_ns
    return None


def supervise_run(work: Callable[[], int], out: Path, system: Path, name: str) -> int:
    """``work()`` (a run writing its time series to ``out``) `supervised`: its exit status, or,
    when it died of a signal, 1 after saying so (naming the unit when loading one alone kills
    the process too) and marking ``out`` failed if the run had started it."""
    from master.series_files import mark_abandoned

    before = _identity(out)
    ending = supervised(work)
    if ending.signal is None:
        return int(ending.code or 0)
    died = f"the run's process {ending.describe()}"
    culprit = unit_that_dies(system) or (
        f"{died}; every unit loads and instantiates on its own, so one of them faulted while stepping"
    )
    if out.exists() and _identity(out) != before:  # the run had started its file
        mark_abandoned(out, died)
        culprit += f"\nthe partial time series, marked failed, is in {out}"
    print(f"{name}: {culprit}", file=sys.stderr)
    return 1
