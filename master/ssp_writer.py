"""Write SSP 1.0 files from plain data: ``SystemStructure.ssd``, ``.ssv`` parameter sets, ``.ssp`` archives.

Uses the dataclasses of `master.ssp` (ssd.Component, ssd.Connector, ssd.Connection, ssd.DefaultExperiment,
ssd.ParameterValue), so what `write_ssd` writes, `master.ssp.parse_ssd` reads back. The SSD
declares every connector unit in ``ssd:Units`` with its SI ``ssc:BaseUnit`` exponents
(parsed from FMI-style unit strings such as ``N.m/rad``, ``kg.m2``, ``m/s2``), a ``.ssv`` the units
of its values in ``ssv:Units`` (SSP 1.0: a ``unit`` refers to a definition in the same file), keeps the
``ssd:``/``ssc:``/``ssv:`` prefixes and ``version="1.0"``, and puts the communication step
in the `master.ssp.STEP_ANNOTATION_TYPE` annotation of the ssd.DefaultExperiment.

Typical use::

    ssd = write_ssd(dir / "SystemStructure.ssd", "F150", components, connections,
                    ssd.DefaultExperiment(0.0, 2.0, 0.004), parameter_set="parameters.ssv")
    write_ssv(dir / "parameters.ssv", {"tire.imbalance_mass": 0.028, "steering.friction_model": 1})
    pack_ssp(out / "F150.ssp", ssd, {"resources/Tire.fmu": dist / "Tire.fmu", "parameters.ssv": ...})
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
import zipfile
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

from . import ssd
from .atomic import atomic_path
from .ssp import NIBBLE_NS, SSC_NS, SSD_NS, SSV_NS, STEP_ANNOTATION_TYPE
from .units import BASE_UNITS, base_unit

ET.register_namespace("ssd", SSD_NS)
ET.register_namespace("ssc", SSC_NS)
ET.register_namespace("ssv", SSV_NS)
ET.register_namespace("nibble", NIBBLE_NS)


def _q(ns: str, tag: str) -> str:
    return f"{{{ns}}}{tag}"


def _number(value: float) -> str:
    return repr(float(value))


def _connector_element(parent: ET.Element, connector: ssd.Connector) -> None:
    element = ET.SubElement(parent, _q(SSD_NS, "Connector"), name=connector.name, kind=connector.kind)
    type_element = ET.SubElement(element, _q(SSC_NS, connector.type))
    if connector.unit is not None:
        if connector.type != "Real":
            raise ValueError(f"connector '{connector.name}': only Real connectors carry a unit")
        type_element.set("unit", connector.unit)


def _units_element(parent: ET.Element, units: Iterable[str], namespace: str = SSD_NS) -> None:
    """The ``Units`` element (of the SSD's or the SSV's namespace) defining every unit named in
    the file: SSP 1.0 requires a ``unit`` attribute to reference a definition in the same file."""
    units = sorted(set(units))
    if not units:
        return
    units_element = ET.SubElement(parent, _q(namespace, "Units"))
    for unit in units:
        exponents, factor = base_unit(unit)
        unit_element = ET.SubElement(units_element, _q(SSC_NS, "Unit"), name=unit)
        attributes = {b: str(exponents[b]) for b in BASE_UNITS if b in exponents}
        if factor != 1.0:
            attributes["factor"] = _number(factor)
        ET.SubElement(unit_element, _q(SSC_NS, "BaseUnit"), attributes)


def ssd_tree(
    name: str,
    components: list[ssd.Component],
    connections: list[ssd.Connection],
    experiment: ssd.DefaultExperiment | None = None,
    parameter_set: str | None = None,
    monitoring: ssd.Monitoring | None = None,
    component_bindings: Mapping[str, Sequence[str]] | None = None,
) -> ET.ElementTree:
    """Build the SSD tree; `parameter_set` is the SSP-relative path of a ``.ssv`` bound to the
    system, `component_bindings` the ``.ssv`` paths bound to each component (in order: SSP tools
    take the first as the default); `monitoring` goes into the system's ``org.nibble.master``
    annotation."""
    root = ET.Element(_q(SSD_NS, "SystemStructureDescription"), version="1.0", name=name)
    system = ET.SubElement(root, _q(SSD_NS, "System"), name=name)
    if parameter_set is not None:  # the XSD wants ParameterBindings before Elements
        bindings = ET.SubElement(system, _q(SSD_NS, "ParameterBindings"))
        ET.SubElement(
            bindings,
            _q(SSD_NS, "ParameterBinding"),
            type="application/x-ssp-parameter-set",
            source=parameter_set,
        )
    elements = ET.SubElement(system, _q(SSD_NS, "Elements"))
    for component in components:
        element = ET.SubElement(
            elements,
            _q(SSD_NS, "Component"),
            name=component.name,
            type="application/x-fmu-sharedlibrary",
            source=component.source,
            implementation="CoSimulation",
        )
        if component.connectors:
            connectors = ET.SubElement(element, _q(SSD_NS, "Connectors"))
            for connector in component.connectors:
                _connector_element(connectors, connector)
        sources = (component_bindings or {}).get(component.name, ())
        if sources:  # the XSD wants ParameterBindings after Connectors
            bindings = ET.SubElement(element, _q(SSD_NS, "ParameterBindings"))
            kind = "application/x-ssp-parameter-set"
            for source in sources:
                ET.SubElement(bindings, _q(SSD_NS, "ParameterBinding"), type=kind, source=source)
    if connections:
        connections_element = ET.SubElement(system, _q(SSD_NS, "Connections"))
        for c in connections:
            ET.SubElement(
                connections_element,
                _q(SSD_NS, "Connection"),
                startElement=c.start_element,
                startConnector=c.start_connector,
                endElement=c.end_element,
                endConnector=c.end_connector,
            )
    if monitoring is not None and (monitoring.power_bonds or monitoring.ranges):
        annotations = ET.SubElement(system, _q(SSD_NS, "Annotations"))
        annotation = ET.SubElement(annotations, _q(SSC_NS, "Annotation"), type=STEP_ANNOTATION_TYPE)
        content = ET.SubElement(annotation, _q(NIBBLE_NS, "Monitoring"))  # an annotation holds one element
        for bond in monitoring.power_bonds:
            ET.SubElement(content, _q(NIBBLE_NS, "PowerBond"), effort=bond.effort, flow=bond.flow)
        for r in monitoring.ranges.values():
            attributes = {"variable": r.variable, "min": _number(r.minimum), "max": _number(r.maximum)}
            ET.SubElement(content, _q(NIBBLE_NS, "Range"), attributes)
    _units_element(root, (k.unit for c in components for k in c.connectors if k.unit is not None))
    if experiment is not None:
        attributes = {"startTime": _number(experiment.start_time)}
        if experiment.stop_time is not None:
            attributes["stopTime"] = _number(experiment.stop_time)
        default = ET.SubElement(root, _q(SSD_NS, "DefaultExperiment"), attributes)
        if experiment.step_size is not None:
            annotations = ET.SubElement(default, _q(SSD_NS, "Annotations"))
            annotation = ET.SubElement(annotations, _q(SSC_NS, "Annotation"), type=STEP_ANNOTATION_TYPE)
            ET.SubElement(annotation, _q(NIBBLE_NS, "CoSimulation"), stepSize=_number(experiment.step_size))
    ET.indent(root)
    return ET.ElementTree(root)


def _write_atomically(path: Path, tree: ET.ElementTree) -> Path:
    with atomic_path(path) as tmp, tmp.open("wb") as f:
        tree.write(f, encoding="UTF-8", xml_declaration=True)
    return Path(path)


def write_ssd(path: Path, *arguments: Any, **options: Any) -> Path:
    """Write ``SystemStructure.ssd`` (SSP 1.0); the other arguments are `ssd_tree`'s."""
    tree = ssd_tree(*arguments, **options)
    return _write_atomically(path, tree)


