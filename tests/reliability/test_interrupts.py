"""Class 6: Ctrl-C and SIGTERM end a run, a sweep, a sensitivity study or a calibration promptly
with the status interrupted and exit status 130 / 143; an interrupted sweep run is not cached (as
failed or otherwise) and a re-run computes it; Ctrl-C reaches the whole process group, Dask
workers included, and the sweep still stops cleanly."""

from __future__ import annotations

import signal
from pathlib import Path

import pytest
from reliability_support import csv_status, wait_for

#: Seconds from the signal to the end of the process: a run stops at the next step (~1 ms); a
#: Dask sweep also closes its cluster.
PROMPT_S, PROMPT_CLUSTER_S = 5.0, 20.0
GRID = ["--imbalances-g", "28", "--duration", "0.2", "--runup", "none"]


def _rows(path: Path) -> int:
    with open(path, "rb") as f:
        return sum(1 for line in f if not line.startswith(b"#")) - 1


def _records(cache: Path) -> set[str]:
    return {p.stem for p in cache.glob("*.json")} if cache.exists() else set()


def _computed(cache: Path) -> list[str]:
    log = cache / "computed.log"
    return [line.split()[0] for line in log.read_text().splitlines()] if log.exists() else []


@pytest.mark.parametrize(
    ("number", "group", "code"),
    [(signal.SIGINT, False, 130), (signal.SIGTERM, False, 143), (signal.SIGINT, True, 130)],
    ids=["SIGINT", "SIGTERM", "Ctrl-C to the process group"],
)
def test_a_run_stops_promptly_marked_interrupted(start, tmp_path, number, group, code):
    out = tmp_path / "run.csv"
    run = start("run", "--duration", "60", "--plot", "--out", out)
    wait_for(lambda: out.exists() and _rows(out) > 20, what="the run under way")
    run.signal(number, group=group)
    returncode, _, stderr, took = run.finish()
    assert returncode == code, stderr
    assert took < PROMPT_S
    assert f"interrupted by {signal.Signals(number).name}" in stderr
    assert csv_status(out).startswith("interrupted")
    assert not (tmp_path / "run.summary.json").exists() and not (tmp_path / "run.png").exists()


def test_a_second_ctrl_c_stops_at_once(start, tmp_path):
    out = tmp_path / "run.csv"
    run = start("run", "--duration", "60", "--out", out)
    wait_for(lambda: out.exists() and _rows(out) > 20, what="the run under way")
    run.signal(signal.SIGINT, group=True)
    run.signal(signal.SIGINT, group=True)
    returncode, _, stderr, took = run.finish()
    assert returncode == 130 and took < PROMPT_S, stderr
    assert "Traceback" not in stderr
    assert not csv_status(out).startswith(("running", "complete", "failed"))


@pytest.mark.slow
def test_an_in_process_sweep_stops_and_does_not_cache_the_interrupted_run(start, cli, tmp_path):
    out = tmp_path / "sweep"
    cache = out / "cache"
    speeds = ["--speeds-mph", "60:80:1"]
    sweep = start("sweep", *speeds, *GRID, "--workers", "0", "--out", out)
    wait_for(lambda: len(_records(cache)) >= 2, what="two finished runs")
    sweep.signal(signal.SIGINT, group=True)
    returncode, _, stderr, took = sweep.finish()
    assert returncode == 130 and took < PROMPT_S, stderr
    assert "interrupted by SIGINT" in stderr and "Traceback" not in stderr
    finished = _records(cache)
    assert finished == set(_computed(cache))  # no record of the interrupted run, failed or not
    assert not (out / "sweep_table.csv").exists()
    done = cli("sweep", "--speeds-mph", "60,61,62", *GRID, "--workers", "0", "--out", out)
    assert done.returncode == 0, done.output
    computed = _computed(cache)
    assert len(computed) == len(set(computed))  # nothing finished was computed again
    cached = min(3, len(finished))  # in-process runs go in grid order: 60, 61, 62, ... mph
    assert f"3 runs ({3 - cached} computed, {cached} cached" in done.stdout, done.stdout


@pytest.mark.slow
def test_a_dask_sweep_stops_on_ctrl_c_to_its_whole_process_group(start, tmp_path):
    """The workers get the Ctrl-C too: they ignore it and the client stops the sweep."""
    out = tmp_path / "sweep"
    cache = out / "cache"
    sweep = start("sweep", "--speeds-mph", "60:80:1", *GRID, "--workers", "1", "--out", out)
    wait_for(lambda: len(_records(cache)) >= 2, timeout=120, what="two finished runs")
    sweep.signal(signal.SIGINT, group=True)
    returncode, _, stderr, took = sweep.finish()
    assert returncode == 130, stderr
    assert took < PROMPT_CLUSTER_S
    assert "interrupted by SIGINT" in stderr
    assert "Traceback" not in stderr and "FuturesCancelledError" not in stderr
    assert _records(cache) == set(_computed(cache))


@pytest.mark.parametrize(
    ("command", "arguments", "cache_folder"),
    [
        ("sensitivity", ["--speeds-mph", "70,75", "--factors", "steering.Cb2"], "cache"),
        ("calibrate", ["--parameters", "steering.Cb2", "--max-nfev", "5"], "cache"),
    ],
)
def test_studies_stop_on_ctrl_c(start, tmp_path, command, arguments, cache_folder):
    out = tmp_path / command
    cache = out / cache_folder
    study = start(command, *arguments, "--duration", "0.2", "--workers", "0", "--out", out)
    wait_for(lambda: len(_records(cache)) >= 1, timeout=120, what="a finished run")
    study.signal(signal.SIGINT, group=True)
    returncode, _, stderr, took = study.finish()
    assert returncode == 130 and took < PROMPT_S, stderr
    assert "interrupted by SIGINT" in stderr and "Traceback" not in stderr
    assert _records(cache) == set(_computed(cache))
