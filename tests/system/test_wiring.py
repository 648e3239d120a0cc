"""The front corner's wiring table against the interface contract: every connection joins an
output of one role to the same signal as an input of another, and every input is driven."""

from __future__ import annotations

import pytest

from fmus.common.roles import ROLES
from master.ssd import Connection
from nibble.system import WIRING, front_corner_connections, unconnected_inputs, write_front_corner


def _end(name: str) -> tuple[str, str]:
    role, signal = name.split(".")
    assert role in ROLES, f"{name}: no role {role}"
    return role, signal


@pytest.mark.parametrize("source, destination", WIRING, ids=[f"{s}->{d}" for s, d in WIRING])
def test_each_wire_joins_an_output_to_an_input_of_another_role_with_the_same_unit(source, destination):
    source_role, output = _end(source)
    destination_role, input_ = _end(destination)
    assert source_role != destination_role
    outputs = {s.name: s for s in ROLES[source_role].all_outputs}
    inputs = {s.name: s for s in ROLES[destination_role].all_inputs}
    assert output in outputs, f"{source} is not an output of the {source_role} role"
    assert input_ in inputs, f"{destination} is not an input of the {destination_role} role"
    assert outputs[output].unit == inputs[input_].unit
    # a required input is fed by a required output: a unit with the contract's minimum still drives it
    required_input = input_ in {s.name for s in ROLES[destination_role].inputs}
    assert not required_input or output in {s.name for s in ROLES[source_role].outputs}


def test_every_input_is_driven_once_and_only_the_speed_is_left_to_the_parameter_sets():
    destinations = [destination for _, destination in WIRING]
    assert len(destinations) == len(set(destinations))
    every_input = {f"{role.name}.{s.name}" for role in ROLES.values() for s in role.all_inputs}
    assert every_input - set(destinations) == {"tire.speed"}


def test_every_output_another_role_takes_is_wired():
    """An output a second role declares as an input (the exchanged signals) has its wire."""
    sources = {source for source, _ in WIRING}
    for role in ROLES.values():
        for signal in role.all_outputs:
            takers = [r.name for r in ROLES.values() if signal.name in {s.name for s in r.all_inputs}]
            if takers:
                assert f"{role.name}.{signal.name}" in sources, f"{role.name}.{signal.name} -> {takers}"


def test_the_ssd_carries_the_wiring_table_in_its_order(tmp_path):
    from master.ssp import load_system

    assert front_corner_connections()[0] == Connection("tire", "Fx_hub", "suspension", "Fx_hub")
    write_front_corner(tmp_path)
    system = load_system(tmp_path / "SystemStructure.ssd")
    found = [tuple(c.label.split(" -> ")) for c in system.connections]
    assert found == list(WIRING)


def test_the_unconnected_inputs_are_the_speed():
    from fmus.registry import reference_unit

    models = {role: reference_unit(role).model for role in ROLES}
    unset = unconnected_inputs(models)
    assert {role: [s.name for s in signals] for role, signals in unset.items()} == {
        "tire": ["speed"],
        "suspension": [],
        "steering": [],
    }
