"""`nibble bench --native`: it writes BENCHMARKS.md, marks missed targets with their reason, says
what is missing, refuses stale native FMUs; the trivial C floor runs in our master and the engines.
No test asserts a time: the figures are the bench's output."""

from __future__ import annotations

import shutil
import zipfile
from pathlib import Path

import pytest

from master.simulation import run as master_run
from master.ssp import load_system
from nibble.bench import master_speed, native, native_check, native_speed
from nibble.bench.native_floor import build_native_floor_system
from nibble.bench.native_markdown import native_markdown
from nibble.defaults import DEFAULT_SYSTEM, DIST


@pytest.fixture(scope="module")
def reference(front_corner_archive) -> Path:
    return front_corner_archive


def _rewrite_description(fmu: Path, target: Path, old: str, new: str) -> Path:
    """A copy of ``fmu`` whose modelDescription has ``old`` replaced by ``new``."""
    with zipfile.ZipFile(fmu) as source, zipfile.ZipFile(target, "w") as copy:
        for item in source.infolist():
            data = source.read(item.filename)
            if item.filename == "modelDescription.xml":
                assert old.encode() in data
                data = data.replace(old.encode(), new.encode())
            copy.writestr(item, data)
    return target


def _build_or_skip(model: str, native_dir: Path) -> Path:
    from fmus.packaging.native_fmu import NoCompilerError
    from fmus.registry import unit
    from nibble.dist import build_native_fmu

    try:
        return build_native_fmu(unit(model), native_dir)
    except (NoCompilerError, RuntimeError) as error:  # the native glue is not this test's subject
        pytest.skip(f"the native {model} does not build here: {str(error)[:200]}")


@pytest.mark.slow
def test_native_fmus_of_other_sources_or_another_interface_are_refused(reference, tmp_path):
    native_dir = tmp_path / "native"
    native_dir.mkdir()
    status = native_check.native_status(native_dir)
    assert not status.units and status.ssp is None
    assert "Tire.fmu is missing" in status.problems["Tire"] and "nibble build" in status.problems["Tire"]
    assert "needs current native Tire, Suspension, Steering" in status.problems["ssp"]

    shutil.copy(DIST / "Tire.fmu", native_dir / "Tire.fmu")  # same interface, not built from our C
    _rewrite_description(DIST / "Steering.fmu", native_dir / "Steering.fmu", 'name="F_rack"', 'name="F_rock"')
    status = native_check.native_status(native_dir)
    assert status.problems["Tire"].startswith("stale: built from other C sources")
    assert (
        status.problems["Steering"].startswith("stale: its variables differ")
        and "F_rack" in status.problems["Steering"]
    )
    assert not status.units

    _build_or_skip("Suspension", native_dir)
    status = native_check.native_status(native_dir)
    assert set(status.units) == {"Suspension"} and "Suspension" not in status.problems


def _canned_block(ratio_gs: float, step: float = 1e-3) -> dict:
    rows = []
    for recorded in (0, 32):
        for algorithm, own in (("jacobi", 6.0), ("gauss-seidel", 5.0 * ratio_gs)):
            rows.append(
                {"algorithm": algorithm, "recorded": recorded, "ours_total_us": own + 4.0, "ours_fmi_us": 4.0,
                 "ours_own_us": own, "calls_per_step": 9.0, "ecos_us": 5.0, "libcosim_us": 7.0}
            )  # fmt: skip
    return {"rows": rows, "problems": {}, "step_s": step, "steps": 100, "repeats": 1}


@pytest.mark.slow
def test_the_bench_writes_the_file_marks_targets_and_times_no_stale_fmu(reference, tmp_path, monkeypatch):
    native_dir = tmp_path / "dist" / "native"
    native_dir.mkdir(parents=True)
    shutil.copy(DIST / "Tire.fmu", native_dir / "Tire.fmu")  # stale
    _build_or_skip("Suspension", native_dir)  # current
    timed: list[str] = []
    monkeypatch.setattr(master_speed, "compare_masters", lambda ssp, *a, **k: _canned_block(2.4))
    monkeypatch.setattr(native_speed, "compare", lambda cases, *a: timed.extend(c.model for c in cases) or [])
    out = tmp_path / "results"
    native.run_native_benchmarks(out, native_dist=native_dir, say=lambda _text: None)
    text = (out / "BENCHMARKS.md").read_text()
    assert (out / "benchmarks-native.json").exists()
    assert timed == ["Suspension"]  # the stale Tire was not timed
    jacobi = "| 1 | jacobi: own time per step, nothing recorded | ours 6.00 us / Ecos 5.00 us = **1.20x** |"
    assert f"{jacobi} <= 2x | met |" in text
    assert "= **2.40x** | <= 2x | **missed** |" in text
    assert "**1, gauss-seidel (2.40x)**" in text and "9 FMI calls" in text  # the reason, from the figures
    tire = "Tire: pythonfmu / native time per step | - | >= 50x | **missed**: not measured"
    assert f"{tire} (stale: built from other C sources" in text
    for number in (3, 4, 5, 6):  # no current native front corner: said, not measured, marked missed
        assert any(
            line.startswith(f"| {number} |") and "not measured (FrontCorner-native.ssp: needs" in line
            for line in text.splitlines()
        )
    assert "**Not measured with native FMUs:**" in text


