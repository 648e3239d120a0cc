"""The native FMUs' symbols: official FMI 2.0.5 headers, only the fmi2* functions exported by any
build of sources/ (FMPy's too), and several units linked statically into one program."""

from __future__ import annotations

import hashlib
import shutil
import subprocess
from pathlib import Path

import pytest
from native_support import NATIVE_MODELS

from fmus.packaging import native_fmu as build
from master.safety import read_xml, safe_extract
from nibble.bench import native_speed

#: Git blob ids of headers/ at the v2.0.5 tag of github.com/modelica/fmi-standard (commit
#: 913d6b6908f6e6f59457bf299e875f17c818b921, `git ls-tree v2.0.5 headers/`).
FMI_2_0_5_BLOBS = {
    "fmi2FunctionTypes.h": "d5c8cfbca268343c34b6380cb9fb755936b8355a",
    "fmi2Functions.h": "ec537023f8b84c37c855a02e27085bd679ee8808",
    "fmi2TypesPlatform.h": "1c915fffcf8db8fee4dce4e11db27fc8eda04394",
}
STATIC_UNITS = ("Tire", "Suspension", "Steering")
CASES = {case.model: case for case in native_speed.CASES}
STEPS = 200


def _git_blob_id(data: bytes) -> str:
    return hashlib.sha1(b"blob %d\0" % len(data) + data).hexdigest()


def test_the_vendored_fmi_headers_are_the_official_2_0_5_files_unchanged():
    vendored = {p.name: _git_blob_id(p.read_bytes()) for p in build.FMI2_HEADERS.glob("*.h")}
    assert vendored == FMI_2_0_5_BLOBS
    readme = (build.FMI2_HEADERS / "README.md").read_text()
    assert "v2.0.5" in readme and all(blob in readme for blob in FMI_2_0_5_BLOBS.values())


def _nm(*arguments: str | Path) -> list[str]:
    nm = shutil.which("nm")
    if nm is None:
        pytest.skip("no nm (binutils)")
    listed = subprocess.run([nm, *map(str, arguments)], capture_output=True, text=True, check=True).stdout
    return [line.split()[-1] for line in listed.splitlines() if line.strip() and not line.endswith(":")]


def _arguments(root, case: native_speed.SpeedCase) -> list[str]:
    """fmi_host's arguments for a case: parameters, ``--``, inputs held, every output."""
    variables = list(root.find("ModelVariables"))
    vrs = {v.get("name"): v.get("valueReference") for v in variables}
    arguments = [f"{vrs[k]}={float(v)!r}" for k, v in case.parameters.items()]
    arguments += ["--", *(f"{vrs[k]}={float(v)!r}" for k, v in case.inputs(0.1).items())]
    return arguments + [f"out={v.get('valueReference')}" for v in variables if v.get("causality") == "output"]


@pytest.fixture(scope="module")
def unpacked(native_fmu, tmp_path_factory) -> dict[str, Path]:
    if not set(STATIC_UNITS) <= set(NATIVE_MODELS):
        pytest.skip("a front-corner unit has no native build")
    root = tmp_path_factory.mktemp("unpacked")
    return {model: safe_extract(native_fmu(model), root / model) for model in NATIVE_MODELS}


