"""The build on nibble run, sweep, report, sensitivity and calibrate: the native archive
dist/FrontCorner-native.ssp by default (and with ``--build native`` or ``--native``), the pythonfmu
one dist/FrontCorner.ssp with ``--build pythonfmu`` or, said so, when the native one is not built;
a clear error when ``--build native`` finds none, and a clean refusal next to an explicit system
path."""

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


@pytest.mark.parametrize("flags", [["--native"], ["--build", "pythonfmu"]], ids=["native", "build"])
@pytest.mark.parametrize("command", SYSTEM_OPTION)
def test_native_and_an_explicit_system_exclude_each_other(command, flags, capsys):
    with pytest.raises(SystemExit) as stopped:
        build_parser().parse_args([command, *flags, SYSTEM_OPTION[command], str(DEFAULT_SYSTEM)])
    assert stopped.value.code == 2
    error = capsys.readouterr().err.splitlines()[-1]
    assert error.startswith(f"nibble {command}: error: argument ") and "not allowed with argument" in error
    assert flags[0] in error and SYSTEM_OPTION[command] in error


@pytest.mark.parametrize("command", SYSTEM_OPTION)
def test_native_without_the_native_archive_says_how_to_build_it(command, monkeypatch, tmp_path, capsys):
    missing = tmp_path / "dist" / "FrontCorner-native.ssp"
    monkeypatch.setattr(arguments, "NATIVE_SYSTEM", missing)
    out = _out(command, tmp_path)
    assert main([command, "--native", "--out", str(out)]) == 2
    error = capsys.readouterr().err
    assert error.startswith(f"nibble {command}: --build native: {missing} does not exist")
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
        return {
            **common,
            "build": "native",
            "runs": 0,
            "computed": 0,
            "cached": 0,
            "inaccurate": 0,
            "failed": 0,
            "files": [],
        }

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
@pytest.mark.parametrize(
    ("flags", "native"),
    [([], True), (["--native"], True), (["--build", "native"], True), (["--build", "pythonfmu"], False)],
    ids=["default", "--native", "--build native", "--build pythonfmu"],
)
def test_the_studies_run_the_build_asked_for_native_by_default(
    command, flags, native, native_front_corner_archive, monkeypatch, tmp_path
):
    seen = _fake_studies(monkeypatch)
    assert main([command, *flags, "--workers", "0", "--out", str(_out(command, tmp_path))]) == 0
    expected = native_front_corner_archive if native else DEFAULT_SYSTEM
    assert Path(seen[command]) == expected


@pytest.mark.parametrize("command", ["sweep", "sensitivity", "calibrate", "report"])
def test_without_the_native_archive_the_studies_run_the_pythonfmu_build_and_say_so(
    command, monkeypatch, tmp_path, capsys
):
    seen = _fake_studies(monkeypatch)
    monkeypatch.setattr(arguments, "NATIVE_SYSTEM", tmp_path / "dist" / "FrontCorner-native.ssp")
    assert main([command, "--workers", "0", "--out", str(_out(command, tmp_path))]) == 0
    assert Path(seen[command]) == DEFAULT_SYSTEM
    error = capsys.readouterr().err
    assert (
        error.startswith(f"nibble {command}: note: the native FMUs are not built")
        and "`nibble build`" in error
    )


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
    for label, flags in (("pythonfmu", ["--build", "pythonfmu"]), ("native", [])):
        out = tmp_path / f"{label}.csv"
        assert main(["run", *flags, "--duration", "0.2", "--out", str(out)]) == 0
        runs[label] = _read_csv(out)
        printed = capsys.readouterr().out
        assert f"build                   {label}\n" in printed
    assert f"system                  {native_front_corner_archive}" in printed
    assert set(runs["native"]) == set(runs["pythonfmu"])
    for name, reference in runs["pythonfmu"].items():
        scale = max(float(np.max(np.abs(reference))), 1e-12)
        assert np.max(np.abs(runs["native"][name] - reference)) <= 1e-9 * scale, name
    assert np.max(np.abs(runs["native"]["steering.sw_acc"])) > 1.0  # it is a nibble, not rest


def test_nibble_sweep_native_runs_the_native_archive(native_front_corner_archive, tmp_path):
    table = {}
    for label, flags in (("pythonfmu", ["--build", "pythonfmu"]), ("native", [])):
        out = tmp_path / label
        argv = ["sweep", *flags, "--workers", "0", "--speeds-mph", "75", "--imbalances-g", "28"]
        assert main([*argv, "--duration", "0.3", "--runup", "none", "--out", str(out)]) == 0
        text = (out / "sweep_table.csv").read_text()
        assert f"SSP {Path(DEFAULT_SYSTEM if flags else native_front_corner_archive).name} " in text
        table[label] = _read_csv(out / "sweep_table.csv")
    for name, reference in table["pythonfmu"].items():
        np.testing.assert_allclose(table["native"][name], reference, rtol=1e-8, err_msg=name)


@pytest.mark.slow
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