def _typed(value: ssd.ParameterValue | float | int | bool | str) -> ssd.ParameterValue:
    if isinstance(value, ssd.ParameterValue):
        return value
    if isinstance(value, bool):
        return ssd.ParameterValue(value, "Boolean")
    if isinstance(value, int):
        return ssd.ParameterValue(value, "Integer")
    if isinstance(value, float):
        return ssd.ParameterValue(value, "Real")
    if isinstance(value, str):
        return ssd.ParameterValue(value, "String")
    raise TypeError(f"parameter value {value!r} is not a float, int, bool, str or ssd.ParameterValue")


def ssv_tree(
    values: Mapping[str, ssd.ParameterValue | float | int | bool | str], name: str = "parameters"
) -> ET.ElementTree:
    """Build an ``ssv:ParameterSet``; a plain int is written as Integer, bool as Boolean, float as Real.
    The units of the Real values are defined in its ``ssv:Units``."""
    root = ET.Element(_q(SSV_NS, "ParameterSet"), version="1.0", name=name)
    parameters = ET.SubElement(root, _q(SSV_NS, "Parameters"))
    units: set[str] = set()
    for parameter_name, raw in values.items():
        value = _typed(raw)
        parameter = ET.SubElement(parameters, _q(SSV_NS, "Parameter"), name=parameter_name)
        if value.type == "Real":
            text = _number(value.value)
        elif value.type == "Boolean":
            text = "true" if value.value else "false"
        else:
            text = str(value.value)
        entry = ET.SubElement(parameter, _q(SSV_NS, value.type), value=text)
        if value.unit is not None and value.type == "Real":
            entry.set("unit", value.unit)
            units.add(value.unit)
    _units_element(root, units, SSV_NS)
    ET.indent(root)
    return ET.ElementTree(root)


