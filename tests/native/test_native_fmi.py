"""The native FMUs as FMI 2.0 CS FMUs: modelDescription, self-contained binary, state, refusals."""

from __future__ import annotations

import contextlib
import math
import re
import shutil
import subprocess
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy.fmi1 import FMICallException
from fmpy.validation import validate_fmu
from native_support import NATIVE_MODELS

from fmus.packaging import native_fmu as build
from fmus.registry import unit
from master.errors import FMUError
from master.execution import Instance, open_fmu
from master.safety import check_fmu_archive, read_model_description, safe_extract
from nibble import dist
from nibble.bench import native_speed

#: Per unit: an input sequence that moves every state (as tests/common/test_unit_fmus.py).
EXCITE = {
    "Tire": ({"imbalance_mass": 0.03}, lambda t: {"x_hub": 1e-4 * math.sin(60 * t)}),
    "Suspension": (
        {},
        lambda t: {"Fx_hub": 200 * math.sin(2 * math.pi * 14 * t), "Fz_hub": 6500 + 200 * math.sin(80 * t)},
    ),
    "Steering": ({}, lambda t: {"F_rack": 66.7 * math.sin(2 * math.pi * 13.8 * t)}),
    "PlaybackTire": ({"Fx1": 50.0, "Fz2": 20.0}, lambda t: {"z_hub": 1e-4 * math.sin(60 * t)}),
}
#: Per unit: an input outside its limits and the words of the limit.
BAD_INPUT = {
    "Tire": ("speed", -0.5, ">= 0 m/s"),
    "Suspension": ("y_rack", 0.2, "<= 0.1 m"),
    "Steering": ("F_rack", math.inf, "a finite number"),
    "PlaybackTire": ("speed", -1.0, ">= 0 m/s"),
}
#: (model, parameter, value, words of the limit), as tests/common/test_unit_fmus.py and the unit tests.
BAD_PARAMETERS = [
    ("Tire", "mT", 0.0, ">= 6.96e-06 kg"),
    ("Tire", "k2x", -1.0, ">= 0 N/m"),
    ("Tire", "imbalance_mass", -0.01, ">= 0"),
    ("Tire", "radial_stiffness_variation", 1.5, "<= 0.99"),
    ("Tire", "max_substep", math.nan, "a finite number"),
    ("Suspension", "Fz_static", math.inf, "a finite number"),
    ("Suspension", "Klca", -1.0, ">= 0.4975 N/m"),
    ("Suspension", "M_ring", 60.0, "< M_T = 52 kg"),
    ("Suspension", "Ixy_sp", 0.5, "positive definite"),
    ("Suspension", "It", 0.01, "kingpin offset^2"),
    ("Suspension", "max_substep", 1e-2, "<= 0.005 s"),
    ("Steering", "Isw", 0.0, ">= 6e-08"),
    ("Steering", "Cb2", -0.1, ">= 0"),
    ("Steering", "friction_model", 7, "one of [0, 1]"),
    ("Steering", "fn_force_max", 10.0, ">= fn_force_min = 22.2411 N"),  # a cross-parameter check
    ("Steering", "assist_force_max", 0.05, "> B * assist_linear_windup = "),  # another
    ("Steering", "assist_time_constant", -0.01, ">= 0 s"),
    ("Steering", "hand_damping", -1.0, ">= 0 N.m.s/rad"),
    ("Tire", "relaxation_length", 6.0, "<= 5 m"),
    ("PlaybackTire", "speed_exponent", 5.0, "<= 4"),
]


def _native(models: list) -> list:
    return [m for m in models if (m[0] if isinstance(m, tuple) else m) in NATIVE_MODELS]


def _root(fmu: Path) -> ET.Element:
    return check_fmu_archive(fmu)


def _extract(fmu: Path, target: Path) -> Path:
    return safe_extract(fmu, target)


def _text(message: str) -> str:
    """A log line of the FMU host without its "[STATUS] category: " prefix: the pythonfmu build
    logs a refused input with fmi2Error (the only way pythonfmu has), the native one with the
    fmi2Discard that fmi2DoStep returns."""
    return re.sub(r"^\[[A-Z]+\] (?:[A-Za-z]+: )?", "", message)


def _outputs(fmu: Instance, causalities: tuple[str, ...] = ("output",)) -> list[str]:
    return [v.name for v in fmu.description.modelVariables if v.causality in causalities]


