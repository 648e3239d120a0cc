"""Parameter limits, unit strings and the modelDescription completion of the build."""

import math
import xml.etree.ElementTree as ET

import pytest

from fmus.common.errors import InvalidValueError
from fmus.common.variables import Param, non_negative, positive, resolve_parameters
from master.units import base_unit

SPECS = (
    positive("Isw", 0.06, "kg.m2", "steering-wheel inertia"),
    non_negative("Cb2", 0.64, "N.m.s/rad", "column damping"),
    Param("friction_model", 0, "1", "friction model", choices=(0, 1), kind=int),
)


def test_defaults_and_overrides():
    p = resolve_parameters(SPECS, {"Isw": 0.08})
    assert p.Isw == 0.08 and p.Cb2 == 0.64 and p.friction_model == 0


@pytest.mark.parametrize(
    ("overrides", "name", "limit"),
    [
        ({"Isw": 0.0}, "Isw", ">= 6e-08 kg.m2"),
        ({"Cb2": -1.0}, "Cb2", ">= 0 N.m.s/rad"),
        ({"friction_model": 2}, "friction_model", "one of [0, 1]"),
        ({"Isw": math.nan}, "Isw", "a finite number"),
        ({"Isww": 1.0}, "Isww", "one of the parameters"),
    ],
)
def test_invalid_values_name_variable_and_limit(overrides, name, limit):
    with pytest.raises(InvalidValueError) as error:
        resolve_parameters(SPECS, overrides)
    assert error.value.name == name
    assert name in str(error.value) and limit in str(error.value)


@pytest.mark.parametrize(
    ("unit", "exponents", "factor"),
    [
        ("N.m/rad", {"kg": 1, "m": 2, "s": -2, "rad": -1}, 1.0),
        ("N.m.s/rad", {"kg": 1, "m": 2, "s": -1, "rad": -1}, 1.0),
        ("kg.m2", {"kg": 1, "m": 2}, 1.0),
        ("m/s2", {"m": 1, "s": -2}, 1.0),
        ("1", {}, 1.0),
        ("deg/s2", {"rad": 1, "s": -2}, math.pi / 180),
    ],
)
def test_unit_strings_to_base_units(unit, exponents, factor):
    got, got_factor = base_unit(unit)
    assert got == exponents
    assert got_factor == pytest.approx(factor)


def test_unknown_unit_symbol_is_an_error():
    with pytest.raises(ValueError, match="furlong"):
        base_unit("furlong/s")


def test_model_description_completion_adds_units_limits_and_initial_unknowns():
    from fmus.common.feedthrough import Dependency
    from fmus.common.unit import UnitModel
    from fmus.common.variables import Signal
    from fmus.packaging.pythonfmu_fmu import complete_model_description

    class Probe(UnitModel):
        MODEL_NAME = "Probe"
        PARAMETERS = SPECS
        INPUTS = (Signal("F_rack", "N", "rack force"),)
        OUTPUTS = (Signal("sw_angle", "rad", "steering-wheel angle"),)

    xml = """<fmiModelDescription><CoSimulation/><ModelVariables>
      <ScalarVariable name="Isw" causality="parameter"><Real start="0.06"/></ScalarVariable>
      <ScalarVariable name="Cb2" causality="parameter"><Real start="0.64"/></ScalarVariable>
      <ScalarVariable name="friction_model" causality="parameter"><Integer start="0"/></ScalarVariable>
      <ScalarVariable name="F_rack" causality="input"><Real start="0"/></ScalarVariable>
      <ScalarVariable name="sw_angle" causality="output"><Real/></ScalarVariable>
    </ModelVariables><ModelStructure/><DefaultExperiment/></fmiModelDescription>"""
    dependencies = {"sw_angle": (Dependency("F_rack", "fixed"),)}
    root = complete_model_description(ET.fromstring(xml), Probe, base_unit, dependencies)
    assert [c.tag for c in root] == [
        "CoSimulation",
        "UnitDefinitions",
        "DefaultExperiment",
        "ModelVariables",
        "ModelStructure",
    ]
    reals = {v.get("name"): v.find("Real") for v in root.iter("ScalarVariable")}
    # Isw must be > 0; the declared (inclusive) minimum is default / SPAN, what the unit refuses below
    assert reals["Isw"].get("unit") == "kg.m2" and reals["Isw"].get("min") == "6e-08"
    assert reals["sw_angle"].get("unit") == "rad"
    units = {u.get("name") for u in root.iter("Unit")}
    assert units == {"kg.m2", "N.m.s/rad", "N", "rad"}
    assert [u.get("index") for u in root.find("ModelStructure/InitialUnknowns")] == ["5"]
    # the output lists its input by ScalarVariable index (1-based), with the kind
    (output,) = root.find("ModelStructure/Outputs")
    assert output.attrib == {"index": "5", "dependencies": "4", "dependenciesKind": "fixed"}
    # in Initialization Mode every parameter is a Known as well: no list, "depends on all Knowns"
    assert "dependencies" not in root.find("ModelStructure/InitialUnknowns")[0].attrib
