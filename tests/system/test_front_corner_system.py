"""The F-150 front corner end to end: SSP, master, CLI, against the monolithic reference."""

import json
import math
import shutil
import xml.etree.ElementTree as ET

import numpy as np
import pytest
from scipy.constants import mph

from fmus.registry import equations
from master.errors import SimulationError, SystemStructureError
from master.monolithic import monolithic_from_system
from master.observers import read_csv
from master.simulation import run
from master.ssp import load_system
from master.ssp_writer import validate_ssd_schema, validate_ssv_schema
from nibble import parameter_sets
from nibble.defaults import REPO, SSP_DIR
from nibble.system import write_front_corner

IMBALANCE = parameter_sets.IMBALANCE_PARAMETER["f150"]  # the default set puts its imbalance on the rim

SSD_NS = "http://ssp-standard.org/SSP1/SystemStructureDescription"


@pytest.fixture(scope="module")
def front_corner(fmu_path, tmp_path_factory):
    """A directory SSP: the checked-in SSD and SSV beside freshly built FMUs."""
    root = tmp_path_factory.mktemp("front_corner")
    shutil.copy(SSP_DIR / "SystemStructure.ssd", root)
    shutil.copytree(SSP_DIR / "resources", root / "resources")
    for model in ("Tire", "Suspension", "Steering"):
        shutil.copy(fmu_path(model), root / "resources" / f"{model}.fmu")
    return root


def _system_files(root):
    return sorted(p.relative_to(root) for p in root.rglob("*") if p.suffix in (".ssd", ".ssv"))


def test_checked_in_system_is_what_the_units_declare(tmp_path):
    written = write_front_corner(tmp_path)
    assert (
        _system_files(tmp_path) == _system_files(SSP_DIR) == sorted(p.relative_to(tmp_path) for p in written)
    )
    for name in _system_files(tmp_path):
        assert (tmp_path / name).read_text() == (SSP_DIR / name).read_text(), (
            "regenerate ssp/ with `nibble ssp`"
        )


def test_system_files_are_valid_ssp_1_0():
    validate_ssd_schema(SSP_DIR / "SystemStructure.ssd")
    parameter_sets = sorted((SSP_DIR / "resources").rglob("*.ssv"))
    assert parameter_sets  # the loop below checks something
    for ssv in parameter_sets:
        validate_ssv_schema(ssv)


def test_both_parameter_sets_are_bound_to_every_component_f150_first():
    system = load_system(SSP_DIR / "SystemStructure.ssd")
    assert [name.lower() for name in system.parameter_sets] == ["f150", "thesis"]
    assert system.parameter_set.lower() == "f150"
    for name in system.parameter_sets:
        chosen = system.with_parameter_set(name)
        expected = parameter_sets.values(name)
        applied = {k: v.value for k, v in chosen.parameters.items()}
        assert {k: applied[k] for k in expected} == pytest.approx(expected)


def test_zero_imbalance_keeps_the_steering_wheel_at_rest(front_corner):
    result = run(
        front_corner,
        stop_time=1.0,
        step=1e-3,
        parameters={IMBALANCE: 0.0},
        record=["steering.sw_acc", "suspension.F_tierod"],
    )
    assert np.max(np.abs(np.degrees(result["steering.sw_acc"]))) < 1.0
    assert np.max(np.abs(result["suspension.F_tierod"])) < 0.5


def test_a_too_large_step_stops_with_advice_and_keeps_the_partial_csv(front_corner, tmp_path):
    out = tmp_path / "run.csv"
    with pytest.raises(SimulationError, match="try a smaller step") as error:
        run(front_corner, stop_time=2.0, step=0.04, parameters={IMBALANCE: 0.028}, out_csv=out)
    partial = error.value.partial_result
    assert partial.status in ("diverged", "failed") and 0 < partial.steps < 50
    assert out.read_text().startswith(f"# status: {partial.status}")
    content = read_csv(out)
    assert len(content.time) == partial.steps + 1


def test_a_connector_naming_no_fmu_variable_fails_before_simulating(front_corner, tmp_path):
    broken = tmp_path / "broken"
    shutil.copytree(front_corner, broken)
    ssd = broken / "SystemStructure.ssd"
    tree = ET.parse(ssd)
    connector = next(
        c
        for c in tree.iter(f"{{{SSD_NS}}}Connector")
        if c.get("name") == "F_rack" and c.get("kind") == "input"
    )
    connector.set("name", "F_rack_typo")
    for c in tree.iter(f"{{{SSD_NS}}}Connection"):
        if c.get("endConnector") == "F_rack":
            c.set("endConnector", "F_rack_typo")
    tree.write(ssd, xml_declaration=True, encoding="UTF-8")
    out = tmp_path / "never.csv"
    with pytest.raises(SystemStructureError, match="F_rack_typo"):
        run(broken, stop_time=0.01, step=1e-3, out_csv=out)
    assert not out.exists()


@pytest.mark.slow
def test_cosimulation_converges_to_the_monolithic_reference(front_corner):
    system = load_system(front_corner)
    parameters = {IMBALANCE: 0.028}
    # rtol 1e-6: the errors (0.053 and 0.026) agree to six digits with a 1e-8 reference
    reference = monolithic_from_system(system, equations, parameters).simulate(
        0.3, 5e-4, rtol=1e-6, atol=1e-8
    )
    target = reference.columns["steering.sw_angle"]
    errors = []
    for step in (5e-4, 2.5e-4):  # the SSD's default step and half of it
        result = run(system, stop_time=0.3, step=step, parameters=parameters, record=["steering.sw_angle"])
        ours = np.interp(reference.time, result.time, result["steering.sw_angle"])
        errors.append(np.sqrt(np.mean((ours - target) ** 2) / np.mean(target**2)))
    # Inputs held over a step make the coupling first order: the error halves with the step.
    assert errors[1] < 0.05
    assert 1.6 < errors[0] / errors[1] < 2.5, errors


def test_nibble_run_cli_writes_series_and_summary(nibble_main, front_corner, tmp_path):
    out = tmp_path / "case.csv"
    done = nibble_main(
        "run", "--system", front_corner, "--duration", "0.4", "--speed-mph", "70", "--imbalance-g", "30",
        "--out", out, cwd=REPO,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert "wheel-order frequency" in done.stdout and "deg/s2" in done.stdout
    summary = json.loads(out.with_suffix(".summary.json").read_text())
    speed = 70 * mph
    assert summary["wheel_order_hz"] == pytest.approx(speed / (2 * math.pi * 0.38195), rel=1e-3)
    assert read_csv(out).time[-1] == pytest.approx(0.4)


def test_nibble_run_cli_refuses_a_negative_speed_naming_it(nibble_main, tmp_path):
    done = nibble_main("run", "--speed-mph", "-5", "--out", tmp_path / "x.csv", cwd=REPO)
    assert done.returncode == 2
    assert "--speed-mph" in done.stderr and ">= 0" in done.stderr
    assert not (tmp_path / "x.csv").exists()
