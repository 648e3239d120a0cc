"""SSP reading, validation against the FMUs, safe extraction and the SSD/SSV writer."""

from __future__ import annotations

import os
import zipfile
from pathlib import Path

import pytest
from toy_support import toy  # tests/toy_support.py, shared with conftest.py

from master.errors import SystemStructureError, UnsafeInputError
from master.safety import ArchiveLimits, check_fmu_archive, parse_xml
from master.simulation import run
from master.ssp import Component, Connection, Connector, load_system, parse_ssd
from master.ssp_check import check_system
from master.ssp_writer import base_unit, validate_ssd_schema, validate_ssv_schema, write_ssv


@pytest.fixture(scope="session")
def toy_ssp(toy_fmus, tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("toy_ssp_ssp")
    return toy.write_toy_ssp(root / "src", toy_fmus, archive=root / "toy.ssp", stop_time=2.0, step=4e-3)


# --- writer and reader ------------------------------------------------------------------------


def test_written_ssd_and_ssv_validate_against_the_ssp_1_0_schemas(toy_ssp):
    source = toy_ssp.parent / "src"
    validate_ssd_schema(source / "SystemStructure.ssd")
    validate_ssv_schema(source / "toy.ssv")
    text = (source / "SystemStructure.ssd").read_text()
    assert 'version="1.0"' in text and "<ssd:System" in text and "<ssc:Real" in text
    # The validator does reject a schema violation (a connector without its required kind).
    broken = source.parent / "broken.ssd"
    broken.write_text(text.replace('kind="input"', "", 1))
    with pytest.raises(ValueError, match="kind"):
        validate_ssd_schema(broken)


def test_ssd_round_trip_keeps_components_connectors_connections_experiment_and_parameters(toy_ssp, tmp_path):
    system = load_system(toy_ssp, extract_dir=tmp_path / "x")
    assert [c.name for c in system.components] == ["a", "b"]
    a = system.component("a")
    assert a.source == "resources/ToyMassA.fmu"
    assert a.connector("F") == Connector("F", "input", "Real", "N")
    assert system.component("b").connector("v1") == Connector("v1", "input", "Real", "m/s")
    assert system.connections == [Connection("a", "v1", "b", "v1"), Connection("b", "F", "a", "F")]
    experiment = system.default_experiment
    assert (experiment.start_time, experiment.stop_time, experiment.step_size) == (0.0, 2.0, 4e-3)
    assert system.parameters["b.kc"].value == 200.0 and system.parameters["b.kc"].type == "Real"
    assert system.fmu_path(a) == (tmp_path / "x" / "resources" / "ToyMassA.fmu").resolve()
    descriptions = check_system(system)
    assert set(descriptions) == {"a", "b"}


def test_fmpy_reads_and_validates_the_written_ssp(toy_ssp):
    from fmpy.ssp.ssd import read_ssd

    ssd = read_ssd(str(toy_ssp), validate=True)
    assert [e.name for e in ssd.system.elements] == ["a", "b"]
    assert {u.name for u in ssd.units} == {"N", "m", "m/s", "m/s2"}
    newton = next(u for u in ssd.units if u.name == "N")
    assert (int(newton.kg), int(newton.m), int(newton.s)) == (1, 1, -2)


def test_connectors_from_fmu_follow_the_model_description(toy_fmus):
    from master.ssp_writer import connectors_from_fmu

    connectors = connectors_from_fmu(toy_fmus["ToyMassA"])
    assert [(c.name, c.kind, c.type) for c in connectors] == [
        ("F", "input", "Real"),
        ("x1", "output", "Real"),
        ("v1", "output", "Real"),
        ("a1", "output", "Real"),
    ]
    parameters = connectors_from_fmu(toy_fmus["ToyMassA"], causalities=("parameter",))
    assert ("locked", "Boolean") in [(c.name, c.type) for c in parameters]


def test_ssv_values_keep_their_types(tmp_path):
    from master.ssp import read_ssv

    path = write_ssv(
        tmp_path / "p.ssv", {"tire.imbalance_mass": 0.028, "steering.friction_model": 2, "s.lock": True}
    )
    validate_ssv_schema(path)
    values = read_ssv(path)
    assert (values["tire.imbalance_mass"].value, values["tire.imbalance_mass"].type) == (0.028, "Real")
    assert (values["steering.friction_model"].value, values["steering.friction_model"].type) == (2, "Integer")
    assert (values["s.lock"].value, values["s.lock"].type) == (True, "Boolean")


def test_base_units_of_fmi_unit_strings():
    assert base_unit("N.m/rad") == ({"kg": 1, "m": 2, "s": -2, "rad": -1}, 1.0)
    assert base_unit("kg.m2") == ({"kg": 1, "m": 2}, 1.0)
    assert base_unit("m/s2") == ({"m": 1, "s": -2}, 1.0)
    assert base_unit("N.m.s/rad") == ({"kg": 1, "m": 2, "s": -1, "rad": -1}, 1.0)
    assert base_unit("1") == ({}, 1.0)
    with pytest.raises(ValueError, match="furlong"):
        base_unit("furlong/s")


# --- validation against the FMUs --------------------------------------------------------------


def _system_with(toy_fmus, tmp_path, components, connections) -> Path:
    return toy.write_toy_ssp(tmp_path / "sys", toy_fmus, components=components, connections=connections)


def test_connector_without_fmu_variable_fails_before_simulating(toy_fmus, tmp_path):
    components, connections = toy.toy_components(b_input_name="v_in")
    ssp = _system_with(toy_fmus, tmp_path, components, connections)
    out = tmp_path / "never.csv"
    with pytest.raises(SystemStructureError) as caught:
        run(ssp, stop_time=0.01, step=0.01, out_csv=out)
    message = str(caught.value)
    assert "component 'b', connector 'v_in'" in message and "ToyMassB.fmu has no variable 'v_in'" in message
    assert not out.exists()


def test_unit_mismatch_between_connected_connectors_is_refused(toy_fmus, tmp_path):
    components, connections = toy.toy_components(unit_of_force="kN")
    with pytest.raises(SystemStructureError, match=r"b\.F -> a\.F: unit mismatch, 'N' -> 'kN'"):
        check_system(load_system(_system_with(toy_fmus, tmp_path, components, connections)))


def test_type_mismatch_and_wrong_directions_are_refused(toy_fmus, tmp_path):
    components, connections = toy.toy_components()
    components[0].connectors[0] = Connector("F", "input", "Integer")
    connections = connections + [Connection("a", "x1", "b", "x2"), Connection("a", "F", "b", "v1")]
    with pytest.raises(SystemStructureError) as caught:
        check_system(load_system(_system_with(toy_fmus, tmp_path, components, connections)))
    message = str(caught.value)
    assert "b.F -> a.F: type mismatch, Real -> Integer" in message
    assert "SSD type Integer but the FMU variable is Real" in message
    assert "a.x1 -> b.x2: ends at a connector of kind 'output'" in message
    assert "a.F -> b.v1: starts at a connector of kind 'input'" in message
    assert "input b.v1 is driven twice" in message


def test_absolute_component_source_is_refused(toy_fmus, tmp_path):
    components, connections = toy.toy_components()
    components[0] = Component("a", "/etc/ToyMassA.fmu", components[0].connectors)
    system = load_system(_system_with(toy_fmus, tmp_path, components, connections))
    with pytest.raises(SystemStructureError, match="absolute source path"):
        check_system(system)


# --- untrusted archives and XML ---------------------------------------------------------------


def _zip(path: Path, members: dict[str, bytes]) -> Path:
    with zipfile.ZipFile(path, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        for name, data in members.items():
            zf.writestr(zipfile.ZipInfo(name), data, compress_type=zipfile.ZIP_DEFLATED)
    return path


@pytest.mark.parametrize(
    ("member", "reason"),
    [
        ("../evil.txt", "'..' path component"),
        ("resources/../../evil.txt", "'..' path component"),
        ("/tmp/evil.txt", "absolute path"),
        ("C:/evil.txt", "absolute path"),
    ],
)
def test_archive_with_escaping_member_is_refused_and_nothing_is_written(tmp_path, member, reason):
    archive = _zip(tmp_path / "evil.ssp", {"SystemStructure.ssd": b"<x/>", member: b"owned"})
    extract_dir = tmp_path / "inside" / "extract"
    with pytest.raises(UnsafeInputError, match=reason):
        load_system(archive, extract_dir=extract_dir)
    assert not extract_dir.exists()
    assert sorted(p.name for p in tmp_path.rglob("*")) == ["evil.ssp"]


def test_zip_bomb_ratio_and_oversize_archives_are_refused(toy_ssp, tmp_path):
    bomb = _zip(
        tmp_path / "bomb.ssp", {"SystemStructure.ssd": b"<x/>", "resources/zeros.bin": bytes(20_000_000)}
    )
    with pytest.raises(UnsafeInputError, match="zip bomb"):
        load_system(bomb, extract_dir=tmp_path / "bomb")
    assert not (tmp_path / "bomb").exists()
    with pytest.raises(UnsafeInputError, match="the archive is .* bytes; at most 100000"):
        load_system(toy_ssp, extract_dir=tmp_path / "big", limits=ArchiveLimits(max_total_bytes=100_000))
    half_zeros = os.urandom(100_000) + bytes(100_000)  # a 100 kB archive holding 200 kB
    small = _zip(tmp_path / "small.ssp", {"SystemStructure.ssd": b"<x/>", "resources/x.bin": half_zeros})
    with pytest.raises(UnsafeInputError, match="total uncompressed size"):
        load_system(small, extract_dir=tmp_path / "big", limits=ArchiveLimits(max_total_bytes=150_000))
    assert not (tmp_path / "big").exists()


DOCTYPE_SSD = b"""<?xml version="1.0"?>
<!DOCTYPE lol [<!ENTITY lol "lol"><!ENTITY lol2 "&lol;&lol;&lol;&lol;">]>
<ssd:SystemStructureDescription xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"
  version="1.0" name="x"><ssd:System name="&lol2;"/></ssd:SystemStructureDescription>"""

EXTERNAL_ENTITY_SSD = b"""<?xml version="1.0"?>
<!DOCTYPE x [<!ENTITY secret SYSTEM "file:///etc/passwd">]>
<ssd:SystemStructureDescription xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"
  version="1.0" name="&secret;"><ssd:System name="s"/></ssd:SystemStructureDescription>"""


@pytest.mark.parametrize("document", [DOCTYPE_SSD, EXTERNAL_ENTITY_SSD])
def test_xml_with_doctype_or_entity_is_refused(tmp_path, document):
    directory = tmp_path / "dir"
    directory.mkdir()
    (directory / "SystemStructure.ssd").write_bytes(document)
    with pytest.raises(UnsafeInputError, match="DOCTYPE/ENTITY"):
        load_system(directory)
    archive = _zip(tmp_path / "doctype.ssp", {"SystemStructure.ssd": document})
    with pytest.raises(UnsafeInputError, match="DOCTYPE/ENTITY"):
        load_system(archive, extract_dir=tmp_path / "x")
    with pytest.raises(UnsafeInputError, match="DOCTYPE/ENTITY"):
        parse_xml(
            document.replace(b'version="1.0"?>', b'version="1.0" encoding="UTF-16"?>')
            .decode()
            .encode("utf-16"),
            "u16",
        )


def test_fmu_with_escaping_member_or_doctype_model_description_is_refused(tmp_path):
    evil = _zip(tmp_path / "evil.fmu", {"modelDescription.xml": b"<fmiModelDescription/>", "../x.so": b"x"})
    with pytest.raises(UnsafeInputError, match="'..' path component"):
        check_fmu_archive(evil)
    doctype = _zip(tmp_path / "doctype.fmu", {"modelDescription.xml": DOCTYPE_SSD})
    with pytest.raises(UnsafeInputError, match="DOCTYPE/ENTITY"):
        check_fmu_archive(doctype)


def test_malformed_ssd_is_reported_with_its_path(tmp_path):
    directory = tmp_path / "dir"
    directory.mkdir()
    (directory / "SystemStructure.ssd").write_bytes(b"<ssd:SystemStructureDescription")
    with pytest.raises(UnsafeInputError, match="malformed XML"):
        load_system(directory)
    (directory / "SystemStructure.ssd").write_bytes(b'<SystemStructureDescription version="1.0"/>')
    with pytest.raises(SystemStructureError, match="expected ssd:SystemStructureDescription of SSP 1.0"):
        parse_ssd(directory / "SystemStructure.ssd")
