"""``make fuzz``'s harness (fuzz/run.py) stays in step with the build: it imports, it declares each
unit's outputs and states with their declared ranges, and one target compiles and links with
clang's libFuzzer and sanitizers (the fuzzing itself runs from ``make fuzz``, not here)."""

from __future__ import annotations

import importlib.util
import re
import shutil
import subprocess

import pytest

from fmus.packaging import native_fmu
from nibble.defaults import REPO


@pytest.fixture(scope="module")
def harness():
    spec = importlib.util.spec_from_file_location("fuzz_run", REPO / "fuzz" / "run.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.parametrize("unit", native_fmu.native_units(), ids=lambda u: u.model_identifier)
def test_the_harness_bounds_every_output_and_state_by_its_declared_range(harness, unit):
    """The harness aborts on a value returned with fmi2OK outside these bounds: each output and
    state of the unit's declarations is among them, with its declared range."""
    header = harness.unit_header(unit, "guid-of-the-test")
    assert '#define FUZZ_GUID "guid-of-the-test"' in header
    rows = {name: (low, high) for low, high, name in re.findall(r'\{\d+, (\S+), (\S+), "(\w+)"\},', header)}
    for signal in (*unit.model.STATES, *unit.model.OUTPUTS):
        low = "-INFINITY" if signal.minimum is None else repr(float(signal.minimum))
        high = "INFINITY" if signal.maximum is None else repr(float(signal.maximum))
        assert rows.get(signal.name) == (low, high), signal.name


@pytest.mark.slow
def test_each_input_that_once_crashed_a_target_runs_clean(harness):
    """fuzz/regressions/<unit>/<target>-*: the inputs of past findings, replayed by the target they
    crashed (compiled with libFuzzer and the sanitizers). calls-amplitude-start-1e300: Steering
    accepted F_rack_amplitude_start = 1e300 after fmi2Reset and then returned F_rack_variance = inf
    with fmi2OK in the Error state."""
    if shutil.which("clang") is None:
        pytest.skip("clang is not installed (`make system-deps` installs it)")
    found = sorted(harness.REGRESSIONS.glob("*/*-*"))
    assert found, "no regression inputs"
    for unit in native_fmu.native_units():
        for target in harness.TARGETS:
            inputs = sorted((harness.REGRESSIONS / unit.model_identifier).glob(f"{target}-*"))
            if inputs:
                binary = harness.build_target(unit, target, harness.clang())
                done = subprocess.run([str(binary), *map(str, inputs)], capture_output=True, text=True)
                assert done.returncode == 0, done.stderr[-3000:]


def test_a_run_counts_only_its_own_findings(harness, tmp_path):
    """A crash input an earlier run left beside the target is no finding of this run (it was
    counted again, and a clean run reported one crash)."""
    target = tmp_path / "calls"
    target.write_text("#!/bin/sh\nexit 0\n")  # a target that finds nothing
    target.chmod(0o755)
    (tmp_path / "calls-crash-0123").write_bytes(b"\x01")
    steering = next(u for u in native_fmu.native_units() if u.model_identifier == "Steering")
    record = harness.run_target(target, steering, "calls", 0.1)
    assert record["exit"] == 0 and record["crashes"] == []
