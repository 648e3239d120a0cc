"""What ``nibble build`` puts in ``dist/``: every unit's FMUs, built by the units' own build
(:mod:`fmus.packaging`), each written atomically; the SSP archives are :mod:`nibble.system`'s.
"""

from __future__ import annotations

from pathlib import Path

# Imported before any FMU is loaded (see fmus.packaging.pythonfmu_fmu).
from fmus.packaging import native_fmu, pythonfmu_fmu
from fmus.registry import UNITS, Unit
from master.units import base_unit

from .defaults import DIST, NATIVE_DIST
from .results_io import atomic_path


def build_fmu(unit: Unit, dist: Path = DIST) -> Path:
    """``dist/<Model>.fmu``: the pythonfmu FMU of one unit."""
    target = dist / f"{unit.model_identifier}.fmu"
    with atomic_path(target) as tmp:
        pythonfmu_fmu.build_unit(unit, tmp, base_unit)
    return target


def build_native_fmu(unit: Unit, native_dist: Path = NATIVE_DIST, dist: Path = DIST) -> Path:
    """``dist/native/<Model>.fmu`` (its pythonfmu build in ``dist`` is built first if missing)."""
    source = dist / f"{unit.model_identifier}.fmu"
    if not source.exists():
        build_fmu(unit, dist)
    target = native_dist / f"{unit.model_identifier}.fmu"
    with atomic_path(target) as tmp:
        native_fmu.build_native_unit(unit, source, tmp)
    return target


def build_all(dist: Path = DIST) -> list[Path]:
    """The pythonfmu FMU of every unit; returns their paths."""
    return [build_fmu(unit, dist) for unit in UNITS]


def build_all_native(native_dist: Path = NATIVE_DIST, dist: Path = DIST) -> list[Path]:
    """The native FMU of every unit that has one; without a C compiler none (and a message why)."""
    if native_fmu.compiler() is None:
        print("no C compiler found: skipping the native FMUs (install gcc to build dist/native/)")
        return []
    if native_fmu.win64_compiler() is None:
        print(
            f"no {native_fmu.WIN64_COMPILER}: the native FMUs get linux64 binaries only "
            "(install gcc-mingw-w64-x86-64-win32 for win64)"
        )
    return [build_native_fmu(unit, native_dist, dist) for unit in native_fmu.native_units()]
