"""A unit that kills its process: the FMUs run in the master's process, so a truncated binary
(SIGBUS when it is loaded) or a fault in a step (SIGSEGV) ends it with a signal. ``nibble check``
loads the binary in a child and fails such an FMU; ``nibble run`` runs supervised and says which
signal (and, when loading it alone kills a child too, which unit), exits 1, marks its file failed
and leaves no temporary folder."""

from __future__ import annotations

import zipfile
from pathlib import Path

import pytest
from reliability_support import csv_status, fmu_with, pack, unpack

NATIVE_SSP = Path(__file__).resolve().parents[2] / "dist" / "FrontCorner-native.ssp"

#: A Steering entry point that faults (SIGSEGV, as a wild pointer would) in its 21st step.
FAULTING_STEERING = b"""import os
import signal

from nibble_steering.common.slave import retain_entry_globals
from nibble_steering.steering.slave import Steering as _Steering


class Steering(_Steering):
    def do_step(self, current_time, step_size):
        if current_time > 20 * step_size:
            os.kill(os.getpid(), signal.SIGSEGV)
        return super().do_step(current_time, step_size)


retain_entry_globals(globals())
"""


def _truncated_binary(fmu: Path, target: Path) -> Path:
    with zipfile.ZipFile(fmu) as zf:
        binary = next(n for n in zf.namelist() if n.startswith("binaries/linux64/") and n.endswith(".so"))
        data = zf.read(binary)
    return fmu_with(fmu, target, replace={binary: data[: len(data) // 2]})


@pytest.fixture
def native_corner() -> Path:
    if not NATIVE_SSP.exists():
        pytest.skip("dist/FrontCorner-native.ssp missing: `nibble build` with a C compiler")
    return NATIVE_SSP


def _corner_with(ssp: Path, tmp_path: Path, fmu: str, make) -> Path:
    """The SSP with one of its FMUs replaced by ``make(original, target)``."""
    folder = unpack(ssp, tmp_path / "corner")
    original = folder / "resources" / fmu
    changed = make(original, tmp_path / fmu)
    changed.replace(original)
    return pack(folder, tmp_path / "corner.ssp")


def test_check_fails_a_unit_whose_binary_is_truncated(cli, native_corner, tmp_path):
    folder = unpack(native_corner, tmp_path / "members")
    fmu = _truncated_binary(folder / "resources" / "Tire.fmu", tmp_path / "Tire.fmu")
    done = cli("check", fmu, "--role", "tire")
    assert done.returncode == 1, done.output
    assert "FAIL loading and instantiating it kills the process, SIG" in done.stdout, done.output
    assert not list(done.tmpdir.iterdir())


def test_check_passes_a_unit_that_loads(cli, native_corner, tmp_path):
    folder = unpack(native_corner, tmp_path / "members")
    done = cli("check", folder / "resources" / "Tire.fmu", "--role", "tire")
    assert done.returncode == 0, done.output
    assert "ok   binary loads and instantiates" in done.stdout


def test_a_run_whose_unit_binary_is_truncated_names_the_unit_and_the_signal(cli, native_corner, tmp_path):
    ssp = _corner_with(native_corner, tmp_path, "Tire.fmu", _truncated_binary)
    out = tmp_path / "run.csv"
    out.write_text("# status: complete\ntime,x\n0.0,1.0\n")  # an earlier run's: the run never got to it
    done = cli("run", "--system", ssp, "--duration", "0.2", "--out", out)
    assert done.returncode == 1, done.output
    assert "unit tire (Tire.fmu)" in done.stderr and "kills the process, SIG" in done.stderr, done.stderr
    assert "Traceback" not in done.stderr and len(done.stderr.strip().splitlines()) == 1, done.stderr
    assert csv_status(out) == "complete"
    assert not list(done.tmpdir.iterdir())


def test_a_unit_that_faults_while_stepping_ends_the_run_failed_with_exit_1(cli, front_corner, tmp_path):
    def faulting(original: Path, target: Path) -> Path:
        return fmu_with(original, target, replace={"resources/Steering.py": FAULTING_STEERING})

    ssp = _corner_with(front_corner, tmp_path, "Steering.fmu", faulting)
    out = tmp_path / "run.csv"
    done = cli("run", "--system", ssp, "--duration", "0.2", "--plot", "--out", out)
    assert done.returncode == 1, done.output
    assert "died of SIGSEGV" in done.stderr and "faulted while stepping" in done.stderr, done.stderr
    assert "Traceback" not in done.stderr
    assert csv_status(out).startswith("failed: the run's process died of SIGSEGV")
    assert not (tmp_path / "run.summary.json").exists() and not (tmp_path / "run.png").exists()
    assert not list(done.tmpdir.iterdir())
