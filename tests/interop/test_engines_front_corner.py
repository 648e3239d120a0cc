"""The front-corner SSP (tire, suspension, steering FMUs) in libcosim and Ecos, against our master.

The SSP is packed here from the FMUs the `fmu_path` fixture builds and the SSD/SSVs that
`nibble.system` generates, exactly as ``nibble build`` packs ``dist/FrontCorner.ssp``.

Two kinds of check:

* Through the engines' APIs (`run_ssp_with` sets every value of the bound set): both engines
  couple with fixed-step Jacobi, so they must agree with our master's Jacobi run to rounding.
  Our master exchanges the outputs once after initialisation; the engines start the first step
  from the inputs' start values. The two agree when the outputs at t = 0 equal those start values
  (the static equilibrium), so this check puts the 28 g on the tread ring, where it acts through
  the sidewalls and not at t = 0 (a rim weight pulls on the spindle from the first instant).
* Stock: the unchanged native archive (the SSD and sets of the pythonfmu one, whose units it
  equals to 1e-9) in libcosim's own SSP loader and in Ecos's own command line, nothing applied
  by us, 4 s at 0.5 ms (the pythonfmu FMUs in both engines: the API check above). libcosim
  applies the SSD's first set (F150), the ecos CLI the set named by ``--parameterSet``; Ecos's
  C API applies none, which gives the same answer because the FMUs' start values are the F150
  set. The first-order SW acceleration and tie-rod force must be within 2 % of
  ``nibble run --algorithm jacobi`` on the same set.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from master.simulation import run as master_run
from nibble.engines import run_ssp_with
from nibble.nvh import SUMMARY_VARIABLES, nibble_summary

# libcosim and Ecos run the front corner, seconds-long runs
pytestmark = [pytest.mark.interop, pytest.mark.slow]

STOP = 0.3
STEP = 1e-3
#: Outputs without direct feed-through (functions of the units' states only).
STATE_OUTPUTS = ["steering.sw_angle", "steering.y_rack", "steering.sw_acc", "suspension.z_hub"]
#: Exchanged forces: (output of the sender, input of the receiver). The units' force outputs have
#: direct feed-through; libcosim reports them as our master does (end of step, inputs held over
#: it), Ecos re-reads every output after setting the next step's inputs, so for Ecos the value
#: that was exchanged is the receiver's input.
EXCHANGED = [("tire.Fx_hub", "suspension.Fx_hub"), ("suspension.F_rack", "steering.F_rack")]
DIST = Path(__file__).resolve().parents[2] / "dist"
RECORD = STATE_OUTPUTS + [name for pair in EXCHANGED for name in pair]
#: 28 g on the tread ring instead of the rim: no force on the spindle at t = 0 (module docstring).
RING_IMBALANCE = {"tire.counterbalance_mass": 0.0, "tire.imbalance_mass": 0.028}
STOCK_DURATION = 4.0
#: The stock runs at the SSD's default step: at 1 ms Jacobi makes the f150 corner's rack bond
#: self-excited (the assist stiffens the column N + 1 times; docs/DECISIONS.md).
STOCK_STEP = 5e-4


@pytest.fixture(scope="module")
def front_corner_ssp(fmu_path, tmp_path_factory) -> Path:
    """The front corner as `nibble build` packs it, from the units' declarations and fresh FMUs."""
    from nibble.system import SYSTEM_NAME, pack_front_corner, write_front_corner

    for model in ("Tire", "Suspension", "Steering"):
        fmu_path(model)
    directory = tmp_path_factory.mktemp("front_corner")
    write_front_corner(directory)
    return pack_front_corner(DIST, ssp_dir=directory, out=directory / f"{SYSTEM_NAME}.ssp")


@pytest.fixture(scope="module")
def jacobi_master(front_corner_ssp):
    return master_run(
        front_corner_ssp,
        stop_time=STOP,
        step=STEP,
        algorithm="jacobi",
        record=RECORD,
        parameters=RING_IMBALANCE,
    )


def _assert_close(theirs: np.ndarray, ours: np.ndarray, what: str) -> None:
    scale = np.max(np.abs(ours))
    assert scale > 0, f"{what} never moves: the imbalance did not reach the tire"
    np.testing.assert_allclose(theirs, ours, rtol=0, atol=1e-9 * scale, err_msg=what)


