"""The front-corner system: its SSD and parameter sets, generated from the units' declarations.

``ssp/`` holds the system as the archive holds it (a test keeps it equal to what the
declarations give; ``nibble ssp`` rewrites it, ``nibble build`` packs it with the FMUs into
``dist/FrontCorner.ssp``):

* ``SystemStructure.ssd``: the three components, their connections (the wiring table
  :data:`WIRING`), the default experiment, the power bonds and physical
  ranges the run monitor checks, and on each component its parameter bindings: the F150 set
  first (the default, for SSP tools that take the first binding) then Thesis;
* ``resources/<Set>/<component>.ssv``: each set as each component binds it (names of the
  component's own variables: what Ecos and libcosim apply, selected by the set's name);
* ``resources/<Set>.ssv``: each set whole (``component.variable`` names: FMPy's
  ``simulate_ssp(parameter_set=read_ssv(...))`` and readers of the archive).

A set lists every parameter of every unit and every input no connection drives (the speed),
so any tool that applies it runs the same case; with no set applied, the FMUs' start values
are the F150 case. Boolean switches are the exception: every one defaults to false, and a set
lists only those it turns on. FMPy 0.3's ``simulate_ssp`` sets a Boolean from the SSV's text as
``value != 0.0``, i.e. true for ``"false"`` as well (docs/THIRD_PARTY_TOOLS.md): a switch a set
lists must therefore be one it turns on, and off has to be the start value.
"""

from __future__ import annotations

from pathlib import Path

from fmus.common.roles import FZ_STATIC_N, POWER_BONDS
from fmus.common.variables import Param
from fmus.registry import reference_unit
from master import ssd
from master.ssp_writer import pack_ssp, write_ssd, write_ssv

from . import defaults, parameter_sets
from .defaults import NATIVE_DIST, SSP_DIR, mph

SYSTEM_NAME = "FrontCorner"
#: Gauss-Seidel order of the thesis: tire, then suspension, then steering.
COMPONENT_ORDER = ("tire", "suspension", "steering")


def _models() -> dict[str, type]:
    return {role: reference_unit(role).model for role in COMPONENT_ORDER}


def front_corner_components(models: dict[str, type]) -> list[ssd.Component]:
    components = []
    for role in COMPONENT_ORDER:
        model = models[role]
        connectors = [ssd.Connector(s.name, "input", "Real", s.unit) for s in model.INPUTS]
        connectors += [ssd.Connector(s.name, "output", "Real", s.unit) for s in model.OUTPUTS]
        components.append(ssd.Component(role, f"resources/{model.MODEL_NAME}.fmu", connectors))
    return components


#: The front corner's connections, in the SSD's order: source ``component.output`` ->
#: destination ``component.input`` (components are roles; a test checks each end against the
#: contract). The optional contact signals are wired too: a unit without them still connects.
WIRING = (
    # hub forces: the wheel on the spindle
    ("tire.Fx_hub", "suspension.Fx_hub"),
    ("tire.Fz_hub", "suspension.Fz_hub"),
    ("tire.Fy_contact", "suspension.Fy_contact"),
    ("tire.Mz_contact", "suspension.Mz_contact"),
    # hub kinematics: the spindle carries the wheel
    ("suspension.x_hub", "tire.x_hub"),
    ("suspension.z_hub", "tire.z_hub"),
    ("suspension.vx_hub", "tire.vx_hub"),
    ("suspension.vz_hub", "tire.vz_hub"),
    ("suspension.ax_hub", "tire.ax_hub"),
    ("suspension.az_hub", "tire.az_hub"),
    ("suspension.toe", "tire.toe"),
    ("suspension.toe_rate", "tire.toe_rate"),
    ("suspension.vy_contact", "tire.vy_contact"),
    # the tie rod on the rack, and the rack's motion back
    ("suspension.F_rack", "steering.F_rack"),
    ("steering.y_rack", "suspension.y_rack"),
    ("steering.vy_rack", "suspension.vy_rack"),
)


def front_corner_connections() -> list[ssd.Connection]:
    """The wiring table as SSD connections."""
    return [ssd.Connection(*source.split("."), *destination.split(".")) for source, destination in WIRING]


#: The parameter sets the SSP carries, as their files name them (``--parameter-set`` is
#: case-insensitive); the first is the default.
PARAMETER_SETS = ("F150", "Thesis")


def unconnected_inputs(models: dict[str, type]) -> dict[str, list]:
    """The inputs of each role that no connection of the front corner drives (the speed)."""
    driven = {(c.end_element, c.end_connector) for c in front_corner_connections()}
    return {
        role: [s for s in models[role].INPUTS if (role, s.name) not in driven] for role in COMPONENT_ORDER
    }


def _typed(p: Param, value: object) -> ssd.ParameterValue:
    if p.kind is bool:
        return ssd.ParameterValue(bool(value), "Boolean")
    if p.kind is int:
        return ssd.ParameterValue(int(value), "Integer")
    return ssd.ParameterValue(float(value), "Real", p.unit)


