"""Fixtures of the native FMU tests: dist/native/<Model>.fmu as ``nibble build`` makes it."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import pytest

from nibble import native_build


@pytest.fixture(scope="session")
def native_fmu(fmu_path: Callable[[str], Path]) -> Callable[[str], Path]:
    """``native_fmu("Tire")`` -> dist/native/Tire.fmu, built from the current sources (as is the
    pythonfmu build it comes from, ``fmu_path``)."""
    if native_build.compiler() is None:
        pytest.skip("no C compiler: the native FMUs are not built")

    def get(model: str) -> Path:
        fmu_path(model)  # dist/ is built from the current sources
        return native_build.NATIVE_DIST / f"{model}.fmu"

    return get


@pytest.fixture(scope="session")
def fmi_host(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """nibble/bench/fmi_host.c compiled: a C host with no Python (see the file)."""
    from nibble.bench.native_speed import compile_host

    if native_build.compiler() is None:
        pytest.skip("no C compiler")
    return compile_host(tmp_path_factory.mktemp("host") / "fmi_host")


@pytest.fixture(scope="session")
def native_front_corner_archive(native_fmu: Callable[[str], Path], front_corner_archive: Path) -> Path:
    """``dist/FrontCorner-native.ssp`` as ``nibble build`` packs it (beside the pythonfmu build's
    ``dist/FrontCorner.ssp``) from the current sources."""
    from nibble.defaults import NATIVE_SYSTEM

    return NATIVE_SYSTEM