@pytest.mark.slow
def test_tire_suspension_and_steering_link_into_one_program_and_step_as_their_libraries(
    unpacked, fmi_host, tmp_path
):
    cc = build.compiler()
    objects = []
    for model in STATIC_UNITS:
        sources = unpacked[model] / "sources"
        root = read_xml(unpacked[model] / "modelDescription.xml")
        for source in (f.get("name") for f in root.find("CoSimulation").find("SourceFiles")):
            obj = tmp_path / model / f"{Path(source).stem}.o"
            obj.parent.mkdir(exist_ok=True)
            command = [cc, *build.CFLAGS, f"-DFMI2_FUNCTION_PREFIX={model}_", "-c", "-o", str(obj), source]
            subprocess.run(command, cwd=sources, check=True)
            objects.append(obj)
        defined = _nm("-g", "--defined-only", *objects[-len(root.find("CoSimulation").find("SourceFiles")) :])
        assert defined and all(name.startswith(f"{model}_") for name in defined), defined
    program = tmp_path / "static_host"
    units = " ".join(f"UNIT({model})" for model in STATIC_UNITS)
    host = Path(__file__).with_name("static_host.c")
    command = [cc, "-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", f"-DUNITS={units}"]
    command += [f"-I{build.FMI2_HEADERS}", "-o", str(program), str(host), *map(str, objects), "-lm"]
    subprocess.run(command, check=True)

    arguments = [str(STEPS), "0.001"]
    shared = {}
    for model in STATIC_UNITS:
        root = read_xml(unpacked[model] / "modelDescription.xml")
        arguments += [f"@{model}", root.get("guid"), *_arguments(root, CASES[model])]
        case = CASES[model]
        run = native_speed.run_in_host(
            fmi_host, unpacked[model], case.parameters, case.inputs(0.1), STEPS, env={}
        )
        shared[model] = run.outputs[0]
    done = subprocess.run([str(program), *arguments], capture_output=True, text=True, env={}, timeout=120)
    assert done.returncode == 0, done.stderr
    static: dict[str, dict[int, float]] = {model: {} for model in STATIC_UNITS}
    for line in done.stdout.splitlines():
        model, _, vr, value = line.split()
        static[model][int(vr)] = float(value)
    assert static == shared  # bit for bit: the same objects, only their names differ
    assert all(len(values) > 3 and any(values.values()) for values in static.values())


def _rebuilt_by_fmpy(fmu: Path, target: Path) -> Path:
    """``fmu`` unpacked into ``target`` with its binary rebuilt by FMPy from sources/ (CMake)."""
    import fmpy.build

    if shutil.which("cmake") is None:
        pytest.skip("no cmake: FMPy cannot rebuild from sources/ (`make system-deps` installs it)")
    safe_extract(fmu, target)
    shutil.rmtree(target / "binaries")
    build_dir = target.parent / f"{target.name}-cmake"
    build_dir.mkdir()
    fmpy.build.build_platform_binary(target, build_dir=build_dir)
    return target


def _c_library_exports() -> set[str]:
    """What libc and libm define, as a C host linked with -lm has them."""
    names: set[str] = set()
    for library in ("libc.so.6", "libm.so.6"):
        path = subprocess.run(
            [build.compiler(), f"-print-file-name={library}"], capture_output=True, text=True, check=True
        ).stdout.strip()
        names |= {name.split("@")[0] for name in _nm("-D", "--defined-only", path)}
    return names


@pytest.mark.slow
@pytest.mark.parametrize("model", NATIVE_MODELS)
def test_fmpys_rebuild_from_sources_exports_only_the_fmi2_functions(native_fmu, model, tmp_path):
    """FMPy's standard rebuild passes neither -fvisibility=hidden nor -lm (its CMakeLists.txt)."""
    import fmpy

    rebuilt = _rebuilt_by_fmpy(native_fmu(model), tmp_path / model)
    library = rebuilt / "binaries" / "linux64" / f"{model}.so"
    exported = _nm("-D", "--defined-only", library)
    assert exported and all(name.startswith("fmi2") for name in exported), exported
    # Without -lm the math functions stay undefined, for the host process to provide: every Python
    # has libm loaded, a C host links it. Nothing else is missing.
    undefined = {name.split("@")[0] for name in _nm("-D", "--undefined-only", library)}
    weak = {"_ITM_deregisterTMCloneTable", "_ITM_registerTMCloneTable", "__gmon_start__"}
    assert undefined - weak <= _c_library_exports()
    case = CASES[model]
    start = {**case.parameters, **case.inputs(0.1)}
    options = {"stop_time": 0.05, "output_interval": 1e-3, "start_values": start}
    shipped = fmpy.simulate_fmu(str(native_fmu(model)), **options)
    again = fmpy.simulate_fmu(str(rebuilt), **options)
    assert shipped.dtype.names == again.dtype.names and len(shipped) > 10
    for name in shipped.dtype.names:
        assert (shipped[name] == again[name]).all(), name


def test_the_shipped_sources_carry_the_names_of_a_static_link(unpacked):
    for directory in unpacked.values():
        names = (directory / "sources" / build.NAMES_HEADER).read_text()
        assert "#define instance_log NIBBLE_PREFIXED(instance_log)" in names
        assert "fmi2DoStep" not in names
