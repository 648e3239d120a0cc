"""Build a unit's native C FMU (``dist/native/<Model>.fmu``), for the units that have C glue.

A native FMU is the same unit as its pythonfmu build (``dist/<Model>.fmu``): it takes that build's
completed modelDescription (same variables, value references, units, causalities, start values
and defaults) with its own GUID, ``needsExecutionTool="false"``, FMU state get/set/serialize and a
``<SourceFiles>`` list, and ships ``binaries/linux64/<Model>.so`` (with mingw-w64 installed,
``binaries/win64/<Model>.dll`` cross-compiled from the same sources) plus ``sources/`` (every C
file needed to compile it on another platform, flat, with ``BUILD.txt``).

The C is the runtime written once for all units (``fmus/common/native/``), the unit's glue and
its sympy-generated equations (``fmus/<unit>/native/``, written by ``python -m
fmus.<unit>.derive`` through :mod:`fmus.common.codegen_c`), and the variable table generated here
from the unit's Python declarations (:mod:`fmus.common.c_variables`). The units are those of
:mod:`fmus.registry` that have a ``native/`` folder. Without a C compiler they cannot be built
(:class:`NoCompilerError`); the pythonfmu FMUs do not need one.
"""

from __future__ import annotations

import datetime
import hashlib
import os
import shutil
import subprocess
import tempfile
import uuid
import xml.etree.ElementTree as ET
import zipfile
from dataclasses import dataclass
from pathlib import Path

from ..common import c_variables
from ..registry import UNITS, Unit

FMUS = Path(__file__).resolve().parent.parent
COMMON_NATIVE = FMUS / "common" / "native"
#: The FMI 2.0.5 standard headers, vendored unchanged (their README.md).
FMI2_HEADERS = COMMON_NATIVE / "third_party" / "fmi2"
#: Compiler flags. -ffp-contract=off and -fno-builtin-pow keep every operation as the Python does it:
#: no fused multiply-add, and pow(x, 2) is the C library's pow, as Python's x**2 (GCC would turn it
#: into x*x, which differs from glibc's pow in the last bit for ~0.1 % of arguments). No
#: -fvisibility: the sources hide their internal symbols themselves (nibble_symbols.h).
CFLAGS = ("-std=c99", "-O2", "-fPIC", "-ffp-contract=off", "-fno-builtin-pow", "-Wall", "-Wextra")
LDFLAGS = ("-shared", "-static-libgcc", "-Wl,--no-undefined")
LIBS = ("-lm",)
#: Namespace of the native FMUs' GUIDs (uuid5 of the sources, so a rebuild of the same sources
#: gives the same GUID).
GUID_NAMESPACE = uuid.UUID("6f1c6d1e-5a0b-4c43-9d7e-6e6962626c65")


class NoCompilerError(RuntimeError):
    """No C compiler on this machine."""


def compiler() -> str | None:
    """The C compiler to use: ``$CC``, else gcc, else cc; None if there is none."""
    for name in (os.environ.get("CC"), "gcc", "cc"):
        if name and shutil.which(name):
            return shutil.which(name)
    return None


#: The win64 cross compiler (Debian's gcc-mingw-w64-x86-64-win32): with LDFLAGS' static libgcc its
#: DLLs import only Windows' own KERNEL32.dll and msvcrt.dll.
WIN64_COMPILER = "x86_64-w64-mingw32-gcc"


def win64_compiler() -> str | None:
    """The mingw-w64 compiler that builds the win64 binaries; None if it is not installed."""
    return shutil.which(WIN64_COMPILER)


def native_dir(unit: Unit) -> Path:
    return FMUS / unit.folder / "native"


def native_units() -> list[Unit]:
    """The units of the registry that have a native implementation (``fmus/<unit>/native/``)."""
    return [u for u in UNITS if native_dir(u).is_dir()]


@dataclass(frozen=True)
class StagedSources:
    directory: Path
    c_files: tuple[str, ...]
    header_files: tuple[str, ...]


#: The generated header of every external name of an FMU's objects (see nibble_symbols.h).
NAMES_HEADER = "nibble_names.h"


def runtime_files() -> list[Path]:
    files = sorted(COMMON_NATIVE.glob("*.[ch]")) + sorted(FMI2_HEADERS.glob("*.h"))
    return files


def _unit_files(unit: Unit) -> list[Path]:
    return sorted(native_dir(unit).glob("*.[ch]"))


