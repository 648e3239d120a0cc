"""Class 1: every path derived from what an archive says stays inside its extraction folder,
checked before anything is written (member names, SSD component names, ``source`` attributes,
parameter bindings)."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from reliability_support import edited_ssp, pack, unpack


def _files(folder: Path) -> set[Path]:
    return {p for p in folder.rglob("*") if p.is_file()}


def _rename_component(text: str, old: str, new: str) -> str:
    text = text.replace(f'name="{old}"', f'name="{new}"')
    for attribute in ("startElement", "endElement"):
        text = text.replace(f'{attribute}="{old}"', f'{attribute}="{new}"')
    return text


@pytest.mark.parametrize("name", ["../escaped", "a/b", "/tmp/abs", "..\\win", "ti.re", "tab\tname"])
def test_a_component_name_with_path_characters_is_refused_before_anything_is_written(
    nibble_main, front_corner, tmp_path, name
):
    escaped = name.replace("\t", "&#9;")  # a tab must be an XML character reference to survive parsing
    ssp = edited_ssp(front_corner, tmp_path, lambda t: _rename_component(t, "tire", escaped))
    sentinel = tmp_path / "escaped" / "sentinel.txt"
    sentinel.parent.mkdir()
    sentinel.write_text("untouched")
    before = _files(tmp_path)
    done = nibble_main("run", "--system", ssp, "--duration", "0.01", "--out", tmp_path / "out" / "run.csv")
    assert done.returncode == 2, done.output
    assert "component name" in done.stderr and "is not allowed" in done.stderr
    assert repr(name) in done.stderr
    assert sentinel.read_text() == "untouched"
    assert _files(tmp_path) == before  # no FMU unpacked anywhere, no output written
    assert not list(done.tmpdir.iterdir())


@pytest.mark.parametrize(
    "source",
    [
        "../../Tire.fmu",
        "resources/../../../Tire.fmu",
        "/etc/passwd",
        "file:///etc/passwd",
        "http://x/Tire.fmu",
    ],
)
def test_a_component_source_outside_the_ssp_is_refused(nibble_main, front_corner, tmp_path, source):
    ssp = edited_ssp(
        front_corner, tmp_path, lambda t: t.replace('source="resources/Tire.fmu"', f'source="{source}"')
    )
    (tmp_path / "Tire.fmu").write_bytes(b"not an fmu")
    done = nibble_main("run", "--system", ssp, "--duration", "0.01", "--out", tmp_path / "run.csv")
    assert done.returncode == 2, done.output
    assert "component 'tire'" in done.stderr
    assert not (tmp_path / "run.csv").exists()


@pytest.mark.parametrize("source", ["../outside.ssv", "/etc/hosts", "resources/../../outside.ssv"])
def test_a_parameter_binding_outside_the_ssp_is_refused(nibble_main, front_corner, tmp_path, source):
    ssp = edited_ssp(
        front_corner, tmp_path, lambda t: re.sub(r'source="[^"]*\.ssv"', f'source="{source}"', t, count=1)
    )
    (tmp_path / "outside.ssv").write_text("<x/>")
    done = nibble_main("run", "--system", ssp, "--duration", "0.01", "--out", tmp_path / "run.csv")
    assert done.returncode == 2, done.output
    assert (
        "ParameterBinding" in done.stderr and "leaves the SSP" in done.stderr or "not allowed" in done.stderr
    )


@pytest.mark.parametrize("member", ["../../evil.txt", "/tmp/evil-abs.txt", "resources/../../evil2.txt"])
def test_an_ssp_member_that_would_leave_the_extraction_folder_is_refused(
    nibble_main, front_corner, tmp_path, member
):
    folder = unpack(front_corner, tmp_path / "members")
    ssp = pack(folder, tmp_path / "zipslip.ssp", {member: b"pwned"})
    before = _files(tmp_path)
    done = nibble_main("run", "--system", ssp, "--duration", "0.01", "--out", tmp_path / "run.csv")
    assert done.returncode == 2, done.output
    assert "refusing to extract" in done.stderr
    assert _files(tmp_path) == before
    assert not Path("/tmp/evil-abs.txt").exists()


def test_an_fmu_inside_the_ssp_with_a_hostile_member_is_refused_before_unpacking(
    nibble_main, front_corner, tmp_path
):
    folder = unpack(front_corner, tmp_path / "members")
    tire = folder / "resources" / "Tire.fmu"
    fmu_folder = unpack(tire, tmp_path / "tire-members")
    pack(fmu_folder, tire, {"../../../fmu-escape.txt": b"pwned"})
    ssp = pack(folder, tmp_path / "evil-fmu.ssp")
    done = nibble_main("run", "--system", ssp, "--duration", "0.01", "--out", tmp_path / "run.csv")
    assert done.returncode == 2, done.output
    assert "Tire.fmu" in done.stderr and "refusing to extract" in done.stderr
    assert not list(tmp_path.rglob("fmu-escape.txt"))
    assert not list(done.tmpdir.iterdir())
