"""`nibble sweep --scheduler` on a Dask cluster whose processes share no files with the client.

A `dask scheduler` and two `dask worker` processes run as separate process groups, each in an
empty working directory of its own with a TMPDIR of its own (the workers import this checkout's
code through PYTHONPATH, as a cluster has the package installed; they get no data file of the
client's). The SSP travels as bytes with its SHA-256; the records come back to the client, which
keeps the cache and resumes from it.
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from nibble import cli, sweep
from nibble.defaults import REPO

pytestmark = pytest.mark.slow  # a Dask cluster per test

SWEEP = [
    "--speeds-mph",
    "70,76",
    "--imbalances-g",
    "0,28",
    "--duration",
    "0.3",
    "--step",
    "2e-3",
    "--runup",
    "none",
]
SCRATCH = "dask-scratch-space"  # Dask's own folder in a process's TMPDIR


def _start(name: str, root: Path, command: list[str]) -> tuple[subprocess.Popen, Path]:
    folder = root / name
    (folder / "cwd").mkdir(parents=True)
    (folder / "tmp").mkdir()
    env = {**os.environ, "TMPDIR": str(folder / "tmp"), "PYTHONPATH": str(REPO)}
    env.pop("DASK_TEMPORARY_DIRECTORY", None)
    log = (folder / "log").open("w")  # beside cwd and tmp, not in them
    process = subprocess.Popen(
        [sys.executable, "-m", *command],
        cwd=folder / "cwd",
        env=env,
        stdout=log,
        stderr=subprocess.STDOUT,
        start_new_session=True,  # its own process group: the nanny's worker process goes with it
    )
    log.close()
    return process, folder


def _group_alive(pgid: int) -> list[int]:
    """Processes of the process group `pgid` (one this test started) that still exist."""
    alive = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[2]) == pgid and fields[0] != "Z":
            alive.append(int(entry.name))
    return alive


def _stop(processes: list[subprocess.Popen]) -> None:
    """SIGTERM to each group we started, then SIGKILL to what is left; every group must be gone."""
    for process in processes:
        if process.poll() is None:
            os.killpg(process.pid, signal.SIGTERM)
    deadline = time.monotonic() + 20
    for process in processes:
        with contextlib.suppress(subprocess.TimeoutExpired):
            process.wait(timeout=max(0.1, deadline - time.monotonic()))
    while time.monotonic() < deadline and any(_group_alive(p.pid) for p in processes):
        time.sleep(0.1)
    for process in processes:
        if _group_alive(process.pid):
            os.killpg(process.pid, signal.SIGKILL)
        process.wait(timeout=10)
    left = {p.pid: _group_alive(p.pid) for p in processes}
    assert not any(left.values()), f"processes left behind: {left}"


@pytest.fixture()
def cluster(tmp_path, front_corner_archive):
    """(scheduler address, {name: folder}) of a scheduler and two workers, torn down however the
    test ends (also when a process fails to start)."""
    root = tmp_path / "cluster"
    processes: list[subprocess.Popen] = []
    folders: dict[str, Path] = {}
    try:
        address_file = root / "scheduler.json"  # the orchestrator (this test) reads it, no worker does
        process, folders["scheduler"] = _start(
            "scheduler",
            root,
            ["distributed.cli.dask_scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
             "--scheduler-file", str(address_file)],
        )  # fmt: skip
        processes.append(process)
        deadline = time.monotonic() + 60
        while not address_file.exists() and time.monotonic() < deadline:
            assert process.poll() is None, (folders["scheduler"] / "log").read_text()
            time.sleep(0.1)
        address = json.loads(address_file.read_text())["address"]
        for name in ("worker-1", "worker-2"):
            process, folders[name] = _start(
                name,
                root,
                ["distributed.cli.dask_worker", address, "--nthreads", "1", "--nworkers", "1",
                 "--no-dashboard", "--name", name],
            )  # fmt: skip
            processes.append(process)
        from distributed import Client

        with Client(address, timeout=60) as client:
            client.wait_for_workers(2, timeout=60)
            # worker name -> its process id (a lambda travels by value: workers cannot import tests)
            pids = dict(client.run(lambda dask_worker: (dask_worker.name, os.getpid())).values())
        yield address, folders, pids
    finally:
        _stop(processes)


def _table(out: Path) -> list[str]:
    return (out / "sweep_table.csv").read_text().splitlines()


def _outside_scratch(folder: Path) -> list[str]:
    """What a process wrote in its working directory or TMPDIR, other than Dask's scratch space."""
    found = [str(p.relative_to(folder)) for p in (folder / "cwd").rglob("*")]
    found += [str(p.relative_to(folder)) for p in (folder / "tmp").iterdir() if p.name != SCRATCH]
    return found


def test_sweep_on_a_cluster_without_shared_files_matches_the_local_run_and_resumes(cluster, tmp_path):
    address, folders, worker_pids = cluster
    ssp = str(REPO / "dist" / "FrontCorner.ssp")
    local, remote = tmp_path / "local", tmp_path / "remote"
    assert cli.main(["sweep", "--workers", "0", "--ssp", ssp, "--out", str(local), *SWEEP]) == 0

    assert cli.main(["sweep", "--scheduler", address, "--ssp", ssp, "--out", str(remote), *SWEEP]) == 0
    assert _table(remote) == _table(local)  # the same numbers, to the last digit
    first = json.loads((remote / "sweep.json").read_text())
    assert (first["runs"], first["computed"], first["failed"]) == (4, 4, 0)
    records = [json.loads(p.read_text()) for p in (remote / "cache").glob("*.json")]
    computed_by = {r["pid"] for r in records if "pid" in r}
    assert computed_by and computed_by <= set(worker_pids.values()), "runs must be computed on the workers"

    log_before = sweep.computed_log(remote / "cache")
    assert cli.main(["sweep", "--scheduler", address, "--ssp", ssp, "--out", str(remote), *SWEEP]) == 0
    second = json.loads((remote / "sweep.json").read_text())
    assert (second["computed"], second["cached"]) == (0, 4)  # the client's cache resumes
    assert sweep.computed_log(remote / "cache") == log_before
    assert _table(remote) == _table(local)

    for name, folder in folders.items():
        assert _outside_scratch(folder) == [], f"{name} wrote outside Dask's scratch space"
    for name, pid in worker_pids.items():  # the SSP reached the workers as bytes, into the scratch
        if pid in computed_by:  # (with four short runs one worker may have computed them all)
            assert list((folders[name] / "tmp" / SCRATCH).rglob("system.ssp")), name


def test_a_damaged_archive_is_refused_on_the_worker(cluster, tmp_path):
    """The worker checks the SHA-256 that travels with the bytes before it uses them."""
    from distributed import Client

    from nibble.sweep.worker import SystemArchive, evaluate

    address, _folders, _pids = cluster
    ssp = REPO / "dist" / "FrontCorner.ssp"
    spec = sweep.make_spec({"tire.speed": 33.0}, 0.1, 2e-3, ssp=ssp)
    archive = SystemArchive.of(ssp)
    damaged = dataclasses.replace(archive, data=archive.data[:-1] + bytes([archive.data[-1] ^ 1]))
    with Client(address, timeout=60) as client, pytest.raises(RuntimeError, match="arrived damaged"):
        client.submit(evaluate, spec, damaged, pure=False).result(timeout=60)