def write_ssv(
    path: Path, values: Mapping[str, ssd.ParameterValue | float | int | bool | str], name: str = "parameters"
) -> Path:
    """Write a ``.ssv`` parameter set with names ``component.variable``."""
    return _write_atomically(path, ssv_tree(values, name))


def pack_ssp(path: Path, ssd: Path, members: Mapping[str, Path]) -> Path:
    """Pack an ``.ssp`` archive: the SSD as ``SystemStructure.ssd`` and each other file at its
    SSP-relative name (``{"resources/Tire.fmu": dist/Tire.fmu, "resources/F150.ssv": ...}``)."""
    with atomic_path(path) as tmp, zipfile.ZipFile(tmp, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        zf.write(ssd, "SystemStructure.ssd")
        for name, source in members.items():
            zf.write(source, name)
    return Path(path)


def connectors_from_fmu(fmu: Path, causalities: Iterable[str] = ("input", "output")) -> list[ssd.Connector]:
    """Connectors for the FMU's variables of the given causalities, typed and with units as declared."""
    from .safety import check_fmu_archive, read_model_description

    check_fmu_archive(Path(fmu))
    wanted = tuple(causalities)
    return [
        ssd.Connector(name=v.name, kind=v.causality, type=v.type, unit=v.unit if v.type == "Real" else None)
        for v in read_model_description(fmu).modelVariables
        if v.causality in wanted
    ]


def _validate_schema(path: Path, xsd: str) -> None:
    """Validate a document against one of the SSP 1.0 XSDs that FMPy ships (requires lxml,
    which FMPy needs). Raises ValueError with the schema's messages. The document is read with
    master's safe parser first (no DTD/entities)."""
    from fmpy.ssp.ssd import validate_tree
    from lxml import etree

    from .safety import parse_xml

    data = Path(path).read_bytes()
    parse_xml(data, str(path))
    try:
        validate_tree(etree.fromstring(data, etree.XMLParser(resolve_entities=False, no_network=True)), xsd)
    except Exception as e:
        raise ValueError(str(e)) from e


def validate_ssd_schema(path: Path) -> None:
    """Validate an SSD against the SSP 1.0 SystemStructureDescription XSD."""
    _validate_schema(path, "SystemStructureDescription.xsd")


def validate_ssv_schema(path: Path) -> None:
    """Validate a ``.ssv`` against the SSP 1.0 ParameterValues XSD."""
    _validate_schema(path, "SystemStructureParameterValues.xsd")
