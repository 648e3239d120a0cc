"""The generated steering code is the derivation as it is now, it names the unit's states and
parameters, and each parameter set runs the friction variant it selects."""

from __future__ import annotations

import pytest
from derivations import python_source, same_derivation

from fmus.steering import derive
from fmus.steering import generated as gen
from fmus.steering.equations import STATES, SteeringModel


@pytest.mark.slow
@same_derivation("fmus.steering")
def test_generated_file_is_a_fresh_derivation():
    assert derive.GENERATED_PATH.read_text() == python_source("fmus.steering")


def test_the_derivation_has_the_units_states_and_parameters():
    assert tuple(s.name for s in STATES) == gen.STATE_NAMES
    kinds = {p.name: p.kind for p in SteeringModel.PARAMETERS}
    assert set(gen.PARAMETER_NAMES) == set(kinds) - {"max_substep", "F_rack_amplitude_start"}
    assert {n for n in gen.PARAMETER_NAMES if kinds[n] is not float} == {
        *derive.INTEGER_PARAMETERS,
        *derive.BOOLEAN_PARAMETERS,
    }


@pytest.mark.parametrize(
    ("parameters", "variant"),
    [
        ({"friction_model": 1}, "stick_slip"),
        ({"friction_model": 1, "empirical_column_slip": True}, "stick_slip"),  # the switch is model 0's
        ({"friction_model": 0}, "empirical"),
        ({"friction_model": 0, "empirical_column_slip": True}, "empirical_slip"),
    ],
)
def test_each_friction_choice_runs_its_variant(parameters, variant):
    assert SteeringModel(parameters).variant == variant
