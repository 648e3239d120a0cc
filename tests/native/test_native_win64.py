"""The win64 binaries of the native FMUs: they import only Windows' own DLLs, export only the fmi2*
functions, and, loaded by a C host compiled for Windows and run under wine, step each unit as its
linux64 build does, within 1e-9 of each output's range."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from native_support import DEFAULT_FLOOR, NATIVE_MODELS, RELATIVE, ROUND_OFF, UNIT_FLOOR

from fmus.packaging import native_fmu as build
from master.safety import read_xml, safe_extract
from nibble.bench import native_speed

pytestmark = pytest.mark.interop

#: Debian's wine64 (not on PATH) and its server.
WINE = Path("/usr/lib/wine/wine64")
WINESERVER = Path("/usr/lib/wine/wineserver64")
OBJDUMP = "x86_64-w64-mingw32-objdump"
#: DLLs every Windows has: the kernel and the C runtime of mingw-w64's default target.
WINDOWS_DLLS = {"kernel32.dll", "msvcrt.dll"}
CASES = {case.model: case for case in native_speed.CASES}
STEPS = 400


def _needs_mingw() -> None:
    if build.win64_compiler() is None or shutil.which(OBJDUMP) is None:
        pytest.skip("no mingw-w64 (`make system-deps` installs gcc-mingw-w64-x86-64-win32)")


@pytest.fixture(scope="module")
def unpacked(native_fmu, tmp_path_factory) -> dict[str, Path]:
    _needs_mingw()
    root = tmp_path_factory.mktemp("win64")
    return {model: safe_extract(native_fmu(model), root / model) for model in NATIVE_MODELS}


def _dll(unpacked: dict[str, Path], model: str) -> Path:
    return unpacked[model] / "binaries" / "win64" / f"{model}.dll"


def _pe_table(dll: Path) -> tuple[set[str], set[str]]:
    """(imported DLLs, exported names) of a PE file, from objdump -p."""
    text = subprocess.run([OBJDUMP, "-p", str(dll)], capture_output=True, text=True, check=True).stdout
    imports = set(re.findall(r"DLL Name: (\S+)", text))
    _, _, exports_table = text.partition("[Ordinal/Name Pointer] Table")
    exports = set(re.findall(r"^\s*\[\s*\d+\]\s+(\S+)\s*$", exports_table, flags=re.MULTILINE))
    return imports, exports


@pytest.mark.parametrize("model", NATIVE_MODELS)
def test_the_dll_imports_only_windows_own_dlls_and_exports_only_fmi2(unpacked, model):
    imports, exports = _pe_table(_dll(unpacked, model))
    assert imports and {name.lower() for name in imports} <= WINDOWS_DLLS, imports  # no libgcc_s_seh-1
    assert len(exports) == 34 and all(name.startswith("fmi2") for name in exports), exports


@pytest.fixture(scope="module")
def wine(tmp_path_factory) -> Iterator[dict[str, str]]:
    """The environment of a private wine prefix, its server kept up for the module's runs."""
    if not WINE.exists():
        pytest.skip("no wine64 (`make system-deps` installs it)")
    prefix = tmp_path_factory.mktemp("wineprefix")
    env = {"WINEPREFIX": str(prefix), "WINEDEBUG": "-all", "HOME": str(prefix), "PATH": os.environ["PATH"]}
    quiet = {"stdin": subprocess.DEVNULL, "stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL}
    server = subprocess.Popen([str(WINESERVER), "--persistent"], env=env, **quiet)
    try:
        # the prefix is made here (seconds), not in the first unit's run
        subprocess.run([str(WINE), "wineboot", "--init"], env=env, timeout=300, check=True, **quiet)
        yield env
    finally:
        subprocess.run([str(WINESERVER), "--kill"], env=env, timeout=60, **quiet)
        server.wait(timeout=60)


@pytest.fixture(scope="module")
def windows_host(tmp_path_factory) -> Path:
    _needs_mingw()
    return native_speed.compile_host(tmp_path_factory.mktemp("host") / "fmi_host.exe", build.win64_compiler())


@pytest.mark.parametrize("model", NATIVE_MODELS)
def test_under_wine_each_unit_steps_as_its_linux64_build(unpacked, wine, windows_host, fmi_host, model):
    case = CASES[model]
    root = read_xml(unpacked[model] / "modelDescription.xml")
    variables = root.find("ModelVariables")
    units = {int(v.get("valueReference")): (v.get("name"), v[0].get("unit", "")) for v in variables}

    def run(host: Path, library: Path | str, runner: tuple[str, ...], env: dict[str, str]):
        return native_speed.run_in_host(
            host, unpacked[model], case.parameters, case.inputs(0.1), STEPS, env,
            library=library, trace=True, runner=runner,
        ).trace  # fmt: skip

    linux = run(fmi_host, unpacked[model] / "binaries" / "linux64" / f"{model}.so", (), {})
    windows = run(windows_host, f"Z:{_dll(unpacked, model)}", (str(WINE),), wine)
    assert windows.keys() == linux.keys() and all(len(v) == STEPS for v in linux.values())
    differences = {}
    for vr, reference in linux.items():
        name, unit = units[vr]
        reference, other = np.array(reference), np.array(windows[vr])
        if name in ROUND_OFF:  # noise by construction: both builds keep it below its bound
            assert np.max(np.abs(other)) <= ROUND_OFF[name]
            continue
        scale = max(float(np.ptp(reference)), UNIT_FLOOR.get(unit, DEFAULT_FLOOR))
        differences[name] = float(np.max(np.abs(other - reference))) / scale
    worst = max(differences, key=differences.get)
    assert differences[worst] <= RELATIVE, f"{worst}: {differences[worst]:.3g} of its range"
    assert any(np.ptp(np.array(v)) > 0 for v in linux.values())  # the case moves the outputs
