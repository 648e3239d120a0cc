"""Fixtures of the native FMU tests: dist/native/<Model>.fmu, rebuilt when a source is newer."""

from __future__ import annotations

import zipfile
from collections.abc import Callable
from pathlib import Path

import pytest

from fmus.packaging import native_fmu as build
from fmus.registry import Unit
from nibble import dist
from nibble.defaults import NATIVE_DIST, REPO


def _newest_source(unit: Unit) -> float:
    sources = [
        *build.COMMON_NATIVE.rglob("*.[ch]"),
        *build.native_dir(unit).glob("*.[ch]"),
        *(REPO / "fmus" / "common").glob("*.py"),
        *(REPO / "fmus" / unit.folder).glob("*.py"),
        REPO / "fmus" / "packaging" / "native_fmu.py",
    ]
    return max(p.stat().st_mtime for p in sources)


def _lacks_win64(fmu: Path) -> bool:
    """Built before mingw-w64 was installed: no win64 binary although one can be built now."""
    if build.win64_compiler() is None:
        return False
    with zipfile.ZipFile(fmu) as archive:
        return not any(name.startswith("binaries/win64/") for name in archive.namelist())


@pytest.fixture(scope="session")
def native_fmu(fmu_path: Callable[[str], Path]) -> Callable[[str], Path]:
    """``native_fmu("Tire")`` -> dist/native/Tire.fmu (and the pythonfmu build it comes from)."""
    if build.compiler() is None:
        pytest.skip("no C compiler: the native FMUs are not built")
    units = {u.model_identifier: u for u in build.native_units()}

    def get(model: str) -> Path:
        reference = fmu_path(model)
        unit = units[model]
        target = NATIVE_DIST / f"{model}.fmu"
        newest = max(_newest_source(unit), reference.stat().st_mtime)
        if not target.exists() or target.stat().st_mtime < newest or _lacks_win64(target):
            dist.build_native_fmu(unit)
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
    ``dist/FrontCorner.ssp``), repacked when a native FMU or ssp/ is newer."""
    from nibble.defaults import NATIVE_SYSTEM, SSP_DIR
    from nibble.system import pack_native_front_corner

    members = [*(native_fmu(m) for m in ("Tire", "Suspension", "Steering")), front_corner_archive]
    members += [p for p in SSP_DIR.rglob("*") if p.suffix in (".ssd", ".ssv")]
    if not NATIVE_SYSTEM.exists() or NATIVE_SYSTEM.stat().st_mtime < max(p.stat().st_mtime for p in members):
        assert pack_native_front_corner() == NATIVE_SYSTEM
    return NATIVE_SYSTEM
