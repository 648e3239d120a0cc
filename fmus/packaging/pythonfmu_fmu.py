"""Build a unit into its pythonfmu FMU (``dist/<Model>.fmu``), then complete its modelDescription.

Packaging: a unit's code is shipped inside its FMU as the package ``nibble_<unit>``, a copy of
``fmus/`` holding only that unit and ``common``. pythonfmu puts every FMU's ``resources/`` on one
shared ``sys.path`` in a Python host, so a module name used by two FMUs would silently resolve to
the first FMU's copy; a top-level package name unique per unit avoids that.

The entry script ``<Model>.py`` only imports the unit's slave class and retains its own globals
(a reference-count bug of pythonfmu's loader, see ``fmus/common/slave.py``). The fix for
pythonfmu's abort at process exit needs nothing here: the adapter applies it inside each
``fmi2Instantiate`` (``guard_export_layer_exit``), so every FMU built from a ``UnitSlave`` has it.

pythonfmu writes no units, no limits, no InitialUnknowns and no output dependencies, which FMI tools
and ``fmpy.validation.validate_fmu`` need; :func:`complete_model_description` adds them from the
unit's own declarations (``PARAMETERS``, ``INPUTS``, ``OUTPUTS``, ``STATES``) and, for the direct
feed-through of each output, from its derivation (:mod:`fmus.common.feedthrough`). Its
``UnitDefinitions`` need the SI base units of the unit strings: the caller passes the parser
(:data:`BaseUnit`), as it makes the write atomic, since fmus/ imports nothing outside it.
"""

from __future__ import annotations

import math
import shutil
import sys
import tempfile
import xml.etree.ElementTree as ET
import zipfile
from collections.abc import Callable, Mapping
from pathlib import Path

# Imported here, before any FMU is loaded: a loaded pythonfmu FMU puts its resources/ (which hold a
# copy of pythonfmu without the builder's binaries) first on sys.path, and a later first import
# would pick up that copy and pack FMUs without their library.
from pythonfmu.builder import FmuBuilder

from ..common.feedthrough import Dependency, write_model_structure
from ..common.unit import UnitModel
from ..common.variables import Param
from ..registry import Unit

FMUS = Path(__file__).resolve().parent.parent
#: SI base-unit exponents and factor of an FMI unit string ('N.m/rad' -> kg m2 s-2 rad-1, 1.0).
BaseUnit = Callable[[str], tuple[dict[str, int], float]]

#: Files that are development-only (the sympy derivation, the parts of it in modules of their own,
#: and the suspension's sympy.physics.mechanics cross-check of it, the code emitters, the C variable
#: table of the native build, the feed-through analysis): not in the FMU.
DEV_ONLY = {
    *("derive.py", "derive_mechanics.py", "codegen.py", "codegen_c.py", "c_variables.py", "feedthrough.py"),
    *("energies.py", "dynamics.py", "force_elements.py"),  # tire, suspension, steering
}


def _copy_package(source: Path, target: Path) -> None:
    target.mkdir(parents=True)
    for f in [*source.glob("*.py"), *source.glob("*.md")]:  # the code and its declaration tables
        if f.name not in DEV_ONLY:
            shutil.copy2(f, target / f.name)


def stage_unit(unit: Unit, staging: Path) -> tuple[Path, Path]:
    """Lay out the FMU's Python sources: the pythonfmu script and the ``nibble_<unit>`` package."""
    package = staging / f"nibble_{unit.folder}"
    package.mkdir(parents=True)
    (package / "__init__.py").write_text(
        f'"""{unit.model_identifier} unit of nibble, as shipped in its FMU."""\n'
    )
    _copy_package(FMUS / "common", package / "common")
    _copy_package(FMUS / unit.folder, package / unit.folder)
    script = staging / f"{unit.model_identifier}.py"
    # Import only the concrete class: pythonfmu picks the Fmi2Slave subclass found in this module.
    script.write_text(
        f'"""pythonfmu entry point of the {unit.model_identifier} FMU."""\n\n'
        f"from nibble_{unit.folder}.common.slave import retain_entry_globals\n"
        f"from nibble_{unit.folder}.{unit.folder}.slave import {unit.model_identifier}\n\n"
        "retain_entry_globals(globals())  # works around a reference-count bug of the loader\n"
        f'__all__ = ["{unit.model_identifier}"]\n'
    )
    return script, package


