"""Class 9: every temporary folder is removed on every way out. Each command runs with TMPDIR
pointed at an empty folder of its own and must leave it empty: a run (with its plot), the
monolithic reference, sweeps in-process and on Dask workers, a study, a run refused for a bad
parameter (by the master or by a unit), a run that diverges, `nibble check` of a good and of a
hostile FMU, and runs and sweeps stopped by SIGTERM or Ctrl-C half-way. (A process killed with
SIGKILL cannot clean up: nothing can, so it is not a case here.)"""

from __future__ import annotations

import signal
from pathlib import Path

import pytest
from reliability_support import fmu_with, unpack, wait_for, write_zeros_member

GRID = ["--speeds-mph", "70", "--imbalances-g", "28", "--duration", "0.05", "--runup", "none"]


def _left_behind(tmpdir: Path) -> list[str]:
    return sorted(str(p.relative_to(tmpdir)) for p in tmpdir.rglob("*"))


def _rows(path: Path) -> int:
    with open(path, "rb") as f:
        return sum(1 for line in f if not line.startswith(b"#")) - 1


@pytest.mark.slow
@pytest.mark.parametrize(
    ("arguments", "code"),
    [
        (["run", "--duration", "0.05", "--plot"], 0),
        (["run", "--duration", "0.05", "--monolithic"], 0),
        (["run", "--duration", "0.05", "--set", "suspension.Ktr=-1"], 2),  # refused by the master
        (["run", "--duration", "0.05", "--set", "suspension.M_ring=1000"], 2),  # refused by the unit
        (["run", "--duration", "2", "--step", "0.05"], 1),  # diverges
        (["sweep", *GRID, "--workers", "0"], 0),
        (["sweep", *GRID, "--workers", "1"], 0),  # a Dask cluster: its scratch space too
        (
            [
                "sensitivity",
                "--speeds-mph",
                "70",
                "--factors",
                "steering.Cb2",
                "--duration",
                "0.05",
                "--workers",
                "0",
            ],
            0,
        ),
        (["calibrate", "--bounds", "1e-9:10", "--workers", "0"], 2),  # refused after reading the SSP
    ],
    ids=[
        "run",
        "monolithic",
        "bad parameter",
        "refused by a unit",
        "diverged",
        "sweep",
        "Dask sweep",
        "sensitivity",
        "calibrate refused",
    ],
)
def test_a_command_leaves_nothing_in_tmpdir(cli, tmp_path, arguments, code):
    out = tmp_path / ("run.csv" if arguments[0] == "run" else arguments[0])
    done = cli(*arguments, "--out", out)
    assert done.returncode == code, done.output
    assert _left_behind(done.tmpdir) == []


def test_check_leaves_nothing_in_tmpdir_whether_it_passes_or_refuses(cli, front_corner, tmp_path):
    tire = unpack(front_corner, tmp_path / "corner") / "resources" / "Tire.fmu"
    good = cli("check", tire, "--role", "tire")
    assert good.returncode == 0 and "PASS" in good.stdout, good.output
    bomb = fmu_with(
        tire, tmp_path / "bomb.fmu", extra=lambda zf: write_zeros_member(zf, "resources/b.bin", 64 << 20)
    )
    refused = cli("check", bomb, "--role", "tire")
    assert refused.returncode == 2, refused.output
    assert _left_behind(good.tmpdir) == []


@pytest.mark.parametrize(
    ("number", "code"), [(signal.SIGTERM, 143), (signal.SIGINT, 130)], ids=["SIGTERM", "Ctrl-C"]
)
def test_a_run_stopped_half_way_leaves_nothing_in_tmpdir(start, tmp_path, number, code):
    out = tmp_path / "run.csv"
    run = start("run", "--duration", "60", "--out", out)
    wait_for(lambda: out.exists() and _rows(out) > 50, what="the run under way")
    assert _left_behind(run.tmpdir)  # the FMUs are extracted there while it runs
    run.signal(number, group=number == signal.SIGINT)
    returncode, _, stderr, _ = run.finish()
    assert returncode == code, stderr
    assert _left_behind(run.tmpdir) == []


@pytest.mark.slow
@pytest.mark.parametrize("workers", ["0", "1"], ids=["in-process", "Dask"])
def test_a_sweep_stopped_half_way_leaves_nothing_in_tmpdir(start, tmp_path, workers):
    out = tmp_path / "sweep"
    grid = ["--speeds-mph", "60:80:1", "--imbalances-g", "28", "--duration", "0.2", "--runup", "none"]
    sweep = start("sweep", *grid, "--workers", workers, "--out", out)
    wait_for(lambda: len(list((out / "cache").glob("*.json"))) >= 1, timeout=120, what="a finished run")
    sweep.signal(signal.SIGTERM)
    returncode, _, stderr, _ = sweep.finish()
    assert returncode == 143, stderr
    assert _left_behind(sweep.tmpdir) == []