def _steps(fmu: Instance, inputs, outputs: list[str], first: int, count: int, step: float = 1e-3) -> list:
    """Steps ``first`` to ``first + count - 1`` with ``inputs(t)`` set before each; the outputs."""
    rows = []
    for i in range(first, first + count):
        fmu.set(inputs(i * step))
        fmu.do_step(i * step, step)
        rows.append(fmu.get(outputs))
    return rows


@pytest.mark.parametrize("model", NATIVE_MODELS)
def test_fmpy_validation_reports_no_problem(native_fmu, model):
    assert validate_fmu(str(native_fmu(model))) == []


@pytest.mark.parametrize("model", NATIVE_MODELS)
def test_model_description_is_the_pythonfmu_one_with_its_own_guid_and_sources(fmu_path, native_fmu, model):
    python_root, native_root = _root(fmu_path(model)), _root(native_fmu(model))
    assert ET.tostring(native_root.find("ModelVariables")) == ET.tostring(python_root.find("ModelVariables"))
    for tag in ("UnitDefinitions", "ModelStructure", "DefaultExperiment", "LogCategories"):
        assert ET.tostring(native_root.find(tag)) == ET.tostring(python_root.find(tag)), tag
    assert native_root.get("guid") != python_root.get("guid")
    cs = native_root.find("CoSimulation")
    assert cs.get("modelIdentifier") == model
    assert cs.get("needsExecutionTool") == "false"
    assert cs.get("canGetAndSetFMUstate") == "true" and cs.get("canSerializeFMUstate") == "true"
    listed = {f.get("name") for f in cs.find("SourceFiles")}
    with zipfile.ZipFile(native_fmu(model)) as archive:
        names = archive.namelist()
    shipped_c = {n.removeprefix("sources/") for n in names if n.startswith("sources/") and n.endswith(".c")}
    folder = unit(model).folder
    assert listed == shipped_c and f"{folder}_variables.c" in listed and "nibble_fmi2.c" in listed
    assert f"binaries/linux64/{model}.so" in names
    assert not any(n.startswith("resources/") for n in names)  # no Python inside


@pytest.mark.parametrize("model", NATIVE_MODELS)
def test_the_c_variable_table_matches_the_pythonfmu_model_description(fmu_path, model):
    build.check_against_model_description(unit(model), _root(fmu_path(model)))


@pytest.mark.parametrize("model", NATIVE_MODELS)
def test_binary_needs_no_python(native_fmu, model, tmp_path):
    library = _extract(native_fmu(model), tmp_path) / "binaries" / "linux64" / f"{model}.so"
    ldd = subprocess.run(["ldd", str(library)], capture_output=True, text=True, check=True).stdout
    assert "python" not in ldd.lower(), ldd
    needed = subprocess.run(
        ["readelf", "-d", str(library)], capture_output=True, text=True, check=True
    ).stdout
    libraries = {line.split("[")[1].split("]")[0] for line in needed.splitlines() if "(NEEDED)" in line}
    assert libraries <= {"libm.so.6", "libc.so.6"}, libraries


def _host_run(host: Path, fmu_dir: Path, model: str, library: Path | None = None, steps: int = 500) -> dict:
    """Run the C host with EXCITE's parameters and the inputs at t = 0.1 s held, no environment."""
    parameters, inputs = EXCITE[model]
    run = native_speed.run_in_host(host, fmu_dir, parameters, inputs(0.1), steps, env={}, library=library)
    return run.outputs


@pytest.mark.parametrize("model", NATIVE_MODELS)
def test_a_process_without_python_loads_steps_and_frees_two_instances_and_exits_0(
    native_fmu, fmi_host, model, tmp_path
):
    """The host runs with an empty environment (no LD_PRELOAD, PYTHONHOME, PYTHONPATH) and
    exits 0 only if every call succeeded, after fmi2FreeInstance and dlclose."""
    values = _host_run(fmi_host, _extract(native_fmu(model), tmp_path), model)
    assert values[0] == values[1] and len(values[0]) > 0  # interleaved instances do not interfere
    assert all(math.isfinite(v) for v in values[0].values())


