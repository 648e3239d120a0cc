"""Third-party engines (libcosim, Ecos) on the toy two-mass SSP, against its exact Jacobi solution.

With the inputs held constant over a step and both masses integrated exactly, a fixed-step
Jacobi run has a closed form (`monolithic_held_solution` with weights old=1, new=0): the
engines must reproduce it to rounding, which they do only if they load the SSP's FMUs and
connections, apply the parameter set we push through their APIs, propagate the initial
outputs to the inputs before the first step and couple with the previous step's outputs.
"""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

import numpy as np
import pytest
from toy_support import toy  # tests/toy_support.py

from master.simulation import run as master_run
from nibble.engines import EngineError, ecos_cli_program, run_ssp_with
from nibble.engines.programs import _c_compiler, host_program
from nibble.hostenv import merged_environment

pytestmark = pytest.mark.interop  # libcosim and Ecos run the toy SSP

STEP = 1e-3
STOP = 0.5
N_STEPS = 500
RECORD = ["a.x1", "a.v1", "b.x2", "b.v2", "b.F"]
# Parameter set of the SSP we test with: every value differs from the FMUs' start values, so
# an engine that ignored it (as all of them ignore .ssv files) would be visibly wrong.
CHANGED_PARAMETERS = {
    "a.m1": 1.5,
    "a.k1": 160.0,
    "a.c1": 0.8,
    "a.x1_start": 0.05,
    "a.v1_start": 0.3,
    "b.m2": 0.7,
    "b.k2": 80.0,
    "b.c2": 0.1,
    "b.kc": 260.0,
    "b.x2_start": -0.02,
    "b.elongation_start": -0.07,  # x2_start - x1_start
}


# Every parameter of the toy (the owner of tests/master/toy may add some): ours over its defaults.
SSV_PARAMETERS = {**toy.PARAMETERS, **CHANGED_PARAMETERS}


@pytest.fixture(scope="module")
def toy_fmus(tmp_path_factory) -> dict[str, Path]:
    return toy.build_toy_fmus(tmp_path_factory.mktemp("toy_fmus"))


@pytest.fixture(scope="module")
def toy_ssp(toy_fmus, tmp_path_factory) -> Path:
    """SSP archive whose .ssv (bound at system level) holds SSV_PARAMETERS."""
    directory = tmp_path_factory.mktemp("toy_ssp")
    return toy.write_toy_ssp(
        directory / "src", toy_fmus, archive=directory / "toy.ssp", parameters=SSV_PARAMETERS
    )


@pytest.fixture(scope="module")
def default_toy_ssp(toy_fmus, tmp_path_factory) -> Path:
    """SSP directory whose .ssv equals the FMUs' start values (what a stock CLI can run)."""
    return toy.write_toy_ssp(tmp_path_factory.mktemp("toy_default") / "ssp", toy_fmus)


def _jacobi_reference(parameters: dict) -> np.ndarray:
    """Rows [x1, v1, x2, v2, F] of the exact fixed-step Jacobi result (inputs held from the last step)."""
    return toy.monolithic_held_solution(STEP, N_STEPS, 1.0, 0.0, parameters)


def _assert_matches(result: dict, reference: np.ndarray, atol: float) -> None:
    np.testing.assert_allclose(result["time"], STEP * np.arange(N_STEPS + 1), rtol=0, atol=1e-12)
    for column, key in enumerate(RECORD):
        np.testing.assert_allclose(result[key], reference[:, column], rtol=0, atol=atol, err_msg=key)


@pytest.mark.parametrize("engine", ["libcosim", "ecos"])
def test_engine_reproduces_exact_jacobi_solution_with_the_bound_parameter_set(engine, toy_ssp):
    result = run_ssp_with(engine, toy_ssp, STOP, STEP, None, RECORD)
    reference = _jacobi_reference(SSV_PARAMETERS)
    # Sanity of the reference: the motion is large compared with the tolerance.
    assert np.ptp(reference[:, 0]) > 0.05 and np.ptp(reference[:, 4]) > 5.0
    _assert_matches(result, reference, atol=1e-11)


@pytest.mark.parametrize("engine", ["libcosim", "ecos"])
def test_parameters_override_the_bound_set_with_the_declared_types(engine, toy_ssp):
    # b.kc given as int and a.k1 as float: both are Real in the FMUs.
    overrides = {"a.k1": 90.0, "b.kc": 150}
    result = run_ssp_with(engine, toy_ssp, STOP, STEP, overrides, RECORD)
    _assert_matches(result, _jacobi_reference({**SSV_PARAMETERS, **overrides}), atol=1e-11)
    unchanged = _jacobi_reference(SSV_PARAMETERS)
    assert np.max(np.abs(result["a.x1"] - unchanged[:, 0])) > 1e-3


def test_engines_agree_with_our_jacobi_master(toy_ssp):
    ours = master_run(toy_ssp, stop_time=STOP, step=STEP, algorithm="jacobi", record=RECORD)
    for engine in ("libcosim", "ecos"):
        theirs = run_ssp_with(engine, toy_ssp, STOP, STEP, None, RECORD)
        for key in RECORD:
            np.testing.assert_allclose(theirs[key], ours[key], rtol=0, atol=1e-11, err_msg=f"{engine} {key}")


def test_stock_ecos_cli_runs_the_unchanged_ssp_to_its_six_decimals(default_toy_ssp):
    result = run_ssp_with("ecos-cli", default_toy_ssp, STOP, STEP, None, RECORD)
    # The CLI prints fixed-point values with 6 decimals: agreement to half a unit of the last one.
    _assert_matches(result, _jacobi_reference(toy.PARAMETERS), atol=5.01e-7)


