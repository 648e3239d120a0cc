"""Fixtures of the native FMU tests: dist/native/<Model>.fmu as ``nibble build`` makes it."""

from __future__ import annotations

import zipfile
from collections.abc import Callable
from pathlib import Path

import pytest

from fmus.packaging import native_fmu as build
from nibble import dist
from nibble.defaults import NATIVE_DIST


def _lacks_win64(fmu: Path) -> bool:
    """Built before mingw-w64 was installed: no win64 binary although one can be built now."""
    if build.win64_compiler() is None:
        return False
    with zipfile.ZipFile(fmu) as archive:
        return not any(name.startswith("binaries/win64/") for name in archive.namelist())


@pytest.fixture(scope="session")
def native_fmu(fmu_path: Callable[[str], Path]) -> Callable[[str], Path]:
    """``native_fmu("Tire")`` -> dist/native/Tire.fmu, built from the current sources (as is the
    pythonfmu build it comes from, ``fmu_path``)."""
    if build.compiler() is None:
        pytest.skip("no C compiler: the native FMUs are not built")
    units = {u.model_identifier: u for u in build.native_units()}

    def get(model: str) -> Path:
        fmu_path(model)  # dist/ is built from the current sources
        target = NATIVE_DIST / f"{model}.fmu"
        if _lacks_win64(target):  # mingw-w64 installed since: add the win64 binary
            dist.build_native_fmu(units[model])
        return target

    return get


@pytest.fixture(scope="session")
def fmi_host(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """nibble/bench/fmi_host.c compiled: a C host with no Python (see the file)."""
    from nibble.bench.native_speed import compile_host

    if build.compiler() is None:
        pytest.skip("no C compiler")
    return compile_host(tmp_path_factory.mktemp("host") / "fmi_host")


@pytest.fixture(scope="session")
def native_front_corner_archive(native_fmu: Callable[[str], Path], front_corner_archive: Path) -> Path:
    """``dist/FrontCorner-native.ssp`` as ``nibble build`` packs it (beside the pythonfmu build's
    ``dist/FrontCorner.ssp``) from the current sources."""
    from nibble.defaults import NATIVE_SYSTEM

    return NATIVE_SYSTEM
