"""Reliability tests run the ``nibble`` command: ``nibble_main`` (tests/conftest.py) calls its
``main([...])`` in this process, for what a refusal, a status or an output says; ``cli`` and
``start`` start it as a user does, a fresh process with its own TMPDIR and no standard input,
for what only a process shows (signals, its peak RSS, its TMPDIR, a unit that kills it)."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import pytest
from cli_support import Completed

REPO = Path(__file__).resolve().parents[2]
#: Starts a command from a small process of its own and writes its peak RSS (see the script).
PEAK_RSS = REPO / "nibble" / "bench" / "peak_rss.py"
SSP = REPO / "dist" / "FrontCorner.ssp"
SSD_NS = "http://ssp-standard.org/SSP1/SystemStructureDescription"


def _environment(tmpdir: Path) -> dict[str, str]:
    env = dict(os.environ)
    env["TMPDIR"] = str(tmpdir)
    env["MPLBACKEND"] = "Agg"
    env.pop("PYTHONWARNINGS", None)
    return env


def command(*args: object) -> list[str]:
    return [sys.executable, "-m", "nibble.cli", *map(str, args)]


def _pythonpath(env: dict[str, str]) -> dict[str, str]:
    # this checkout, not an installed copy, whatever the working directory
    env["PYTHONPATH"] = os.pathsep.join([str(REPO), *filter(None, [env.get("PYTHONPATH")])])
    return env


def _wait(process: subprocess.Popen, timeout: float) -> int:
    """Exit status of a child, its process group killed after ``timeout``."""
    try:
        return process.wait(timeout)
    except subprocess.TimeoutExpired:
        os.killpg(process.pid, 9)
        process.wait()
        raise


def _peak_rss_mb(path: Path) -> float:
    """The command's peak RSS [MB] that PEAK_RSS wrote (0 if it wrote none)."""
    text = path.read_text().strip() if path.exists() else ""
    return int(text) / 1024.0 if text else 0.0


@pytest.fixture
def cli(tmp_path: Path) -> Callable[..., Completed]:
    """``cli("run", "--duration", "0.2")``: the nibble command in a fresh process with an empty
    TMPDIR of its own (``Completed.tmpdir``, checked by the tests of temporary files) and its
    peak RSS (``Completed.max_rss_mb``: its own, not this test process's; see PEAK_RSS)."""
    tmpdir = tmp_path / "tmpdir"
    tmpdir.mkdir()
    logs = tmp_path.parent / f"{tmp_path.name}-cli-logs"  # outside what the tests compare
    logs.mkdir(exist_ok=True)
    calls = [0]

    def run(*args: object, timeout: float = 300.0, cwd: Path | None = None) -> Completed:
        calls[0] += 1
        out, err = logs / f"{calls[0]}.out", logs / f"{calls[0]}.err"
        rss = logs / f"{calls[0]}.rss"
        with out.open("w") as stdout, err.open("w") as stderr:
            process = subprocess.Popen(
                [sys.executable, str(PEAK_RSS), str(rss), *command(*args)],
                stdout=stdout,
                stderr=stderr,
                stdin=subprocess.DEVNULL,
                env=_pythonpath(_environment(tmpdir)),
                cwd=cwd or tmp_path,
                start_new_session=True,  # a timeout kills the command with its parent
            )
            code = _wait(process, timeout)
        return Completed(code, out.read_text(), err.read_text(), tmpdir, _peak_rss_mb(rss))

    return run


@dataclass
class Background:
    process: subprocess.Popen
    tmpdir: Path

    def signal(self, number: int, group: bool = False) -> None:
        """``group``: to the whole process group, as Ctrl-C in a terminal does."""
        if group:
            os.killpg(self.process.pid, number)
        else:
            self.process.send_signal(number)

    def finish(self, timeout: float = 60.0) -> tuple[int, str, str, float]:
        """(exit status, stdout, stderr, seconds it took) after the process ends."""
        started = time.monotonic()
        stdout, stderr = self.process.communicate(timeout=timeout)
        return self.process.returncode, stdout, stderr, time.monotonic() - started


@pytest.fixture
def start(tmp_path: Path) -> Callable[..., Background]:
    """``start("run", ...)``: the nibble command started in the background (for signals), in a
    process group of its own."""
    tmpdir = tmp_path / "tmpdir-background"
    tmpdir.mkdir(exist_ok=True)
    processes: list[subprocess.Popen] = []

    def launch(*args: object) -> Background:
        process = subprocess.Popen(
            command(*args),
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            stdin=subprocess.DEVNULL,
            text=True,
            env=_pythonpath(_environment(tmpdir)),
            cwd=tmp_path,
            start_new_session=True,
        )
        processes.append(process)
        return Background(process, tmpdir)

    yield launch
    for process in processes:
        if process.poll() is None:
            os.killpg(process.pid, 9)
            process.wait()


@pytest.fixture(scope="session", autouse=True)
def front_corner(built_dist: Path) -> Path:
    """dist/FrontCorner.ssp built from the current sources: the system every ``nibble run`` here
    reads by default, so it is checked before any test of the folder."""
    return built_dist / SSP.name
