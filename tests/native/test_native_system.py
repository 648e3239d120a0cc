"""The front corner on native FMUs: our master against the pythonfmu build, and third-party engines
driving the native FMUs from C processes with no Python and no LD_PRELOAD/PYTHONHOME/PYTHONPATH."""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import numpy as np
import pytest
from native_support import NATIVE_MODELS

from master.simulation import run as master_run
from nibble import engines
from nibble.defaults import DIST, NATIVE_DIST
from nibble.engines import programs, runners

pytestmark = pytest.mark.skipif(
    not {"Tire", "Suspension", "Steering"} <= set(NATIVE_MODELS),
    reason="a front-corner unit has no native build",
)

STEP = 1e-3
#: 28 g on the tread ring instead of the rim (as tests/interop/test_engines_front_corner.py): no
#: force on the spindle at t = 0, so the engines' first step from the inputs' start values is ours.
RING_IMBALANCE = {"tire.counterbalance_mass": 0.0, "tire.imbalance_mass": 0.028}
#: The state and exchanged signals of tests/interop/test_engines_front_corner.py.
STATE_OUTPUTS = ["steering.sw_angle", "steering.y_rack", "steering.sw_acc", "suspension.z_hub"]
EXCHANGED = [("tire.Fx_hub", "suspension.Fx_hub"), ("suspension.F_rack", "steering.F_rack")]
RECORD = STATE_OUTPUTS + [name for pair in EXCHANGED for name in pair]
PYTHON_ENVIRONMENT = ("LD_PRELOAD", "PYTHONHOME", "PYTHONPATH")


@pytest.fixture(scope="module")
def front_corner(fmu_path, native_fmu, tmp_path_factory) -> dict[str, Path]:
    """The front corner as `nibble build` packs it: pythonfmu and native SSP, same SSD and SSV."""
    from nibble.system import pack_front_corner, pack_native_front_corner, write_front_corner

    for model in ("Tire", "Suspension", "Steering"):
        fmu_path(model)
        native_fmu(model)
    directory = tmp_path_factory.mktemp("front_corner")
    write_front_corner(directory)
    return {
        "pythonfmu": pack_front_corner(DIST, ssp_dir=directory, out=directory / "FrontCorner.ssp"),
        "native": pack_native_front_corner(
            NATIVE_DIST, ssp_dir=directory, out=directory / "FrontCorner-native.ssp"
        ),
    }


#: The signals of the contract between the units and the nibble metrics' inputs.
CONTRACT = [
    *(f"tire.{n}" for n in ("Fx_hub", "Fz_hub", "Fy_contact", "Mz_contact", "wheel_angle")),
    *(
        f"suspension.{n}"
        for n in ("x_hub", "z_hub", "vx_hub", "toe", "toe_rate", "vy_contact", "F_tierod", "F_rack")
    ),
    *(f"steering.{n}" for n in ("y_rack", "vy_rack", "sw_angle", "sw_rate", "sw_acc", "F_rack_amplitude")),
]


@pytest.mark.slow
@pytest.mark.parametrize(
    ("algorithm", "duration"), [("jacobi", 1.0), ("gauss-seidel", 2.0), ("iterative", 0.25)]
)
def test_the_28g_75mph_run_on_native_units_equals_the_pythonfmu_run(front_corner, algorithm, duration):
    """The default case of the SSV (28 g, 75 mph, the F150 set) at the default step, within 1e-9
    relative on every exchanged signal; Gauss-Seidel (`nibble run`'s default) over 2 s (four time
    constants of the rack-force amplitude estimator, so the assist's lag and the estimator have
    settled), and the iterative scheme, which rolls every unit back with fmi2Get/SetFMUstate."""
    runs = {
        build: master_run(path, stop_time=duration, step=5e-4, algorithm=algorithm, record=CONTRACT)
        for build, path in front_corner.items()
    }
    for key in CONTRACT:
        reference = runs["pythonfmu"][key]
        scale = np.max(np.abs(reference))
        assert scale > 0, key
        assert np.max(np.abs(runs["native"][key] - reference)) <= 1e-9 * scale, key