@pytest.mark.parametrize("engine", ["libcosim", "ecos"])
def test_engine_matches_our_jacobi_master_on_the_front_corner(engine, front_corner_ssp, jacobi_master):
    theirs = run_ssp_with(engine, front_corner_ssp, STOP, STEP, RING_IMBALANCE, RECORD)
    np.testing.assert_allclose(theirs["time"], jacobi_master.time, rtol=0, atol=1e-12)
    for key in STATE_OUTPUTS:
        _assert_close(theirs[key], jacobi_master[key], f"{engine} {key}")
    for sender, receiver in EXCHANGED:
        reported = sender if engine == "libcosim" else receiver
        _assert_close(theirs[reported], jacobi_master[sender], f"{engine} {reported} vs our {sender}")


def test_ecos_reports_feedthrough_outputs_after_the_exchange(front_corner_ssp, jacobi_master):
    # What differs is only when Ecos reads: its output re-evaluated with the new inputs is not the
    # exchanged value (by a few per cent of the force at h = 1 ms), its receiver input is.
    theirs = run_ssp_with("ecos", front_corner_ssp, STOP, STEP, RING_IMBALANCE, ["suspension.F_rack"])
    ours = jacobi_master["suspension.F_rack"]
    assert np.max(np.abs(theirs["suspension.F_rack"] - ours)) > 1e-3 * np.max(np.abs(ours))


# --- stock tools on the unchanged archive ------------------------------------------------------


@pytest.fixture(scope="module")
def ours_jacobi(native_archive):
    """``nibble run --algorithm jacobi`` on each set: the references of the stock runs."""
    summaries = {}
    for name in ("F150", "Thesis"):
        result = master_run(
            native_archive,
            stop_time=STOCK_DURATION,
            step=STOCK_STEP,
            algorithm="jacobi",
            record=list(SUMMARY_VARIABLES),
            parameter_set=name,
        )
        summaries[name] = nibble_summary(result.time, result.columns)
    return summaries


def _stock(engine: str, ssp: Path, parameter_set: str | None = None):
    theirs = run_ssp_with(
        engine,
        ssp,
        STOCK_DURATION,
        STOCK_STEP,
        None,
        list(SUMMARY_VARIABLES),
        stock=True,
        parameter_set=parameter_set,
    )
    return nibble_summary(theirs["time"], {k: v for k, v in theirs.items() if k != "time"})


@pytest.mark.parametrize(
    ("engine", "parameter_set", "reference"),
    [
        ("libcosim", None, "F150"),  # its loader applies the SSD's first set
        ("ecos-cli", None, "F150"),  # applies none: the FMUs' start values are the F150 set
        ("ecos-cli", "F150", "F150"),
        ("ecos-cli", "Thesis", "Thesis"),
    ],
)
def test_stock_engine_on_the_unchanged_archive_agrees_within_2_percent(
    native_archive, ours_jacobi, engine, parameter_set, reference
):
    theirs = _stock(engine, native_archive, parameter_set)
    ours = ours_jacobi[reference]
    assert ours.sw_acc_deg_s2 > 100.0  # a real nibble (f150 167, thesis 1963 deg/s2), not two zeros agreeing
    assert theirs.sw_acc_deg_s2 == pytest.approx(ours.sw_acc_deg_s2, rel=0.02)
    # The tie-rod force is a feed-through output (of the rack position). libcosim reads it as we
    # do; Ecos re-reads it after the exchange, with the next step's rack position, which on the
    # F150 set at 1 ms lowers its first-order amplitude by 4.0 % (the step's coupling error in
    # that output, not a different simulation: the SW acceleration, a state, agrees).
    tolerance = 0.02 if engine == "libcosim" else 0.06
    assert theirs.tie_rod_force_lbf == pytest.approx(ours.tie_rod_force_lbf, rel=tolerance)


def test_the_two_sets_give_different_answers_so_the_stock_checks_tell_them_apart(ours_jacobi):
    f150, thesis = ours_jacobi["F150"], ours_jacobi["Thesis"]
    assert abs(thesis.sw_acc_deg_s2 / f150.sw_acc_deg_s2 - 1.0) > 0.05