@pytest.mark.slow
@pytest.mark.parametrize("model", NATIVE_MODELS)
def test_the_shipped_sources_rebuild_the_same_binary_behaviour(native_fmu, fmi_host, model, tmp_path):
    """sources/ holds all the C: compiled with the command of BUILD.txt it gives the same numbers."""
    unpacked = _extract(native_fmu(model), tmp_path / "fmu")
    root = _root(native_fmu(model))
    c_files = [f.get("name") for f in root.find("CoSimulation").find("SourceFiles")]
    rebuilt = tmp_path / f"rebuilt_{model}.so"
    cc = build.compiler()
    command = [cc, *build.CFLAGS, "-shared", "-o", str(rebuilt), *c_files, "-lm"]
    subprocess.run(command, cwd=unpacked / "sources", check=True)
    assert _host_run(fmi_host, unpacked, model, rebuilt, 200) == _host_run(
        fmi_host, unpacked, model, None, 200
    )


@pytest.mark.parametrize("model", NATIVE_MODELS)
def test_fmu_state_rollback_reproduces_the_steps_exactly(native_fmu, model):
    parameters, inputs = EXCITE[model]
    with open_fmu(native_fmu(model)) as fmu:
        outputs = _outputs(fmu, ("output", "local"))
        fmu.initialize(0.0, 1.0, {**parameters, **inputs(0.0)})
        _steps(fmu, inputs, outputs, 0, 30)
        state = fmu.get_state()
        first = np.array(_steps(fmu, inputs, outputs, 30, 30))
        fmu.set_state(state)
        again = np.array(_steps(fmu, inputs, outputs, 30, 30))
        serialized = fmu.fmu.serializeFMUstate(state)
        fmu.set_state(fmu.fmu.deSerializeFMUstate(serialized))
        third = np.array(_steps(fmu, inputs, outputs, 30, 30))
        state = fmu.get_state()  # reused: fmi2GetFMUstate overwrites a given state
        fmu.free_state(state)
    assert np.array_equal(first, again)
    assert np.array_equal(first, third)
    assert np.ptp(first, axis=0).max() > 0.0


@pytest.mark.parametrize("model", NATIVE_MODELS)
def test_a_state_of_another_fmu_or_a_corrupt_serialization_is_refused(native_fmu, model):
    with open_fmu(native_fmu(model)) as fmu:
        fmu.initialize(0.0, 1.0)
        state = fmu.get_state()
        data = bytearray(fmu.fmu.serializeFMUstate(state))
        data[20] ^= 0xFF  # inside the GUID
        with pytest.raises(FMICallException):
            fmu.fmu.deSerializeFMUstate(bytes(data))
        with pytest.raises(FMICallException):
            fmu.fmu.deSerializeFMUstate(bytes(data[:-8]))
        assert any("not a serialized state" in m for m in fmu.log)
        fmu.free_state(state)


@pytest.mark.parametrize("model", NATIVE_MODELS)
def test_invalid_inputs_are_discarded_naming_the_input_as_the_pythonfmu_build_does(
    fmu_path, native_fmu, model
):
    inputs = [v for v in read_model_description(native_fmu(model)).modelVariables if v.causality == "input"]
    start = {v.name: float(v.start) for v in inputs}
    for name, value, limit in ((inputs[0].name, math.nan, "a finite number"), BAD_INPUT[model]):
        messages = {}
        for label, path in (("python", fmu_path(model)), ("native", native_fmu(model))):
            with open_fmu(path) as fmu:
                fmu.initialize(0.0, 1.0)
                fmu.fmu.doStep(0.0, 1e-3)
                outputs = _outputs(fmu)
                before = fmu.get(outputs)
                fmu.set({name: value}, check=False)  # the FMU's own check, not the master's
                with pytest.raises(FMICallException, match="discard"):
                    fmu.fmu.doStep(1e-3, 1e-3)
                assert fmu.get(outputs) == before  # the last good outputs stay
                fmu.set({name: start[name]})
                fmu.fmu.doStep(1e-3, 1e-3)  # and the instance goes on with a good input
                messages[label] = [_text(m) for m in fmu.log if name in m and limit in m]
        assert messages["native"] and messages["native"] == messages["python"], messages


@pytest.mark.parametrize(("model", "parameter", "value", "limit"), _native(BAD_PARAMETERS))
def test_invalid_parameters_fail_initialization_naming_them_in_the_pythonfmu_words(
    fmu_path, native_fmu, model, parameter, value, limit
):
    def first_failure(fmu: Instance) -> str:
        return next(m for m in fmu.log if "initialization failed" in m)

    with open_fmu(fmu_path(model)) as fmu:
        fmu.initialize(0.0, 1.0, {parameter: value}, check=False)  # pythonfmu cannot return fmi2Error here
        expected = first_failure(fmu)
    for _ in range(2):  # a failed instance leaves the process usable
        with open_fmu(native_fmu(model)) as fmu:
            with pytest.raises(FMUError, match="fmi2ExitInitializationMode returned fmi2Error"):
                fmu.initialize(0.0, 1.0, {parameter: value}, check=False)
            assert first_failure(fmu) == expected
            assert parameter in expected and limit in expected, expected
            with pytest.raises(FMICallException, match="error"):
                fmu.fmu.doStep(0.0, 1e-3)
    with open_fmu(native_fmu(model)) as fmu:
        fmu.initialize(0.0, 1.0)
        fmu.do_step(0.0, 1e-3)


