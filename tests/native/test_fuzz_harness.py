"""``make fuzz``'s harness (fuzz/run.py) stays in step with the build: it imports, it declares each
unit's outputs and states with their declared ranges, and one target compiles and links with
clang's libFuzzer and sanitizers (the fuzzing itself runs from ``make fuzz``, not here)."""

from __future__ import annotations

import importlib.util
import re
import shutil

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
    rows = {
        name: (low, high) for low, high, name in re.findall(r"\{\d+, (\S+), (\S+)\}, /\* (\w+) \*/", header)
    }
    for signal in (*unit.model.STATES, *unit.model.OUTPUTS):
        low = "-INFINITY" if signal.minimum is None else repr(float(signal.minimum))
        high = "INFINITY" if signal.maximum is None else repr(float(signal.maximum))
        assert rows.get(signal.name) == (low, high), signal.name


@pytest.mark.slow
def test_a_fuzz_target_compiles_and_links_with_the_sanitizers(harness):
    if shutil.which("clang") is None:
        pytest.skip("clang is not installed (`make system-deps` installs it)")
    steering = next(u for u in native_fmu.native_units() if u.model_identifier == "Steering")
    binary = harness.build_target(steering, "state", harness.clang())
    assert binary.is_file() and binary.stat().st_size > 0