def parameter_set_values(name: str, models: dict[str, type]) -> dict[str, ssd.ParameterValue]:
    """Every parameter of every unit and every unconnected input, as set ``name`` has them; of the
    Booleans only those the set turns on (see the module docstring)."""
    settings = parameter_sets.values(name)
    values: dict[str, ssd.ParameterValue] = {}
    for role in COMPONENT_ORDER:
        for p in models[role].PARAMETERS:
            key = f"{role}.{p.name}"
            value = settings.get(key, p.default)
            if p.kind is bool and p.default is not False:
                raise ValueError(f"{key}: a Boolean switch must default to false (a set can only turn it on)")
            if p.kind is bool and not value:
                continue  # off is the FMU's start value
            values[key] = _typed(p, value)
    values["tire.speed"] = ssd.ParameterValue(defaults.SPEED_MPH * mph, "Real", "m/s")
    unknown = sorted(set(settings) - set(values))
    if unknown:
        raise KeyError(f"parameter set {name} names no parameter of the units: {', '.join(unknown)}")
    return values


def _files(ssp_dir: Path) -> dict[str, Path]:
    """SSP-relative name -> file of every parameter-set file in ``ssp_dir``."""
    names = [f"resources/{n}.ssv" for n in PARAMETER_SETS]
    names += [f"resources/{n}/{role}.ssv" for n in PARAMETER_SETS for role in COMPONENT_ORDER]
    return {name: ssp_dir / name for name in names}


def monitoring(fz_static: float = FZ_STATIC_N) -> ssd.Monitoring:
    """Power bonds of the contract and physical ranges from the static wheel load.

    Beyond the static load a hub force means the tire leaves the road (Fz_hub < 0), carries
    more than twice its load, or needs a friction coefficient above 1 (|Fx_hub|, |Fy_contact|
    > Fz_static); a rack force as large as the wheel load is a steering manoeuvre, not a
    vibration (nibble rack forces are tens of newtons): outside what a nibble model describes,
    so the run is reported inaccurate (ten times beyond: diverged).
    """
    bonds = [ssd.PowerBond(f"{r1}.{s1}", f"{r2}.{s2}") for r1, s1, r2, s2 in POWER_BONDS]
    ranges = [
        ssd.Range("tire.Fz_hub", 0.0, 2.0 * fz_static),
        ssd.Range("tire.Fx_hub", -fz_static, fz_static),
        ssd.Range("tire.Fy_contact", -fz_static, fz_static),
        ssd.Range("suspension.F_rack", -fz_static, fz_static),
    ]
    return ssd.Monitoring(bonds, {r.variable: r for r in ranges})


def write_front_corner(ssp_dir: Path = SSP_DIR) -> list[Path]:
    """(Re)write the SSD and the parameter-set files in ``ssp_dir`` (see the module docstring)."""
    models = _models()
    components = front_corner_components(models)
    unset = unconnected_inputs(models)
    for component in components:  # an unconnected input is given its value by the sets, not a connector
        names = {s.name for s in unset[component.name]}
        component.connectors = [c for c in component.connectors if c.name not in names]
    bindings = {role: [f"resources/{n}/{role}.ssv" for n in PARAMETER_SETS] for role in COMPONENT_ORDER}
    written = [
        write_ssd(
            ssp_dir / "SystemStructure.ssd",
            SYSTEM_NAME,
            components,
            front_corner_connections(),
            ssd.DefaultExperiment(0.0, defaults.DURATION_S, defaults.STEP_S),
            monitoring=monitoring(),
            component_bindings=bindings,
        )
    ]
    for name in PARAMETER_SETS:
        values = parameter_set_values(name, models)
        written.append(write_ssv(ssp_dir / "resources" / f"{name}.ssv", values, name=name))
        for role in COMPONENT_ORDER:
            own = {k.split(".", 1)[1]: v for k, v in values.items() if k.split(".", 1)[0] == role}
            written.append(write_ssv(ssp_dir / "resources" / name / f"{role}.ssv", own, name=name))
    return written


def pack_front_corner(dist: Path, ssp_dir: Path = SSP_DIR, out: Path | None = None) -> Path:
    """``dist/FrontCorner.ssp`` (or ``out``): the SSD and parameter sets of ``ssp_dir`` with the FMUs."""
    names = [reference_unit(r).model_identifier for r in COMPONENT_ORDER]
    members = {f"resources/{name}.fmu": dist / f"{name}.fmu" for name in names}
    target = out if out is not None else dist / f"{SYSTEM_NAME}.ssp"
    return pack_ssp(target, ssp_dir / "SystemStructure.ssd", {**members, **_files(ssp_dir)})


def pack_native_front_corner(
    native_dist: Path = NATIVE_DIST, ssp_dir: Path = SSP_DIR, out: Path | None = None
) -> Path | None:
    """``dist/FrontCorner-native.ssp`` (or ``out``): :func:`pack_front_corner` of the same SSD and
    parameter-set files with the native FMUs of ``native_dist``; None when a unit of the front
    corner has no native build there."""
    names = [reference_unit(r).model_identifier for r in COMPONENT_ORDER]
    if not all((native_dist / f"{name}.fmu").exists() for name in names):
        return None
    target = out if out is not None else native_dist.parent / f"{SYSTEM_NAME}-native.ssp"
    return pack_front_corner(native_dist, ssp_dir=ssp_dir, out=target)