def test_ecos_cli_refuses_parameters_it_cannot_apply(toy_ssp, default_toy_ssp):
    with pytest.raises(EngineError, match=r"a\.k1 = 160\.0 \(FMU start 100"):
        run_ssp_with("ecos-cli", toy_ssp, STOP, STEP, None, RECORD)
    with pytest.raises(EngineError, match=r"b\.kc = 300\.0"):
        run_ssp_with("ecos-cli", default_toy_ssp, STOP, STEP, {"b.kc": 300.0}, RECORD)


def test_non_python_host_crashes_without_libpython_and_runs_with_the_host_environment(
    default_toy_ssp, tmp_path
):
    command = [
        str(ecos_cli_program()),
        "simulate",
        "--path",
        str(default_toy_ssp),
        "--stopTime",
        "0.01",
        "--stepSize",
        "0.001",
        "-l",
        "warn",
    ]
    bare = {k: v for k, v in os.environ.items() if k not in ("LD_PRELOAD", "PYTHONHOME", "PYTHONPATH")}
    without = subprocess.run(command, cwd=tmp_path, env=bare, capture_output=True, timeout=120)
    assert without.returncode != 0  # the FMU calls the Python C API with no interpreter loaded
    # The stock CLI lets each FMU start and stop Python itself, which now and then corrupts the
    # heap (docs/THIRD_PARTY_TOOLS.md, Known problems): a death by signal is run once more.
    for _ in range(3):
        with_env = subprocess.run(
            command, cwd=tmp_path, env=merged_environment(bare), capture_output=True, timeout=120
        )
        if with_env.returncode >= 0:
            break
    assert with_env.returncode == 0, with_env.stderr.decode()
    assert (tmp_path / "ssp.csv").read_text().count("\n") >= 11


def test_fmu_failure_is_reported_by_libcosim_with_the_fmu_message(toy_ssp):
    # (Ecos ignores the fmi2DoStep status: it crashes or silently freezes the outputs, so it
    # cannot be tested for this; see docs/THIRD_PARTY_TOOLS.md.)
    with pytest.raises(EngineError, match="toy failure requested after 5 steps"):
        run_ssp_with("libcosim", toy_ssp, 0.02, STEP, {"a.fail_after_steps": 5}, ["a.x1"])


def test_bad_requests_name_what_is_wrong(toy_ssp):
    with pytest.raises(EngineError, match="component 'a' has no variable 'x9'"):
        run_ssp_with("ecos", toy_ssp, STOP, STEP, None, ["a.x9"])
    with pytest.raises(EngineError, match="no component 'c'"):
        run_ssp_with("libcosim", toy_ssp, STOP, STEP, {"c.k": 1.0}, RECORD)
    with pytest.raises(EngineError, match="not a whole number of steps"):
        run_ssp_with("libcosim", toy_ssp, 0.0105, STEP, None, RECORD)
    with pytest.raises(EngineError, match="unknown engine 'omsimulator'"):
        run_ssp_with("omsimulator", toy_ssp, STOP, STEP, None, RECORD)
    with pytest.raises(EngineError, match="Integer"):
        run_ssp_with("ecos", toy_ssp, STOP, STEP, {"a.fail_after_steps": 2.5}, RECORD)


#: A library whose destructor notes in $EXIT_PROBE_FILE which program ran its exit handlers
#: (a line per process: Ecos unpacks the archives with `unzip` child processes).
EXIT_PROBE_SOURCE = r"""
#define _GNU_SOURCE
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
__attribute__((destructor)) static void note_exit_handlers(void) {
    const char* path = getenv("EXIT_PROBE_FILE");
    FILE* file = path ? fopen(path, "a") : NULL;
    if (file) { fprintf(file, "%s\n", program_invocation_short_name); fclose(file); }
}
"""


def _programs_that_ran_exit_handlers(marker: Path) -> list[str]:
    return marker.read_text().split() if marker.exists() else []


@pytest.mark.parametrize("engine", ["libcosim", "ecos"])
def test_host_program_leaves_without_exit_handlers(engine, toy_ssp, tmp_path, monkeypatch):
    """Our C hosts end by _exit once their output is written: at exit() a pythonfmu FMU binary
    without our guard releases its interpreter guard twice and may abort the host after its
    run (docs/THIRD_PARTY_TOOLS.md, "Process exit"). Library destructors, run by exit() after
    the atexit handlers, are the probe."""
    probe = tmp_path / "exit_probe.so"
    source = tmp_path / "exit_probe.c"
    source.write_text(EXIT_PROBE_SOURCE)
    subprocess.run([_c_compiler(), "-shared", "-fPIC", "-o", str(probe), str(source)], check=True)
    host = host_program(f"{engine}_host").name  # built first: the compiler must run without the probe
    marker = tmp_path / "exit_handlers.txt"
    monkeypatch.setenv("LD_PRELOAD", str(probe))
    monkeypatch.setenv("EXIT_PROBE_FILE", str(marker))
    # The probe sees a normal exit (so its silence below means something).
    subprocess.run(["true"], env=merged_environment(), check=True)
    assert _programs_that_ran_exit_handlers(marker) == ["true"]

    result = run_ssp_with(engine, toy_ssp, 0.01, STEP, None, ["a.x1"])
    np.testing.assert_allclose(result["a.x1"], _jacobi_reference(SSV_PARAMETERS)[:11, 0], rtol=0, atol=1e-11)
    assert host not in _programs_that_ran_exit_handlers(marker)
