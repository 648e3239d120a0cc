"""The front-corner SSP (tire, suspension, steering FMUs) in libcosim and Ecos, against our master.

The SSP is packed here from the FMUs the `fmu_path` fixture builds and the SSD/SSV that
`nibble.system` generates, exactly as ``nibble build`` packs ``dist/FrontCorner.ssp``. Both
engines couple with fixed-step Jacobi, so they must agree with our master's Jacobi run to
rounding (see EXCHANGED for what that means for Ecos). The .ssv's 28 g imbalance is the only
excitation (with the FMU start value 0 kg the corner stays at rest), so agreement also shows
that the bound parameter set reached the FMUs.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from master.simulation import run as master_run
from nibble.engines import EngineError, run_ssp_with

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
    return master_run(front_corner_ssp, stop_time=STOP, step=STEP, algorithm="jacobi", record=RECORD)


def _assert_close(theirs: np.ndarray, ours: np.ndarray, what: str) -> None:
    scale = np.max(np.abs(ours))
    assert scale > 0, f"{what} never moves: the imbalance of the .ssv did not reach the tire"
    np.testing.assert_allclose(theirs, ours, rtol=0, atol=1e-9 * scale, err_msg=what)


@pytest.mark.parametrize("engine", ["libcosim", "ecos"])
def test_engine_matches_our_jacobi_master_on_the_front_corner(engine, front_corner_ssp, jacobi_master):
    theirs = run_ssp_with(engine, front_corner_ssp, STOP, STEP, None, RECORD)
    np.testing.assert_allclose(theirs["time"], jacobi_master.time, rtol=0, atol=1e-12)
    for key in STATE_OUTPUTS:
        _assert_close(theirs[key], jacobi_master[key], f"{engine} {key}")
    for sender, receiver in EXCHANGED:
        reported = sender if engine == "libcosim" else receiver
        _assert_close(theirs[reported], jacobi_master[sender], f"{engine} {reported} vs our {sender}")


def test_ecos_reports_feedthrough_outputs_after_the_exchange(front_corner_ssp, jacobi_master):
    # What differs is only when Ecos reads: its output re-evaluated with the new inputs is not the
    # exchanged value (by a few per cent of the force at h = 1 ms), its receiver input is.
    theirs = run_ssp_with("ecos", front_corner_ssp, STOP, STEP, None, ["suspension.F_rack"])
    ours = jacobi_master["suspension.F_rack"]
    assert np.max(np.abs(theirs["suspension.F_rack"] - ours)) > 1e-3 * np.max(np.abs(ours))


def test_without_the_imbalance_the_corner_stays_at_rest_also_in_the_stock_ecos_cli(
    front_corner_ssp, jacobi_master
):
    record = [*RECORD, "tire.Fz_hub"]
    at_rest = {"tire.imbalance_mass": 0.0}  # = the FMU start value, so the CLI can run it
    libcosim = run_ssp_with("libcosim", front_corner_ssp, 0.1, STEP, at_rest, record)
    for key in RECORD:
        assert np.max(np.abs(libcosim[key])) < 1e-9 * np.max(np.abs(jacobi_master[key])), key
    assert np.ptp(libcosim["tire.Fz_hub"]) < 1e-9 * np.mean(libcosim["tire.Fz_hub"])  # static load only
    cli = run_ssp_with("ecos-cli", front_corner_ssp, 0.1, STEP, at_rest, record)
    for key in record:  # the CLI's CSV has 6 decimals
        np.testing.assert_allclose(cli[key], libcosim[key], rtol=0, atol=5.01e-7, err_msg=key)


def test_stock_ecos_cli_cannot_apply_the_front_corner_parameter_set(front_corner_ssp):
    with pytest.raises(EngineError, match=r"tire\.imbalance_mass = 0\.028 \(FMU start 0"):
        run_ssp_with("ecos-cli", front_corner_ssp, STOP, STEP, None, RECORD)
