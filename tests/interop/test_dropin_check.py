"""``nibble check <fmu> --role ROLE`` on our FMUs (pass) and on deliberately broken copies (fail).

The broken FMUs are copies of the built ``Steering.fmu`` whose modelDescription.xml is rewritten
the way a third-party export typically goes wrong: a contract output missing, a unit changed, an
input turned into a local, no Co-Simulation interface, FMI 1.0. The report must name each
problem: the variable and what differs from the contract.
"""

from __future__ import annotations

import subprocess
import sys
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import pytest

from fmus.common.roles import ROLES
from fmus.registry import reference_unit
from nibble.cli import main

REPO = Path(__file__).resolve().parents[2]
NIBBLE = Path(sys.executable).parent / "nibble"


def _variable(root: ET.Element, name: str) -> ET.Element:
    return next(v for v in root.find("ModelVariables") if v.get("name") == name)


def _rewrite(source: Path, target: Path, edit) -> Path:
    """Copy the FMU ``source`` to ``target`` with ``edit(root)`` applied to its modelDescription."""
    with zipfile.ZipFile(source) as archive:
        root = ET.fromstring(archive.read("modelDescription.xml"))
        edit(root)
        xml = ET.tostring(root, encoding="utf-8", xml_declaration=True)
        with zipfile.ZipFile(target, "w", zipfile.ZIP_DEFLATED) as out:
            for item in archive.infolist():
                data = xml if item.filename == "modelDescription.xml" else archive.read(item.filename)
                out.writestr(item, data)
    return target


def _break_variables(root: ET.Element) -> None:
    """sw_acc removed, y_rack in mm, F_rack a local, no CoSimulation element."""
    variables = root.find("ModelVariables")
    variables.remove(_variable(root, "sw_acc"))
    _variable(root, "y_rack").find("Real").set("unit", "mm")
    _variable(root, "F_rack").set("causality", "local")
    root.remove(root.find("CoSimulation"))
    _rebuild_model_structure(root)


def _rebuild_model_structure(root: ET.Element) -> None:
    """Keep the ModelStructure consistent with the variables that are left (1-based indices)."""
    variables = root.find("ModelVariables")
    structure = root.find("ModelStructure")
    for child in list(structure):
        structure.remove(child)
    outputs = ET.SubElement(structure, "Outputs")
    initial = ET.SubElement(structure, "InitialUnknowns")
    for index, variable in enumerate(variables, start=1):
        if variable.get("causality") == "output":
            ET.SubElement(outputs, "Unknown", index=str(index))
            ET.SubElement(initial, "Unknown", index=str(index))


def _check(capsys, fmu: Path, role: str) -> tuple[int, str]:
    code = main(["check", str(fmu), "--role", role])
    return code, capsys.readouterr().out


@pytest.mark.parametrize(
    ("model", "role"),
    [*((reference_unit(r).model_identifier, r) for r in sorted(ROLES)), ("PlaybackTire", "tire")],
)
def test_each_of_our_fmus_passes_its_role(capsys, fmu_path, model, role):
    code, out = _check(capsys, fmu_path(model), role)
    assert code == 0, out
    assert f"role {role}: PASS" in out.splitlines()[0]
    assert "FAIL" not in out


def test_broken_steering_fmu_fails_and_each_problem_is_named(capsys, fmu_path, tmp_path):
    broken = _rewrite(fmu_path("Steering"), tmp_path / "BrokenSteering.fmu", _break_variables)
    code, out = _check(capsys, broken, "steering")
    assert code == 1
    failures = sorted(
        line.strip()[len("FAIL ") :] for line in out.splitlines() if line.strip().startswith("FAIL")
    )
    assert failures == sorted(
        [
            "does not support Co-Simulation",
            "sw_acc: missing (output Real [rad/s2])",
            "y_rack: unit is mm, contract says m",
            "F_rack: causality is local, contract says input",
        ]
    ), out
    assert "role steering: FAIL" in out.splitlines()[0]
    # What is right is still reported as right (the checker compares each variable on its own).
    assert "ok   vy_rack (output, Real, m/s)" in out and "ok   FMI version 2.0" in out


def test_wrong_role_names_the_missing_variables(capsys, fmu_path):
    code, out = _check(capsys, fmu_path("PlaybackTire"), "steering")
    assert code == 1
    assert "F_rack: missing (input Real [N])" in out and "Isw: missing (parameter Real [kg.m2])" in out


def test_fmi_1_0_model_description_is_reported_as_the_wrong_fmi_version(capsys, fmu_path, tmp_path):
    fmi1 = _rewrite(fmu_path("Steering"), tmp_path / "Fmi1.fmu", lambda root: root.set("fmiVersion", "1.0"))
    code, out = _check(capsys, fmi1, "steering")
    assert code == 1
    assert "FMI version is 1.0, need 2.0" in out


def test_fmi_1_0_model_description_fails_the_check(capsys, fmu_path, tmp_path):
    """Whatever the message, an FMI 1.0 description must not pass."""
    fmi1 = _rewrite(fmu_path("Steering"), tmp_path / "Fmi1.fmu", lambda root: root.set("fmiVersion", "1.0"))
    code, out = _check(capsys, fmi1, "steering")
    assert code == 1 and "PASS" not in out


@pytest.mark.subprocess
def test_cli_exit_codes_through_the_installed_command(fmu_path, tmp_path):
    good = subprocess.run(
        [str(NIBBLE), "check", str(fmu_path("Steering")), "--role", "steering"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert good.returncode == 0, good.stdout + good.stderr
    broken = _rewrite(fmu_path("Steering"), tmp_path / "BrokenSteering.fmu", _break_variables)
    bad = subprocess.run(
        [str(NIBBLE), "check", str(broken), "--role", "steering"], capture_output=True, text=True, timeout=120
    )
    assert bad.returncode == 1
    assert "FAIL sw_acc: missing (output Real [rad/s2])" in bad.stdout


def _remove_optional_contact_signals(root: ET.Element) -> None:
    """A tire written before the optional signals: no Mz_contact output, no vy_contact input
    (ModelStructure rebuilt)."""
    variables = root.find("ModelVariables")
    for name in ("Mz_contact", "vy_contact"):
        variables.remove(_variable(root, name))
    _rebuild_model_structure(root)


def test_tire_without_the_optional_contact_signals_passes_with_a_note(capsys, fmu_path, tmp_path):
    """docs/CONTRACT.md: Mz_contact (and vy_contact) are optional; a tire without them still connects."""
    old = _rewrite(fmu_path("Tire"), tmp_path / "OlderTire.fmu", _remove_optional_contact_signals)
    code, out = _check(capsys, old, "tire")
    assert code == 0, out
    assert "FAIL" not in out
    assert "note Mz_contact: missing (optional output Real [N.m]" in out
    assert "note vy_contact: missing (optional input Real [m/s]" in out
