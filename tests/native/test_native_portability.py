"""The native FMUs' sources are portable C99: warning-free with every compiler present (gcc,
clang, mingw-w64), no C99 complex (MSVC has none), no printf length modifier msvcrt lacks."""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import pytest
from native_support import NATIVE_MODELS

from fmus.packaging import native_fmu as build
from master.safety import safe_extract

#: The compilers the sources are known to build with (docs/NATIVE_FMUS.md, "Compilers").
COMPILERS = ("gcc", "clang", "x86_64-w64-mingw32-gcc")
#: -Wpedantic flags GNU-only constructs, -Wvla the variable-length arrays MSVC lacks.
WARNINGS = ("-std=c99", "-O2", "-Wall", "-Wextra", "-Wpedantic", "-Wvla")


def _all_sources() -> list[Path]:
    files = build.runtime_files()
    for unit in build.native_units():
        files += sorted(build.native_dir(unit).glob("*.[ch]"))
    return [f for f in files if f.parent != build.FMI2_HEADERS]


@pytest.mark.slow
@pytest.mark.parametrize("cc", COMPILERS)
def test_the_sources_compile_without_a_warning(native_fmu, cc, tmp_path):
    """Every FMU's sources/ (a file the FMUs share, such as the runtime's, compiled once)."""
    if shutil.which(cc) is None:
        pytest.skip(f"{cc} is not installed (`make system-deps` installs it)")
    compiled = set()
    for model in NATIVE_MODELS:
        sources = safe_extract(native_fmu(model), tmp_path / model) / "sources"
        for source in sorted(sources.glob("*.c")):
            if (source.name, source.read_bytes()) in compiled:
                continue
            compiled.add((source.name, source.read_bytes()))
            done = subprocess.run(
                [cc, *WARNINGS, "-c", "-o", str(tmp_path / "out.o"), source.name],
                cwd=sources,
                capture_output=True,
                text=True,
            )
            assert done.returncode == 0 and not done.stderr, f"{cc} {model} {source.name}:\n{done.stderr}"


def test_gcc_is_one_of_them():
    assert any(shutil.which(cc) for cc in COMPILERS[:2]), "no C compiler: `make system-deps` installs gcc"


def test_no_source_uses_c99_complex_or_a_size_t_format():
    """MSVC compiles no `double complex`; msvcrt's printf knows no %zu, %jd or %td."""
    offending = {}
    for path in _all_sources():
        text = path.read_text()
        found = re.findall(r"<complex\.h>|\b_Complex\b|\bdouble\s+complex\b|%[-+ #0-9.*]*[zjt][diuxXo]", text)
        if found:
            offending[path.name] = found
    assert offending == {}