@pytest.mark.parametrize("model", NATIVE_MODELS)
def test_a_fixed_parameter_cannot_change_after_initialization(native_fmu, model):
    with open_fmu(native_fmu(model)) as fmu:
        fixed = next(v for v in fmu.description.modelVariables if v.variability == "fixed")
        fmu.initialize(0.0, 1.0)
        (value,) = fmu.get([fixed.name])  # its start value: setting even that is refused
        with pytest.raises(FMUError, match="returned fmi2Error"):
            fmu.set({fixed.name: value})
        assert any(fixed.name in m and "fixed parameter" in m for m in fmu.log)
        fmu.fmu.doStep(0.0, 1e-3)


@pytest.mark.parametrize("model", NATIVE_MODELS)
def test_reset_returns_to_the_start_values_and_runs_again_identically(native_fmu, model):
    parameters, inputs = EXCITE[model]
    with open_fmu(native_fmu(model)) as fmu:
        outputs = _outputs(fmu)

        def run() -> list[list[float]]:
            fmu.initialize(0.0, 1.0, {**parameters, **inputs(0.0)})
            return _steps(fmu, inputs, outputs, 0, 20)

        first = run()
        fmu.fmu.reset()
        assert run() == first


@pytest.mark.parametrize("model", NATIVE_MODELS)
def test_many_instances_in_one_process(native_fmu, model):
    """Six instances stepped in turn, each excited at its own scale, share no state: each gives
    what one instance alone gives with its excitation."""
    parameters, excite = EXCITE[model]

    def scaled(k: int):
        return lambda t: {name: value * (1.0 + 0.1 * k) for name, value in excite(t).items()}

    with open_fmu(native_fmu(model), "alone") as alone:
        outputs = _outputs(alone)
        expected = []
        for k in range(6):
            alone.initialize(0.0, 1.0, {**parameters, **scaled(k)(0.0)})
            expected.append(_steps(alone, scaled(k), outputs, 0, 5))
            alone.fmu.reset()
    with contextlib.ExitStack() as stack:
        instances = [stack.enter_context(open_fmu(native_fmu(model), f"instance{k}")) for k in range(6)]
        for k, fmu in enumerate(instances):
            fmu.initialize(0.0, 1.0, {**parameters, **scaled(k)(0.0)})
        found = [[] for _ in instances]
        for i in range(5):
            for k, fmu in enumerate(instances):
                found[k] += _steps(fmu, scaled(k), outputs, i, 1)
    assert found == expected
    assert expected[0] != expected[5]  # the excitations differ, so would a shared state


def test_without_a_c_compiler_the_build_says_so_and_skips_the_native_units(monkeypatch, capsys, tmp_path):
    monkeypatch.setattr(build, "compiler", lambda: None)
    assert dist.build_all_native(tmp_path) == []
    assert "no C compiler" in capsys.readouterr().out
    assert not any(tmp_path.iterdir())
    with pytest.raises(build.NoCompilerError):
        build.build_native_unit(build.native_units()[0], tmp_path / "a.fmu", tmp_path / "b.fmu")


def test_fmi_host_is_plain_c(fmi_host):
    assert shutil.which("ldd") is not None
    ldd = subprocess.run(["ldd", str(fmi_host)], capture_output=True, text=True, check=True).stdout
    assert "python" not in ldd.lower()


@pytest.mark.parametrize("model", NATIVE_MODELS)
def test_a_communication_step_of_absurd_length_is_refused_not_run_for_hours(native_fmu, model):
    with open_fmu(native_fmu(model)) as fmu:
        fmu.initialize(0.0, 1.0)
        with pytest.raises(FMICallException, match="discard"):
            fmu.fmu.doStep(0.0, 1e12)
        assert any("it must be a finite number > 0 s and <= 0.1 s" in m for m in fmu.log), list(fmu.log)
        fmu.fmu.doStep(0.0, 1e-3)