def test_markdown_gives_every_figure_beside_its_target_and_the_reason_when_missed():
    results = {
        "native": {"units": ["Tire", "Suspension"], "problems": {}},
        "floor": _canned_block(1.5),
        "system": _canned_block(3.0, step=5e-4),
        "units": [
            {"model": "Tire", "pythonfmu_cpu_us": 150.0, "native_cpu_us": 3.0, "cpu_speedup": 50.0,
             "pythonfmu_wall_us": 160.0, "native_wall_us": 3.1},
            {"model": "Suspension", "pythonfmu_cpu_us": 90.0, "native_cpu_us": 3.0, "cpu_speedup": 30.0,
             "pythonfmu_wall_us": 95.0, "native_wall_us": 3.1},
        ],
        "rtf": {"stepping_rtf": 0.08, "us_per_step": 40.0, "step_s": 5e-4, "duration_s": 5.0,
                "real_time_factor": 0.11},
        "sweep": {"runs": 144, "failed": 0, "inaccurate": 12, "build": "native", "workers": 2,
                  "duration_s": 3.0, "step_s": 1e-3, "algorithm": "gauss-seidel", "wall_s": 41.0,
                  "sweep_wall_s": 38.0, "compute_s": 72.0, "per_run_s": 0.5},
        "recording": {"step_s": 5e-4, "columns": 39, "ecos": {"wall_per_s": 0.040, "cpu_per_s": 0.040},
                      "rows": [{"recording": "csv", "wall_per_s": 0.070, "cpu_per_s": 0.060,
                                "wall_ratio": 1.75, "cpu_ratio": 1.5},
                               {"recording": "npy", "wall_per_s": 0.050, "cpu_per_s": 0.048,
                                "wall_ratio": 1.25, "cpu_ratio": 1.2}]},
        "sweep_grid": [36, 4], "cpus": 2, "wall_s": 90.0,
        "loadavg_before": (1.0, 1, 1), "loadavg_after": (1.2, 1, 1),
    }  # fmt: skip
    text = native_markdown(results)
    lines = text.splitlines()

    def row(number: int, start: str) -> str:
        return next(line for line in lines if line.startswith(f"| {number} | {start}"))

    assert row(1, "jacobi").endswith("| <= 2x | met |") and row(1, "gauss-seidel").endswith("| met |")
    assert "**50x** | >= 50x | met |" in row(2, "Tire") and "**30x** | >= 50x | **missed** |" in row(
        2, "Suspension"
    )
    assert "**2, Suspension (30x)**" in text and "under 1.80 us" in text
    assert (
        "19.00 us / Ecos 5.00 us = **3.80x** | <= 2x | **missed** |" in row(3, "gauss-seidel")
        and "**3, gauss-seidel (3.80x)**" in text
    )
    assert "**0.080** while stepping" in row(4, "real-time") and row(4, "real-time").endswith(
        "| <= 0.05 | **missed** |"
    )
    assert "**4 (0.080)**: a simulated second is 2000 steps of 40.0 us" in text
    assert "**41.0 s**, the whole command on its defaults: the native build" in row(5, "144-run sweep")
    assert row(5, "144").endswith("| <= 60 s | met |")
    csv, npy = row(6, "`nibble run`, 38 contract signals recorded (csv)"), row(6, "`nibble run`, 38 contract")
    assert "**1.75x** (CPU 1.50x) | <= 1.5x | **missed** |" in csv and "**6, csv (1.75x)**" in text
    assert any(line.startswith("| 6 |") and "(npy)" in line and line.endswith("| met |") for line in lines)
    assert npy == csv
    assert "Not measured" not in text


@pytest.mark.slow
@pytest.mark.interop
def test_the_trivial_c_floor_has_the_real_interface_and_runs_in_our_master_and_the_engines(
    reference, tmp_path
):
    from nibble.engines import engine_problems, timed_run_ssp_with

    floor = build_native_floor_system(DEFAULT_SYSTEM, tmp_path)
    real = load_system(DEFAULT_SYSTEM, extract_dir=tmp_path / "real")
    trivial = load_system(floor, extract_dir=tmp_path / "trivial")
    for component in real.components:
        ours, theirs = (
            native_check._variables(native_check.check_fmu_archive(s.fmu_path(s.component(component.name))))
            for s in (real, trivial)
        )
        assert ours == theirs  # names, value references, causalities, types
    result = master_run(floor, stop_time=0.02, step=1e-3, record=["steering.sw_acc", "tire.Fz_hub"])
    assert result.status == "complete" and len(result.time) == 21
    assert (result["tire.Fz_hub"] == result["tire.Fz_hub"][0]).all()  # no dynamics
    timing = master_speed.ours_per_step(
        floor, "jacobi", 1e-3, 50, record=False, hook=master_speed.FmuCallTimer()
    )
    assert timing["calls"] == 9  # Jacobi, constant hold: setReal, doStep, getReal per FMU
    assert 0 < timing["fmi_us"] < timing["total_us"]
    for engine, problem in engine_problems().items():
        if engine == "ecos-cli" or problem:
            continue
        run = timed_run_ssp_with(engine, floor, 0.05, 1e-3, record=["tire.Fz_hub"])
        assert run.stepping_s is not None and run.stepping_s > 0, engine
        assert len(run.table["tire.Fz_hub"]) == 51