def stage_sources(unit: Unit, target: Path, guid: str) -> StagedSources:
    """Copy the runtime and unit C into ``target`` (flat) and write the generated variable table."""
    target.mkdir(parents=True, exist_ok=True)
    names: set[str] = set()
    for f in [*runtime_files(), *_unit_files(unit)]:
        if f.name in names:
            raise RuntimeError(f"two native sources are named {f.name}")
        names.add(f.name)
        shutil.copy2(f, target / f.name)
    for name, text in c_variables.files(unit.model, unit.folder, guid).items():
        (target / name).write_text(text)
        names.add(name)
    c_files = tuple(sorted(n for n in names if n.endswith(".c")))
    headers = tuple(sorted(n for n in names if n.endswith(".h")))
    (target / "BUILD.txt").write_text(
        f"{unit.model_identifier} FMU (nibble), C99 sources. Build the shared library as\n\n"
        f"    cc {' '.join(CFLAGS)} -shared -o {unit.model_identifier}.so {' '.join(c_files)} -lm\n\n"
        "and for win64 with mingw-w64 (static libgcc: the DLL imports only Windows' own DLLs) as\n\n"
        f"    {WIN64_COMPILER} {' '.join(CFLAGS)} {' '.join(LDFLAGS)} -o {unit.model_identifier}.dll"
        f" {' '.join(c_files)}\n\n"
        "(-ffp-contract=off and -fno-builtin-pow make the results equal to the Python reference\n"
        "build to the last bit on the same C library; any C99 compiler builds it without them.)\n"
        "The library exports the fmi2* functions only, whatever the flags (nibble_symbols.h).\n\n"
        "For a static link of several FMUs into one program, compile every file with\n"
        f"-DFMI2_FUNCTION_PREFIX={unit.model_identifier}_: the entry points become\n"
        f"{unit.model_identifier}_fmi2Instantiate etc., and every other external name gets the same\n"
        f"prefix ({NAMES_HEADER}).\n"
    )
    return StagedSources(target, c_files, headers)


def source_digest(unit: Unit) -> str:
    """SHA-256 of everything that goes into the native FMU of ``unit`` except its GUID."""
    h = hashlib.sha256()
    for f in [*runtime_files(), *_unit_files(unit)]:
        h.update(f.name.encode() + b"\0" + f.read_bytes() + b"\0")
    for name, text in c_variables.files(unit.model, unit.folder, "").items():
        h.update(name.encode() + b"\0" + text.encode() + b"\0")
    h.update(" ".join(CFLAGS + LDFLAGS).encode())
    return h.hexdigest()


def native_guid(unit: Unit, model_variables: bytes) -> str:
    return str(
        uuid.uuid5(GUID_NAMESPACE, f"{unit.model_identifier}:{source_digest(unit)}:{model_variables.hex()}")
    )


def _run_compiler(command: list[str], cwd: Path, what: str) -> None:
    done = subprocess.run(command, cwd=cwd, capture_output=True, text=True)
    if done.returncode != 0:
        raise RuntimeError(f"{what} failed:\n{' '.join(command)}\n{done.stderr}")
    if done.stderr.strip():  # warnings are bugs here: the sources compile cleanly
        raise RuntimeError(f"{what} gave warnings:\n{done.stderr}")


def compile_objects(staged: StagedSources, objects: Path, cc: str) -> list[Path]:
    """Each C file of ``staged`` compiled into ``objects/`` (warnings are errors)."""
    objects.mkdir(parents=True, exist_ok=True)
    out = [objects / f"{Path(name).stem}.o" for name in staged.c_files]
    for name, obj in zip(staged.c_files, out, strict=True):
        _run_compiler([cc, *CFLAGS, "-c", "-o", str(obj), name], staged.directory, f"compiling {name}")
    return out


def external_names(objects: list[Path]) -> list[str]:
    """Every external symbol the objects define, besides the fmi2* entry points (``nm``)."""
    nm = shutil.which("nm") or shutil.which("llvm-nm")
    if nm is None:
        raise NoCompilerError("no nm found (binutils): cannot list the symbols of the native FMU")
    listed = subprocess.run(
        [nm, "-g", "-P", "--defined-only", *map(str, objects)], capture_output=True, text=True
    )
    if listed.returncode != 0:
        raise RuntimeError(f"nm failed:\n{listed.stderr}")
    names = {line.split()[0] for line in listed.stdout.splitlines() if line and not line.endswith(":")}
    return sorted(n for n in names if not n.startswith("fmi2"))


def write_names_header(staged: StagedSources, model_identifier: str, names: list[str]) -> None:
    """``nibble_names.h``: each external name prefixed with FMI2_FUNCTION_PREFIX when it is defined."""
    lines = [
        "/* GENERATED by fmus/packaging/native_fmu.py -- do not edit. Every external name of the",
        f"   {model_identifier} FMU besides its fmi2* functions, renamed with FMI2_FUNCTION_PREFIX for a",
        "   static link of several FMUs into one program (nibble_symbols.h includes it only when the",
        "   prefix is defined). */",
        "#ifndef NIBBLE_NAMES_H",
        "#define NIBBLE_NAMES_H",
        "",
        *(f"#define {name} NIBBLE_PREFIXED({name})" for name in names),
        "",
        "#endif",
        "",
    ]
    (staged.directory / NAMES_HEADER).write_text("\n".join(lines))