def test_the_thesis_set_runs_at_the_thesis_step_with_the_hub_inputs_read_at_the_step_end(front_corner):
    """250 Hz (Ch. 6) with App. C's light spindle: the unit's default (forward) hub path diverges
    (a named divergence, docs/DECISIONS.md, "The thesis set reads the tire's hub inputs at the
    end of the step"); the set reads the hub inputs at the step end, which
    keeps the run stable and its first-order amplitudes within the set's 35 % band of 0.5 ms."""
    from master.errors import DivergenceError
    from nibble.nvh import SUMMARY_VARIABLES, nibble_summary

    case = {"tire.speed": 70 * 0.44704, "tire.imbalance_mass": 0.030}

    def summary(step: float, **extra: object):
        result = master_run(
            front_corner["native"], stop_time=4.0, step=step, parameter_set="Thesis",
            parameters={**case, **extra}, record=list(SUMMARY_VARIABLES), record_connected=False,
        )  # fmt: skip
        return result.status, nibble_summary(result.time, result.columns)

    with pytest.raises(DivergenceError, match="diverged"):
        summary(4e-3, **{"tire.hub_inputs_at_step_end": False})
    _, reference = summary(5e-4)
    status, coarse = summary(4e-3)
    assert status in ("complete", "inaccurate") and coarse.stable
    for name in ("sw_acc_deg_s2", "tie_rod_force_lbf", "fx_hub_n", "fz_hub_n", "rack_m"):
        assert getattr(coarse, name) == pytest.approx(getattr(reference, name), rel=0.35), name


@pytest.fixture()
def no_python_in_hosts(monkeypatch, tmp_path):
    """Engine hosts as nibble.engines builds them (nibble/engines/hosts/), minus what pythonfmu
    FMUs need: no interpreter started in the host and the environment without LD_PRELOAD,
    PYTHONHOME, PYTHONPATH."""
    hosts = shutil.copytree(programs.HOSTS, tmp_path / "hosts")
    common = hosts / "host_common.h"
    source = common.read_text()
    assert "    start_python();\n" in source
    common.write_text(source.replace("    start_python();\n", ""))
    monkeypatch.setattr(programs, "HOSTS", hosts)
    monkeypatch.setenv("NIBBLE_CACHE_DIR", str(tmp_path / "cache"))  # not the hosts with Python
    clean = {k: v for k, v in os.environ.items() if k not in PYTHON_ENVIRONMENT}
    monkeypatch.setattr(runners, "merged_environment", lambda: dict(clean))


@pytest.fixture(scope="module")
def native_jacobi(front_corner):
    return master_run(
        front_corner["native"],
        stop_time=0.3,
        step=STEP,
        algorithm="jacobi",
        record=RECORD,
        parameters=RING_IMBALANCE,
    )


@pytest.mark.interop
@pytest.mark.parametrize("engine", ["libcosim", "ecos"])
def test_engines_run_the_native_front_corner_without_python(
    engine, front_corner, native_jacobi, no_python_in_hosts
):
    problem = engines.engine_problems().get(engine)
    if problem:
        pytest.skip(problem)
    theirs = engines.run_ssp_with(engine, front_corner["native"], 0.3, STEP, RING_IMBALANCE, RECORD)
    for key in STATE_OUTPUTS:
        scale = np.max(np.abs(native_jacobi[key]))
        np.testing.assert_allclose(theirs[key], native_jacobi[key], rtol=0, atol=1e-9 * scale, err_msg=key)
    for sender, receiver in EXCHANGED:
        reported = sender if engine == "libcosim" else receiver  # see test_engines_front_corner.py
        scale = np.max(np.abs(native_jacobi[sender]))
        np.testing.assert_allclose(theirs[reported], native_jacobi[sender], rtol=0, atol=1e-9 * scale)


@pytest.mark.interop
def test_the_stock_ecos_cli_runs_the_native_front_corner_without_python(front_corner, no_python_in_hosts):
    """The stock `ecos simulate` with the SSP's Thesis set (`--parameterSet`; it can set nothing
    else): 28 g on the tread ring, which makes no force on the spindle at t = 0."""
    problem = engines.engine_problems().get("ecos-cli")
    if problem:
        pytest.skip(problem)
    record = [*RECORD, "tire.Fz_hub"]
    native = front_corner["native"]
    cli = engines.run_ssp_with(
        "ecos-cli", native, 0.1, STEP, None, record, stock=True, parameter_set="Thesis"
    )
    ours = master_run(
        native, stop_time=0.1, step=STEP, algorithm="jacobi", parameter_set="Thesis", record=record
    )
    assert np.max(np.abs(ours["steering.sw_angle"])) > 1e-5  # it moves: two zeros do not agree by chance
    for key in STATE_OUTPUTS:  # the CLI's CSV has 6 decimals
        np.testing.assert_allclose(cli[key], ours[key], rtol=0, atol=5.01e-7, err_msg=key)
    for sender, receiver in EXCHANGED:  # Ecos reports the exchanged value at the receiver
        np.testing.assert_allclose(cli[receiver], ours[sender], rtol=0, atol=5.01e-7, err_msg=receiver)
    assert np.mean(cli["tire.Fz_hub"]) == pytest.approx(6500.0, rel=1e-3)
