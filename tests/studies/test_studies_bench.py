"""Benchmark machinery: the trivial-FMU floor system and the FMU-call timer."""

from __future__ import annotations

import pytest
from fmpy import read_model_description
from fmpy.fmi2 import FMU2Slave

from master.simulation import run as master_run
from master.ssp import load_system
from nibble import bench
from nibble.defaults import DEFAULT_SYSTEM, DIST


@pytest.fixture(scope="module")
def floor(tmp_path_factory):
    if not DEFAULT_SYSTEM.exists():
        pytest.skip("dist/FrontCorner.ssp missing: run `nibble build`")
    # A pythonfmu FMU run in this process first: the build must not pick up the FMU's copy of
    # pythonfmu (no binaries inside), as `nibble bench` times the unit FMUs before building.
    from nibble.fmu_run import simulate_fmu

    simulate_fmu(DIST / "Steering.fmu", 0.01, 1e-3)
    return bench.build_floor_system(DEFAULT_SYSTEM, tmp_path_factory.mktemp("floor"))


def _interface(fmu):
    return {
        (v.name, v.causality, v.type)
        for v in read_model_description(str(fmu)).modelVariables
        if v.causality in ("parameter", "input", "output")
    }


def test_floor_fmus_have_the_real_interface_and_no_dynamics(floor, tmp_path):
    real = load_system(DEFAULT_SYSTEM, extract_dir=tmp_path / "real")
    trivial = load_system(floor)
    for component in real.components:
        assert _interface(trivial.fmu_path(trivial.component(component.name))) == _interface(
            real.fmu_path(component)
        )
    # Same SSD and SSV, so the master runs it unchanged; the outputs hold their start values.
    result = master_run(floor, stop_time=0.02, step=1e-3, record=["steering.sw_acc"])
    assert result.status == "complete" and len(result.time) == 21
    assert (result["steering.sw_acc"] == result["steering.sw_acc"][0]).all()


def test_fmu_call_timer_counts_every_fmi_call_through_the_master_hook(floor):
    original = FMU2Slave.doStep
    steps = 50
    timer = bench.FmuCallTimer()
    master_run(floor, stop_time=steps * 1e-3, step=1e-3, call_hook=timer)
    assert FMU2Slave.doStep is original  # FMPy itself is left alone
    assert timer.counts["fmi2DoStep"] == 3 * steps  # Gauss-Seidel: each FMU once per step
    assert timer.counts["fmi2GetReal"] >= 3 * steps and timer.seconds > 0
    overhead = bench.master_overhead(floor, 0.05, 1e-3)
    assert 0.0 < overhead["outside_fraction_corrected"] < 1.0
    assert overhead["calls_per_step"] == pytest.approx(timer.calls / steps, rel=0.2)


def test_benchmarks_markdown_reports_ratios_and_targets():
    result = {
        "wall_s": 10.0,
        "cpus": 2,
        "loadavg_before": (1.0, 1.0, 1.0),
        "loadavg_after": (2.0, 1.0, 1.0),
        "step_s": 1e-3,
        "duration_s": 5.0,
        "full": {"wall_s": 10.0, "setup_s": 0.5, "real_time_factor": 2.0, "us_per_step": 1900.0},
        "floor": {"wall_s": 1.0, "setup_s": 0.3, "real_time_factor": 0.2, "us_per_step": 100.0},
        "overhead": {
            "outside_fraction": 0.06,
            "outside_fraction_corrected": 0.05,
            "wrapper_us_per_call": 0.3,
            "calls_per_step": 12.0,
        },
        "floor_overhead": {"outside_fraction_corrected": 0.6},
        "profile": {
            "groups": {"unit equations (fmus/<unit>/)": 0.5, "unit integrator + adapter (fmus/common/)": 0.2},
            "top": [],
        },
        "floor_profile": {"groups": {}},
        "sweep": [
            {"workers": 1, "sweep_s": 100.0, "total_s": 103.0, "compute_s": 96.0},
            {"workers": 2, "sweep_s": 60.0, "total_s": 63.0, "compute_s": 112.0},
        ],
        "sweep_runs": 32,
        "sweep_duration_s": 1.0,
    }
    text = bench.benchmarks_markdown(result, [("Tire", 500.0)])
    assert "**19.0x** | <= 4x | no" in text
    assert "**5.0 %**" in text and "| <= 10 % | yes |" in text
    assert "**1.67x**" in text and "| >= 1.8 | no |" in text
    assert "| Tire | 500.0 |" in text
    assert "2 x 3.00 / 3.50 = 1.71" in text  # per-run slowdown from contention bounds the speed-up


@pytest.mark.parametrize(
    ("flag", "module", "function"),
    [
        ("--convergence", "nibble.bench.convergence", "run_convergence_benchmark"),
        ("--startup", "nibble.bench.commands", "run_startup_benchmark"),
        ("--memory", "nibble.bench.memory", "run_memory_benchmark"),
        ("--native", "nibble.bench.native", "run_native_benchmarks"),
    ],
)
def test_each_bench_flag_runs_its_benchmark_into_out(flag, module, function, tmp_path, monkeypatch):
    import importlib

    from nibble import cli

    called = []
    monkeypatch.setattr(importlib.import_module(module), function, lambda out: called.append(out))
    assert cli.main(["bench", flag, "--out", str(tmp_path)]) == 0
    assert called == [tmp_path]


def test_a_timed_sweep_counts_inaccurate_runs_and_refuses_failed_or_cached_ones():
    """`nibble bench` failed on an assert when the assist made some 1 ms runs inaccurate: such a
    run took all its steps and times as any other; a failed or cached one is named."""
    from nibble.bench.system import check_timed_runs

    done = [
        {"speed_mph": 60.0, "status": "complete", "cached": False},
        {"speed_mph": 70.0, "status": "inaccurate", "cached": False},
    ]
    check_timed_runs(done)
    with pytest.raises(RuntimeError, match=r"2 run\(s\).*75 mph: failed, 80 mph: cached"):
        check_timed_runs(
            [
                *done,
                {"speed_mph": 75.0, "status": "failed", "cached": False},
                {"speed_mph": 80.0, "status": "complete", "cached": True},
            ]
        )
