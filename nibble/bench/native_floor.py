"""The native floor system: the same SSD with trivial C FMUs of the real interface.

Each component's FMU is rebuilt from this project's C runtime (``fmus/common/native/``) and the
variable table generated from the unit's declarations (the same names, value references,
causalities and start values as the real FMU), with a unit whose step does nothing and whose
outputs keep their start values. What a step of this system costs is what the co-simulation
engine and the FMI calls cost: it measures a master's own time per step, ours or a third-party
engine's, on the same SSP, with no unit numerics in the way.
"""

from __future__ import annotations

import shutil
import tempfile
import zipfile
from pathlib import Path

from fmus import registry
from fmus.common import c_variables
from fmus.packaging.native_fmu import (
    CFLAGS,
    LDFLAGS,
    LIBS,
    StagedSources,
    compiler,
    native_model_description,
    runtime_files,
)

#: The trivial unit: no dynamics, outputs and states at their declared start values.
TRIVIAL_UNIT_C = """/* Trivial unit of the nibble benchmark floor: the real variable table, no equations. */
#include <string.h>

#include "nibble_unit.h"
#include "{folder}_variables.h"

static NibbleStatus check_parameters(void *model, const NibbleParameters *p, NibbleReport *r)
{{
    (void)model, (void)p, (void)r;
    return NIBBLE_OK;
}}

static NibbleStatus initial_state(void *model, double t0, const double *u, double *x, NibbleReport *r)
{{
    (void)model, (void)t0, (void)u, (void)r;
    for (size_t i = 0; i < nibble_unit.n_states; ++i)
        x[i] = nibble_unit.states[i].start;
    return NIBBLE_OK;
}}

static NibbleStatus derivatives(void *model, double t, const double *x, const double *u, double *dxdt,
                                NibbleReport *r)
{{
    (void)model, (void)t, (void)x, (void)u, (void)r;
    memset(dxdt, 0, nibble_unit.n_states * sizeof(double));
    return NIBBLE_OK;
}}

static NibbleStatus outputs(void *model, double t, const double *x, const double *u, double *y,
                            NibbleReport *r)
{{
    (void)model, (void)t, (void)x, (void)u, (void)r;
    for (size_t i = 0; i < nibble_unit.n_outputs; ++i)
        y[i] = nibble_unit.outputs[i].start;
    return NIBBLE_OK;
}}

static NibbleStatus step(void *model, double t, const double *x, const double *u, double dt, double *x_new,
                         NibbleReport *r)
{{
    (void)model, (void)t, (void)u, (void)dt, (void)r;
    memcpy(x_new, x, nibble_unit.n_states * sizeof(double));
    return NIBBLE_OK;
}}

const NibbleUnitCode {folder}_code = {{
    1, check_parameters, NULL, initial_state, derivatives, outputs, step, NULL,
}};
"""


def _stage(unit: registry.Unit, target: Path, guid: str) -> StagedSources:
    target.mkdir(parents=True)
    for f in runtime_files():
        shutil.copy2(f, target / f.name)
    files = dict(c_variables.files(unit.model, unit.folder, guid))
    files[f"{unit.folder}_trivial.c"] = TRIVIAL_UNIT_C.format(folder=unit.folder)
    for name, text in files.items():
        (target / name).write_text(text)
    names = sorted(p.name for p in target.iterdir())
    return StagedSources(
        target,
        tuple(n for n in names if n.endswith(".c")),
        tuple(n for n in names if n.endswith(".h")),
    )


def build_trivial_native_fmu(real_fmu: Path, target: Path) -> Path:
    """A trivial C FMU with the interface (modelDescription variables) of ``real_fmu``, one of this
    project's units (pythonfmu or native build)."""
    from master.safety import read_model_description

    cc = compiler()
    if cc is None:
        raise RuntimeError("no C compiler: cannot build the trivial native FMUs")
    identifier = read_model_description(str(real_fmu)).coSimulation.modelIdentifier
    unit = registry.unit(identifier)
    guid = f"nibble-trivial-{identifier}"
    with tempfile.TemporaryDirectory(prefix=f"nibble_trivial_{unit.folder}_") as tmp:
        staged = _stage(unit, Path(tmp) / "sources", "{" + guid + "}")
        library = Path(tmp) / f"{identifier}.so"
        command = [cc, *CFLAGS, *LDFLAGS, "-o", str(library), *staged.c_files, *LIBS]
        import subprocess

        done = subprocess.run(command, cwd=staged.directory, capture_output=True, text=True)
        if done.returncode != 0:
            raise RuntimeError(f"compiling the trivial {identifier} failed:\n{done.stderr}")
        xml = native_model_description(real_fmu, unit, staged, guid)
        target.parent.mkdir(parents=True, exist_ok=True)
        with zipfile.ZipFile(target, "w", zipfile.ZIP_DEFLATED) as archive:
            archive.writestr("modelDescription.xml", xml)
            archive.write(library, f"binaries/linux64/{identifier}.so")
    return target


def build_native_floor_system(ssp: Path, work: Path) -> Path:
    """``work/native-floor.ssp``: the SSD and parameter sets of ``ssp`` with trivial C FMUs of
    the same interface in place of its FMUs (an archive, as the engines load it)."""
    from master.ssp import load_system

    system = load_system(ssp, extract_dir=work / "native-floor-real")
    root = work / "native-floor"
    for path in (p for p in system.root.rglob("*") if p.suffix in (".ssd", ".ssv")):
        target = root / path.relative_to(system.root)
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(path, target)
    for component in system.components:
        build_trivial_native_fmu(system.fmu_path(component), root / component.source)
    archive = work / "native-floor.ssp"
    with zipfile.ZipFile(archive, "w", zipfile.ZIP_DEFLATED) as out:
        for path in sorted(p for p in root.rglob("*") if p.is_file()):
            out.write(path, path.relative_to(root).as_posix())
    return archive
