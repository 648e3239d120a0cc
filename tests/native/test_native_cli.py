"""``--native`` on nibble run, sweep, report, sensitivity and calibrate: the native archive
dist/FrontCorner-native.ssp instead of dist/FrontCorner.ssp, a clear error without it, and a clean
refusal next to an explicit system path."""

from __future__ import annotations

import csv
import types
import zipfile
from pathlib import Path

import numpy as np
import pytest

from master.safety import check_fmu_archive
from nibble import arguments
from nibble.cli import build_parser, main
from nibble.defaults import DEFAULT_SYSTEM

#: Each command with --native and the option that names a system explicitly.
SYSTEM_OPTION = {
    "run": "--system",
    "sweep": "--ssp",
    "report": "--ssp",
    "sensitivity": "--ssp",
    "calibrate": "--ssp",
}
OUTPUT = {"run": "run.csv"}  # the others write a folder


def _out(command: str, tmp_path: Path) -> Path:
    return tmp_path / OUTPUT.get(command, command)


@pytest.mark.parametrize("command", SYSTEM_OPTION)
def test_native_and_an_explicit_system_exclude_each_other(command, capsys):
    with pytest.raises(SystemExit) as stopped:
        build_parser().parse_args([command, "--native", SYSTEM_OPTION[command], str(DEFAULT_SYSTEM)])
    assert stopped.value.code == 2
    error = capsys.readouterr().err.splitlines()[-1]
    assert error.startswith(f"nibble {command}: error: argument ") and "not allowed with argument" in error
    assert "--native" in error and SYSTEM_OPTION[command] in error


@pytest.mark.parametrize("command", SYSTEM_OPTION)
def test_native_without_the_native_archive_says_how_to_build_it(command, monkeypatch, tmp_path, capsys):
    missing = tmp_path / "dist" / "FrontCorner-native.ssp"
    monkeypatch.setattr(arguments, "NATIVE_SYSTEM", missing)
    out = _out(command, tmp_path)
    assert main([command, "--native", "--out", str(out)]) == 2
    error = capsys.readouterr().err
    assert error.startswith(f"nibble {command}: --native: {missing} does not exist")
    assert "`nibble build`" in error and "C compiler" in error
    assert not out.exists()  # refused before anything ran or was written


def _fake_studies(monkeypatch) -> dict[str, Path]:
    """The study functions of sweep, sensitivity, calibrate and report replaced by recorders of
    the system they were given (the runs themselves are tested in tests/studies/)."""
    import nibble.report
    import nibble.studies.calibrate
    import nibble.studies.sensitivity
    import nibble.sweep

    seen: dict[str, Path] = {}
    common = {"parameter_set": "F150", "imbalance_parameter": "tire.counterbalance_mass", "wall_s": 0.0}

    def sweep(out, *args, ssp, **kwargs):
        seen["sweep"] = ssp
        return {**common, "runs": 0, "computed": 0, "cached": 0, "inaccurate": 0, "failed": 0, "files": []}

    def sensitivity(out, *, ssp, **kwargs):
        seen["sensitivity"] = ssp
        return {**common, "computed": 0}

    def calibration(out, measured, *, ssp, **kwargs):
        seen["calibrate"] = ssp
        fit = {"parameters": [], "kinds": [], "before": [], "after": []}
        return types.SimpleNamespace(**common, **fit, residual_rms_before=0.0, residual_rms_after=0.0)

    def report(out, *, ssp, **kwargs):
        seen["report"] = ssp
        return out / "REPORT.md"

    monkeypatch.setattr(nibble.sweep, "run_sweep", sweep)
    monkeypatch.setattr(nibble.studies.sensitivity, "run_sensitivity", sensitivity)
    monkeypatch.setattr(nibble.studies.calibrate, "run_calibration", calibration)
    monkeypatch.setattr(nibble.report, "build_report", report)
    return seen


@pytest.mark.parametrize("command", ["sweep", "sensitivity", "calibrate", "report"])
@pytest.mark.parametrize("native", [False, True], ids=["default", "native"])
def test_native_selects_the_native_archive_for_the_studies(
    command, native, native_front_corner_archive, monkeypatch, tmp_path
):
    seen = _fake_studies(monkeypatch)
    flags = ["--native"] if native else []
    assert main([command, *flags, "--workers", "0", "--out", str(_out(command, tmp_path))]) == 0
    expected = native_front_corner_archive if native else DEFAULT_SYSTEM
    assert Path(seen[command]) == expected


