"""Both builds of every unit under a hostile or careless host (tests/native/hostile_host.py, run
in a child process: a crash fails the test instead of killing pytest)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from native_support import NATIVE_MODELS

HOST = Path(__file__).with_name("hostile_host.py")
#: Every printf conversion a host's logger would read arguments for, and one that writes.
HOSTILE_NAME = "FL%s%s%s%s%s%s%s%s%n"
FMI_OK, FMI_DISCARD, FMI_ERROR = 0, 2, 3


def _builds(fmu_path, native_fmu, model: str) -> dict[str, Path]:
    return {"pythonfmu": fmu_path(model), "native": native_fmu(model)}


def host(scenario: str, fmu: Path, name: str = "instance", *extra: str) -> dict:
    """Run one scenario of hostile_host.py; its JSON report (the child must exit 0)."""
    done = subprocess.run(
        [sys.executable, str(HOST), scenario, str(fmu), name, *extra],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 0, f"{fmu.name}: exit {done.returncode}\n{done.stderr[-2000:]}"
    return json.loads(done.stdout.strip().splitlines()[-1])


@pytest.mark.subprocess
@pytest.mark.parametrize("build", ["pythonfmu", "native"])
@pytest.mark.parametrize("model", NATIVE_MODELS)
def test_a_hostile_instance_name_survives_fmpys_logger_proxy(fmu_path, native_fmu, model, build):
    """The instance name is in the refusal message; FMPy's C proxy formats the message as printf
    does, so a '%' there would read arguments that were never passed (SIGSEGV)."""
    report = host("logged_refusal", _builds(fmu_path, native_fmu, model)[build], HOSTILE_NAME)
    assert report["doStep"] == FMI_DISCARD


@pytest.mark.subprocess
def test_null_arrays_and_categories_are_refused_with_a_message_not_dereferenced(native_fmu):
    """The Reference FMUs return fmi2Error for a NULL array with nvr > 0, and so does the native
    build now (the pythonfmu build cannot: its C++ export layer, pythonfmu 0.7.0, dereferences the
    arrays before any Python runs; docs/NATIVE_FMUS.md)."""
    for model in NATIVE_MODELS:
        report = host("null_arguments", native_fmu(model))
        assert report == dict.fromkeys(report, FMI_ERROR) and len(report) == 17, (model, report)


def _german_locale() -> str:
    import locale

    for name in ("de_DE.UTF-8", "de_DE.utf8", "de_DE"):
        try:
            locale.setlocale(locale.LC_NUMERIC, name)
        except locale.Error:
            continue
        finally:
            locale.setlocale(locale.LC_NUMERIC, "C")
        return name
    pytest.skip("no de_DE locale on this machine (generate it: localedef -i de_DE -f UTF-8 de_DE.UTF-8)")


@pytest.mark.subprocess
@pytest.mark.parametrize("build", ["pythonfmu", "native"])
@pytest.mark.parametrize("model", NATIVE_MODELS)
def test_messages_print_numbers_the_same_in_a_german_locale(fmu_path, native_fmu, model, build):
    """With LC_NUMERIC de_DE a C printf writes 0.1 as "0,1", and the float repr read 150.5 back as
    "1,5.05"; every message is formatted with the C numeric conventions."""
    name = _german_locale()
    report = host("german_locale", _builds(fmu_path, native_fmu, model)[build], "instance", name)
    assert report["decimal_point"] == ","  # the host really is in that locale
    assert report["doStep"] == FMI_DISCARD
    expected = (
        "instance at t = 0.0015 s: communicationStepSize = 150.5 is invalid:"
        " it must be a finite number > 0 s and <= 0.1 s"
    )
    assert expected in report["messages"], report["messages"]
