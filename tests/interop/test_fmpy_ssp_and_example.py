"""The unchanged archive in FMPy's own SSP simulator, and the plain-FMPy example master.

Both against our master on the same case: ``fmpy.ssp.simulate_ssp`` couples with fixed-step
Jacobi (every FMU steps from the previous step's outputs), so it is compared with
``--algorithm jacobi``; ``examples/fmpy_master.py`` is Gauss-Seidel. ``simulate_ssp`` ignores the
parameter bindings and starts every connected input at 0 (for one step the suspension carries no
wheel load): without ``parameter_set=`` the answer is the default case only because the FMUs'
start values are the F150 set, and the start-up transient it leaves has died out in the
steady-state window. With ``parameter_set=read_ssv(...)`` of a shipped set it runs that set: FMPy
0.3 turns every Boolean it finds in the set on, so the sets list only the switches they turn on.
"""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from master.simulation import run
from nibble.nvh import SUMMARY_VARIABLES, nibble_summary

pytestmark = pytest.mark.slow  # FMPy runs of the whole archive

REPO = Path(__file__).resolve().parents[2]
STEP = 5e-4  # the SSD's default step (at 1 ms Jacobi is self-excited on f150)
#: FMPy's runs: 2 s, whose summary is within 0.1 % of 4 s's (FMPy's and ours agree to 0.04 % there)
STOP = 2.0
EXAMPLE_STOP = 4.0  # examples/fmpy_master.py's run


@pytest.fixture(scope="module")
def ours(native_archive):
    """``nibble run`` on each case, on the native build (equal to the pythonfmu one to 1e-9)."""

    def summary(algorithm: str, parameter_set: str = "F150", stop_time: float = STOP):
        result = run(
            native_archive,
            stop_time=stop_time,
            step=STEP,
            algorithm=algorithm,
            parameter_set=parameter_set,
            record=list(SUMMARY_VARIABLES),
        )
        # the energy check of the rack bond may flag Jacobi "inaccurate" (it is conservative); what is
        # compared below is each run's summary against FMPy's
        assert result.status in ("complete", "inaccurate")
        return nibble_summary(result.time, result.columns)

    found = {"jacobi": summary("jacobi"), "gauss-seidel": summary("gauss-seidel", stop_time=EXAMPLE_STOP)}
    found["jacobi", "Thesis"] = summary("jacobi", "Thesis")
    return found


def test_fmpy_simulate_ssp_runs_the_unchanged_archive_within_2_percent(front_corner_archive, ours):
    from fmpy.ssp.simulation import simulate_ssp

    rows = simulate_ssp(str(front_corner_archive), stop_time=STOP, step_size=STEP)
    # Its rows are stamped with the time at the start of the step they end.
    time = rows["time"] + STEP
    assert time[-1] >= STOP - 1e-9  # (its loop `while time < stop` may take one step more)
    theirs = nibble_summary(time, {k: rows[k] for k in SUMMARY_VARIABLES})
    assert rows["suspension.Fz_hub"].min() > 0.0  # the inputs started at 0, the wheel came back
    reference = ours["jacobi"]
    assert reference.sw_acc_deg_s2 > 100.0  # the 28 g rim weight at 75 mph: 167 deg/s2, not zero
    assert theirs.sw_acc_deg_s2 == pytest.approx(reference.sw_acc_deg_s2, rel=0.02)
    assert theirs.tie_rod_force_lbf == pytest.approx(reference.tie_rod_force_lbf, rel=0.02)
    assert np.isfinite(rows["steering.sw_acc"]).all()


@pytest.mark.subprocess
def test_the_plain_fmpy_example_agrees_with_nibble_run_gauss_seidel(front_corner_archive, ours):
    script = REPO / "examples" / "fmpy_master.py"
    code = [line for line in script.read_text().splitlines() if line.strip()]
    assert len(script.read_text().splitlines()) <= 80
    assert not any(re.match(r"\s*(from|import)\s+(nibble|master|fmus)\b", line) for line in code)
    done = subprocess.run(
        [sys.executable, str(script), str(front_corner_archive.parent)],
        capture_output=True,
        text=True,
        timeout=600,
        cwd=REPO,
    )
    assert done.returncode == 0, done.stderr[-3000:]
    printed = float(re.search(r"first-order SW acceleration: ([0-9.]+) deg/s2", done.stdout).group(1))
    assert printed == pytest.approx(ours["gauss-seidel"].sw_acc_deg_s2, rel=0.02)


@pytest.mark.parametrize("set_name", ["F150", "Thesis"])
def test_fmpy_simulate_ssp_applies_each_shipped_parameter_set(native_archive, ours, set_name):
    """The call a user of FMPy makes: ``simulate_ssp(..., parameter_set=read_ssv(...))``, on the
    native archive (the SSD and its sets are the pythonfmu archive's; FMPy on that one, above)."""
    from fmpy.ssp.simulation import simulate_ssp
    from fmpy.ssp.ssd import read_ssv

    parameter_set = read_ssv(str(native_archive), f"resources/{set_name}.ssv")
    rows = simulate_ssp(str(native_archive), stop_time=STOP, step_size=STEP, parameter_set=parameter_set)
    theirs = nibble_summary(rows["time"] + STEP, {k: rows[k] for k in SUMMARY_VARIABLES})
    reference = ours["jacobi"] if set_name == "F150" else ours["jacobi", set_name]
    assert theirs.sw_acc_deg_s2 == pytest.approx(reference.sw_acc_deg_s2, rel=0.02)
    assert theirs.tie_rod_force_lbf == pytest.approx(reference.tie_rod_force_lbf, rel=0.02)