def compile_shared_library(staged: StagedSources, output: Path, cc: str) -> list[Path]:
    """The shared library (or DLL) of ``staged`` at ``output``; returns its objects."""
    objects = compile_objects(staged, output.parent / f"{output.stem}_objects", cc)
    command = [cc, *LDFLAGS, "-o", str(output), *map(str, objects), *LIBS]
    _run_compiler(command, staged.directory, f"linking {output.name}")
    return objects


def check_against_model_description(unit: Unit, root: ET.Element) -> None:
    """The generated C table and the pythonfmu modelDescription list the same variables."""
    kinds = {float: "Real", int: "Integer", bool: "Boolean"}
    model = unit.model_identifier
    table = c_variables.variable_table(unit.model)
    variables = list(root.find("ModelVariables"))
    if len(variables) != len(table):
        raise RuntimeError(f"{model}: {len(variables)} FMU variables, {len(table)} in the C table")
    for entry, variable in zip(table, variables, strict=True):
        found = (
            variable.get("name"),
            int(variable.get("valueReference")),
            variable.get("causality"),
            variable[0].tag,
        )
        expected = (entry.name, entry.value_reference, entry.causality, kinds[entry.kind])
        if found != expected:
            raise RuntimeError(f"{model}: modelDescription has {found}, the C table {expected}")


def _model_description(fmu: Path) -> ET.Element:
    """The modelDescription of an FMU this build wrote (its own output: read directly)."""
    with zipfile.ZipFile(fmu) as archive:
        return ET.fromstring(archive.read("modelDescription.xml"))


def native_model_description(source_fmu: Path, unit: Unit, staged: StagedSources, guid: str) -> bytes:
    """The pythonfmu build's completed modelDescription, made the native FMU's."""
    root = _model_description(source_fmu)
    check_against_model_description(unit, root)
    root.set("guid", "{" + guid + "}")
    root.set("generationTool", "nibble native build (C99, sympy-generated equations)")
    now = datetime.datetime.now(datetime.timezone.utc).replace(microsecond=0)
    root.set("generationDateAndTime", now.isoformat().replace("+00:00", "Z"))
    cs = root.find("CoSimulation")
    cs.set("needsExecutionTool", "false")
    cs.set("canGetAndSetFMUstate", "true")
    cs.set("canSerializeFMUstate", "true")
    for old in cs.findall("SourceFiles"):
        cs.remove(old)
    files = ET.SubElement(cs, "SourceFiles")
    for name in staged.c_files:
        ET.SubElement(files, "File", name=name)
    ET.indent(root)
    return b'<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="utf-8")


def model_variables_bytes(source_fmu: Path) -> bytes:
    """The ``ModelVariables`` of a pythonfmu build, as the native GUID digests them."""
    return ET.tostring(_model_description(source_fmu).find("ModelVariables"))


def build_native_unit(unit: Unit, source_fmu: Path, target: Path) -> Path:
    """Build the native FMU of ``unit`` into ``target`` from its pythonfmu build ``source_fmu``."""
    cc = compiler()
    if cc is None:
        raise NoCompilerError("no C compiler found (set CC, or: apt-get install -y gcc libc6-dev)")
    guid = native_guid(unit, model_variables_bytes(source_fmu))
    with tempfile.TemporaryDirectory(prefix=f"nibble_native_{unit.folder}_") as tmp:
        staged = stage_sources(unit, Path(tmp) / "sources", "{" + guid + "}")
        binaries = {"linux64": Path(tmp) / "linux64" / f"{unit.model_identifier}.so"}
        objects = compile_shared_library(staged, binaries["linux64"], cc)
        write_names_header(staged, unit.model_identifier, external_names(objects))
        cross = win64_compiler()
        if cross is not None:  # the same sources, cross-compiled
            binaries["win64"] = Path(tmp) / "win64" / f"{unit.model_identifier}.dll"
            compile_shared_library(staged, binaries["win64"], cross)
        xml = native_model_description(source_fmu, unit, staged, guid)
        with zipfile.ZipFile(target, "w", zipfile.ZIP_DEFLATED) as archive:
            archive.writestr("modelDescription.xml", xml)
            for platform, library in binaries.items():
                archive.write(library, f"binaries/{platform}/{library.name}")
            for name in sorted(p.name for p in staged.directory.iterdir()):
                archive.write(staged.directory / name, f"sources/{name}")
    return target