def build_unit(unit: Unit, target: Path, base_unit: BaseUnit) -> Path:
    """Build the pythonfmu FMU of one unit into ``target`` and complete its modelDescription."""
    with tempfile.TemporaryDirectory(prefix=f"nibble_build_{unit.folder}_") as tmp:
        staging = Path(tmp) / "src"
        script, package = stage_unit(unit, staging)
        out_dir = Path(tmp) / "out"
        sys.path.insert(0, str(staging))
        try:
            built = FmuBuilder.build_FMU(
                script,
                dest=out_dir,
                project_files=[package],
                canGetAndSetFMUstate=True,
                canSerializeFMUstate=True,
            )
        finally:
            sys.path.remove(str(staging))
            # Forget the staged copies so that a later build imports the sources afresh.
            package_name = f"nibble_{unit.folder}"
            for name in [m for m in sys.modules if m.split(".")[0] == package_name]:
                del sys.modules[name]
            sys.modules.pop(unit.model_identifier, None)
        rewrite_model_description(Path(built), target, unit.model, base_unit)
    return target


# --- modelDescription completion ----------------------------------------------------------------

_CHILD_ORDER = (
    "ModelExchange",
    "CoSimulation",
    "UnitDefinitions",
    "TypeDefinitions",
    "LogCategories",
    "DefaultExperiment",
    "VendorAnnotations",
    "ModelVariables",
    "ModelStructure",
)


def _unit_definitions(units: set[str], base_unit: BaseUnit) -> ET.Element:
    definitions = ET.Element("UnitDefinitions")
    for name in sorted(units):
        exponents, factor = base_unit(name)
        unit = ET.SubElement(definitions, "Unit", name=name)
        base = ET.SubElement(unit, "BaseUnit", {k: str(v) for k, v in exponents.items()})
        if factor != 1.0:
            base.set("factor", repr(factor))
    return definitions


def _declare_integer_limits(element: ET.Element, spec: Param) -> None:
    """min/max of an Integer parameter: its choices (which must then be contiguous, as FMI can
    only declare a range) or its bounds."""
    if spec.choices is not None:
        low, high = min(spec.choices), max(spec.choices)
        if sorted(spec.choices) != list(range(low, high + 1)):
            raise RuntimeError(f"{spec.name}: choices {spec.choices} are not a range FMI can declare")
    else:
        low, high = spec.minimum, spec.maximum
        if low is not None and spec.exclusive_minimum:
            low = math.floor(low) + 1
    if low is not None:
        element.set("min", str(int(low)))
    if high is not None:
        element.set("max", str(int(high)))


def complete_model_description(
    root: ET.Element,
    model: type[UnitModel],
    base_unit: BaseUnit,
    dependencies: Mapping[str, tuple[Dependency, ...]] | None = None,
) -> ET.Element:
    """Add units, limits, output dependencies (default: from the unit's derivation), InitialUnknowns
    and explicit variabilities to pythonfmu's XML."""
    declared = {p.name: p for p in model.PARAMETERS}
    signals = {s.name: s for s in (*model.INPUTS, *model.OUTPUTS, *model.STATES)}
    used_units: set[str] = set()
    variables = root.find("ModelVariables")
    for variable in variables:
        name = variable.get("name")
        spec = declared.get(name) or signals.get(name)
        if spec is None:
            raise RuntimeError(f"{model.MODEL_NAME}: FMU variable {name} is not declared by the model")
        integer = variable.find("Integer")
        if integer is not None and name in declared:
            _declare_integer_limits(integer, spec)
        real = variable.find("Real")
        if real is None:
            continue
        if spec.unit not in ("", "1"):
            real.set("unit", spec.unit)
            used_units.add(spec.unit)
        if name in declared:
            if spec.minimum is not None:
                # FMI's min is inclusive: a strict lower bound is the next double above it
                low = math.nextafter(spec.minimum, math.inf) if spec.exclusive_minimum else spec.minimum
                real.set("min", repr(float(low)))
            if spec.maximum is not None:
                real.set("max", repr(float(spec.maximum)))
        elif variable.get("causality") == "input":  # what the unit refuses, a master refuses first
            if spec.minimum is not None:
                real.set("min", repr(float(spec.minimum)))
            if spec.maximum is not None:
                real.set("max", repr(float(spec.maximum)))
    if used_units:
        root.append(_unit_definitions(used_units, base_unit))
    write_model_structure(root, model, dependencies)
    root[:] = sorted(root, key=lambda child: _CHILD_ORDER.index(child.tag))
    return root


def rewrite_model_description(
    source: Path, target: Path, model: type[UnitModel], base_unit: BaseUnit
) -> None:
    """Copy the FMU archive ``source`` to ``target`` with a completed modelDescription."""
    with zipfile.ZipFile(source) as archive:
        root = ET.fromstring(archive.read("modelDescription.xml"))
        complete_model_description(root, model, base_unit)
        ET.indent(root)
        xml = b'<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="utf-8")
        with zipfile.ZipFile(target, "w", zipfile.ZIP_DEFLATED) as out:
            for item in archive.infolist():
                data = xml if item.filename == "modelDescription.xml" else archive.read(item.filename)
                out.writestr(item.filename, data)
