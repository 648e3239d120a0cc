"""Whether ``dist/native`` holds native FMUs of this checkout, before any is measured.

A native FMU is *current* when its GUID is the one ``fmus.packaging.native_fmu`` would give it now:
the GUID is the uuid5 of the unit's C sources (runtime, glue, generated equations and variable
table, compiler flags) and of the ModelVariables of the pythonfmu build it was made from. So a
native FMU built from other sources, or for another interface than ``dist/<Model>.fmu``, is
*stale*, and the benchmarks refuse to time it (they would time other physics). The native SSP
(``dist/FrontCorner-native.ssp``) must hold those FMUs and the SSD and parameter sets of
``dist/FrontCorner.ssp``.
"""

from __future__ import annotations

import zipfile
from dataclasses import dataclass, field
from pathlib import Path

from fmus.common.roles import ROLES
from fmus.packaging.native_fmu import model_variables_bytes, native_guid, native_units
from fmus.registry import reference_unit, unit
from master.safety import check_fmu_archive, parse_xml

from ..defaults import DEFAULT_SYSTEM, DIST, NATIVE_DIST

REBUILD = "run `nibble build` (with a C compiler) to rebuild dist/ and dist/native/"


@dataclass
class NativeStatus:
    """What of the native build can be measured: current unit FMUs, the native SSP, and why not."""

    units: dict[str, Path] = field(default_factory=dict)  # model identifier -> current native FMU
    problems: dict[str, str] = field(default_factory=dict)  # model identifier or "ssp" -> why not
    ssp: Path | None = None  # the native front corner, when it and all its FMUs are current

    def summary(self) -> str:
        if not self.problems:
            return "dist/native is current"
        return "; ".join(f"{k}: {v}" for k, v in self.problems.items())


def _guid(fmu: Path) -> str:
    return check_fmu_archive(fmu).get("guid", "").strip("{}")


def _variables(root) -> list[tuple[str | None, ...]]:
    return [
        (v.get("name"), v.get("valueReference"), v.get("causality"), v[0].tag if len(v) else None)
        for v in root.find("ModelVariables")
    ]


def unit_problem(model: str, native_fmu: Path, reference_dist: Path = DIST) -> str | None:
    """Why the native FMU of ``model`` is not one of this checkout (None: it is current)."""
    reference = reference_dist / f"{model}.fmu"
    if not reference.exists():
        return f"{reference.name} (the pythonfmu build it is compared with) is missing: {REBUILD}"
    if not native_fmu.exists():
        return f"{native_fmu} is missing: {REBUILD}"
    try:
        native_root = check_fmu_archive(native_fmu)
    except Exception as error:  # noqa: BLE001 - any unreadable archive is reported the same way
        return f"{native_fmu} cannot be read ({error}): {REBUILD}"
    ours, theirs = _variables(check_fmu_archive(reference)), _variables(native_root)
    if ours != theirs:
        differing = sorted({v[0] for v in set(ours) ^ set(theirs) if v[0]})
        return (
            f"stale: its variables differ from {reference.name}'s ({', '.join(differing[:6]) or 'order'}"
            f"{', ...' if len(differing) > 6 else ''}): {REBUILD}"
        )
    expected = native_guid(unit(model), model_variables_bytes(reference))
    if native_root.get("guid", "").strip("{}") != expected:
        return f"stale: built from other C sources than this checkout's (GUID differs): {REBUILD}"
    return None


def _ssp_problem(ssp: Path, units: dict[str, Path], reference_ssp: Path) -> str | None:
    if not ssp.exists():
        return f"{ssp.name} is missing: {REBUILD}"
    if not reference_ssp.exists():
        return f"{reference_ssp.name} is missing: {REBUILD}"
    with zipfile.ZipFile(ssp) as native, zipfile.ZipFile(reference_ssp) as reference:
        described = {n for n in reference.namelist() if n.endswith((".ssd", ".ssv"))}
        for name in sorted(described):
            if name not in native.namelist() or native.read(name) != reference.read(name):
                return f"stale: its {name} differs from {reference_ssp.name}'s: {REBUILD}"
        root = parse_xml(native.read("SystemStructure.ssd"), "SystemStructure.ssd")
        sources = [e.get("source") for e in root.iter() if e.tag.endswith("Component") and e.get("source")]
        for source in sources:
            model = Path(source).stem
            if model not in units:
                return f"its component {source} has no current native FMU"
            packed = parse_xml(zipfile.ZipFile(native.open(source)).read("modelDescription.xml"), source)
            if packed.get("guid", "").strip("{}") != _guid(units[model]):
                return f"stale: its {source} is not dist/native/{model}.fmu: {REBUILD}"
    return None


def native_status(
    native_dist: Path = NATIVE_DIST,
    reference_dist: Path = DIST,
    ssp: Path | None = None,
    reference_ssp: Path = DEFAULT_SYSTEM,
) -> NativeStatus:
    """Which native FMUs (and the native front corner) are current; see the module docstring."""
    status = NativeStatus()
    for entry in native_units():
        model = entry.model_identifier
        problem = unit_problem(model, native_dist / f"{model}.fmu", reference_dist)
        if problem is None:
            status.units[model] = native_dist / f"{model}.fmu"
        else:
            status.problems[model] = problem
    ssp = ssp if ssp is not None else native_dist.parent / "FrontCorner-native.ssp"
    needed = [reference_unit(role).model_identifier for role in ROLES]
    missing = [m for m in needed if m not in status.units]
    problem = (
        f"needs current native {', '.join(missing)}"
        if missing
        else _ssp_problem(ssp, status.units, reference_ssp)
    )
    if problem is None:
        status.ssp = ssp
    else:
        status.problems["ssp"] = f"{ssp.name}: {problem}"
    return status