def test_the_native_archive_is_the_ssp_of_the_pythonfmu_build_with_the_native_fmus(
    native_front_corner_archive, front_corner_archive, tmp_path
):
    with (
        zipfile.ZipFile(front_corner_archive) as ours,
        zipfile.ZipFile(native_front_corner_archive) as native,
    ):
        assert sorted(ours.namelist()) == sorted(native.namelist())
        shared = [n for n in ours.namelist() if n.endswith((".ssd", ".ssv"))]
        assert "SystemStructure.ssd" in shared and "resources/F150.ssv" in shared
        assert "resources/Thesis/steering.ssv" in shared
        for name in shared:
            assert ours.read(name) == native.read(name), name
        fmus = [n for n in ours.namelist() if n.endswith(".fmu")]
        assert len(fmus) == 3
        for name in fmus:
            packed = tmp_path / Path(name).name
            packed.write_bytes(native.read(name))
            cs = check_fmu_archive(packed).find("CoSimulation")
            assert cs.get("needsExecutionTool") == "false" and cs.find("SourceFiles") is not None, name


def _read_csv(path: Path) -> dict[str, np.ndarray]:
    with path.open() as f:
        rows = [r for r in csv.reader(f) if r and not r[0].startswith("#")]
    header, data = rows[0], np.array(rows[1:], dtype=float)
    return {name: data[:, j] for j, name in enumerate(header)}


def test_nibble_run_native_reproduces_the_pythonfmu_run(native_front_corner_archive, tmp_path, capsys):
    """The default case (28 g, 75 mph, the SSD's 0.5 ms step) for 0.2 s through the command."""
    runs = {}
    for label, flags in (("pythonfmu", []), ("native", ["--native"])):
        out = tmp_path / f"{label}.csv"
        assert main(["run", *flags, "--duration", "0.2", "--out", str(out)]) == 0
        runs[label] = _read_csv(out)
    printed = capsys.readouterr().out
    assert f"system                  {native_front_corner_archive}" in printed
    assert f"system                  {DEFAULT_SYSTEM}" in printed
    assert set(runs["native"]) == set(runs["pythonfmu"])
    for name, reference in runs["pythonfmu"].items():
        scale = max(float(np.max(np.abs(reference))), 1e-12)
        assert np.max(np.abs(runs["native"][name] - reference)) <= 1e-9 * scale, name
    assert np.max(np.abs(runs["native"]["steering.sw_acc"])) > 1.0  # it is a nibble, not rest


def test_nibble_sweep_native_runs_the_native_archive(native_front_corner_archive, tmp_path):
    table = {}
    for label, flags in (("pythonfmu", []), ("native", ["--native"])):
        out = tmp_path / label
        argv = ["sweep", *flags, "--workers", "0", "--speeds-mph", "75", "--imbalances-g", "28"]
        assert main([*argv, "--duration", "0.3", "--runup", "none", "--out", str(out)]) == 0
        text = (out / "sweep_table.csv").read_text()
        assert f"SSP {Path(native_front_corner_archive if flags else DEFAULT_SYSTEM).name} " in text
        table[label] = _read_csv(out / "sweep_table.csv")
    for name, reference in table["pythonfmu"].items():
        np.testing.assert_allclose(table["native"][name], reference, rtol=1e-8, err_msg=name)


def test_nibble_build_without_a_c_compiler_says_so_and_builds_the_pythonfmu_fmus(
    monkeypatch, tmp_path, capsys
):
    from fmus.packaging import native_fmu

    monkeypatch.setattr(native_fmu, "compiler", lambda: None)
    dist = tmp_path / "dist"
    (dist / "native").mkdir(parents=True)
    (dist / "native" / "Tire.fmu").write_bytes(b"an old build")  # not packed into a native SSP
    assert main(["build", "--dist", str(dist)]) == 0
    printed = capsys.readouterr().out
    assert "no C compiler found: skipping the native FMUs" in printed
    assert {p.name for p in dist.iterdir() if p.is_file()} == {
        "Tire.fmu",
        "Suspension.fmu",
        "Steering.fmu",
        "PlaybackTire.fmu",
        "FrontCorner.ssp",
        "BUILD-STAMP",
    }
    assert check_fmu_archive(dist / "Steering.fmu").find("CoSimulation").get("needsExecutionTool") == "true"
