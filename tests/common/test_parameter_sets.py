"""The thesis and f150 parameter sets name real unit parameters, with values the units accept."""

from __future__ import annotations

import pytest

from fmus.steering.equations import SteeringModel
from fmus.suspension.equations import SuspensionModel
from fmus.tire.equations import TireModel
from nibble import parameter_sets as ps

UNITS = {"tire": TireModel, "suspension": SuspensionModel, "steering": SteeringModel}
#: Stated in both sets even where they equal the unit default: where the imbalance sits, which column.
EXPLICIT = {"tire.imbalance_mass", "tire.counterbalance_mass", "steering.friction_model"}


def _declared(unit: str) -> dict:
    return {p.name: p for p in UNITS[unit].PARAMETERS}


@pytest.mark.parametrize("name", sorted(ps.PARAMETER_SETS))
def test_every_setting_is_a_unit_parameter_and_the_units_accept_the_set(name):
    values = ps.values(name)
    by_unit: dict[str, dict] = {unit: {} for unit in UNITS}
    for key, value in values.items():
        unit, variable = key.split(".", 1)
        assert variable in _declared(unit), key
        assert ps.parameter_set(name)[key].why.strip(), key
        by_unit[unit][variable] = value
    for unit, model in UNITS.items():
        model(by_unit[unit])  # validates every value against its declared limits


def test_the_unit_defaults_are_the_f150_set():
    """A host that applies no parameter set (the FMUs' start values) runs the F-150 case."""
    for key, value in ps.values("f150").items():
        unit, variable = key.split(".", 1)
        assert _declared(unit)[variable].default == pytest.approx(value), f"{key}: unit default is not F150"


def test_the_thesis_set_lists_what_differs_from_the_defaults():
    for key, value in ps.values("thesis").items():
        unit, variable = key.split(".", 1)
        if key not in EXPLICIT:
            assert _declared(unit)[variable].default != value, f"{key} equals the unit default: leave it out"


@pytest.mark.parametrize(
    ("name", "expected"), (("thesis", "tire.imbalance_mass"), ("f150", "tire.counterbalance_mass"))
)
def test_imbalance_goes_where_the_set_puts_it(name, expected):
    assert ps.IMBALANCE_PARAMETER[name] == expected
    assert ps.values(name, imbalance_g=30.0)[expected] == pytest.approx(0.030)
    assert ps.values(name.upper())[expected] == pytest.approx(0.028)


def test_the_identified_values_are_the_unit_defaults_and_the_f150_set():
    """What the identification found is what the FMUs start with (the f150 set is the defaults),
    and B is the identified boost ratio on the set's own torsion bar and pinion (B = N Ktbar / r_p)."""
    record = ps.IDENTIFICATION["result"]
    identified = {k: v for k, v in record.items() if "." in k}
    assert set(identified) >= {"steering.B", "steering.Kmesh2", "steering.fsc", "suspension.Ktr"}
    for key, value in identified.items():
        unit, variable = key.split(".", 1)
        assert _declared(unit)[variable].default == pytest.approx(value, rel=0.01), key
        assert ps.F150[key].value == pytest.approx(value, rel=0.01), key
    steering = _declared("steering")
    ktbar, r_p = steering["Ktbar"].default, ps.F150["steering.r_p"].value
    assert record["steering.B"] == pytest.approx(record["boost_ratio"] * ktbar / r_p, rel=1e-3)
    for key in ps.IDENTIFICATION["held"]:  # a held value names a real parameter
        unit, variable = key.split(".", 1)
        assert variable in _declared(unit), key


def test_the_right_corner_trial_names_real_steering_parameters_and_mirrors_the_left():
    settings = ps.RIGHT_CORNER_TRIAL["settings"]
    declared = _declared("steering")
    for key in settings:
        unit, variable = key.split(".", 1)
        assert variable in _declared(unit), key
    assert declared["opposite_corner"].default is False  # off in both sets
    assert settings["steering.opposite_Ktr"] == settings["suspension.Ktr"]
    assert settings["steering.opposite_C_alpha"] == settings["tire.C_alpha"]


def test_every_ssv_unit_refers_to_a_definition_in_its_file():
    """SSP 1.0 (SystemStructureParameterValues.xsd, the Real ``unit`` attribute): a unit "must
    reference one of the unit definitions provided in the Units element of the enclosing file"; the
    XSD cannot check it (no key), so it is checked here, with the definitions' SI exponents."""
    import xml.etree.ElementTree as ET

    from master.ssp_writer import validate_ssv_schema
    from master.units import base_unit
    from nibble.defaults import SSP_DIR

    ssv = "{http://ssp-standard.org/SSP1/SystemStructureParameterValues}"
    ssc = "{http://ssp-standard.org/SSP1/SystemStructureCommon}"
    files = sorted((SSP_DIR / "resources").rglob("*.ssv"))
    assert len(files) == 8  # the two sets, whole and per component
    for path in files:
        validate_ssv_schema(path)
        root = ET.parse(path).getroot()
        used = {e.get("unit") for e in root.iter(f"{ssv}Real") if e.get("unit") is not None}
        defined = {u.get("name"): u for u in root.findall(f"{ssv}Units/{ssc}Unit")}
        assert used and used == set(defined), path.name
        for name, unit in defined.items():
            exponents, factor = base_unit(name)
            base = unit.find(f"{ssc}BaseUnit")
            assert {k: int(v) for k, v in base.attrib.items() if k != "factor"} == exponents, name
            assert float(base.get("factor", 1.0)) == factor, name


def test_booleans_default_to_false_and_the_sets_list_only_those_they_turn_on():
    """FMPy 0.3's simulate_ssp sets every Boolean of a parameter set as ``text != 0.0``: true for
    ``"false"`` too. So off must be every switch's start value, and a set lists only switches it
    turns on (docs/THIRD_PARTY_TOOLS.md); lock_toe stays the Boolean the contract fixes."""
    import xml.etree.ElementTree as ET

    from fmus.registry import UNITS
    from nibble.defaults import SSP_DIR

    for unit in UNITS:
        for p in unit.model.PARAMETERS:
            if p.kind is bool:
                assert p.default is False, f"{unit.model_identifier}.{p.name} defaults to true"
    assert _declared("suspension")["lock_toe"].kind is bool
    ssv = "{http://ssp-standard.org/SSP1/SystemStructureParameterValues}"
    for path in (SSP_DIR / "resources").rglob("*.ssv"):
        listed = {e.get("value") for e in ET.parse(path).getroot().iter(f"{ssv}Boolean")}
        assert listed <= {"true"}, path.name
    thesis_on = {k for k, v in ps.values("thesis").items() if v is True}
    assert len(thesis_on) == 6  # App. C's three suspension terms, its slip angle, no moment, hub reading
