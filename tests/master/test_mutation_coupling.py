"""The coupling's fast-path interval (`Coupling.bounds`) and its convergence measure
(`Coupling.change`), on links of known scale and range: inside the interval neither the
divergence guard nor the range check acts, just outside it one of them does. Then a coupling
built on instances that answer from a dictionary: its defaults and its start exchange."""

from __future__ import annotations

import math
from types import SimpleNamespace

import pytest

from master.coupling import Coupling, DivergenceGuard, Link
from master.errors import DivergenceError
from master.extrapolation import EXTRAPOLATIONS
from master.monitor import RangeMonitor
from master.ssp import Range


def _link(source: str, variable: str, kind: str = "Real", index: int = 0) -> Link:
    instance = SimpleNamespace(name=source)
    return Link(
        f"{source}.{variable} -> x.u",
        instance,
        SimpleNamespace(name=variable, type=kind),
        SimpleNamespace(name="x"),
        SimpleNamespace(name="u"),
        index,
    )


FORCE, SPEED, GEAR, FREE = _link("b", "F"), _link("a", "v1"), _link("a", "gear", "Integer"), _link("a", "x1")
#: guard scales after the reference steps: |F| up to 20 N, |v1| up to 2 m/s; x1 has none yet
GUARD = DivergenceGuard(factor=10.0, floor=5.0, reference={FORCE.label: 20.0, SPEED.label: 2.0})
RANGES = {
    "b.F": Range("b.F", -50.0, 120.0),
    "a.v1": Range("a.v1", -1e6, 1e6),
    "a.gear": Range("a.gear", 0, 5),
}


def _acts(link: Link, ranges: RangeMonitor, value: float) -> bool:
    """Whether the guard or the range check does anything with ``value`` on ``link``."""
    before = dict(ranges.excursions)
    try:
        GUARD.check(link, value, step_index=100, time=1.0)
        ranges.check(link.source_key, value, 1.0)
    except DivergenceError:
        return True
    return ranges.excursions != before


def test_the_interval_is_the_tighter_of_the_guards_limit_and_the_physical_range():
    plan = SimpleNamespace(outputs=[FORCE, SPEED, GEAR, FREE])
    ranges = RangeMonitor(RANGES)
    low, high = Coupling.bounds(SimpleNamespace(guard=GUARD, ranges=ranges), plan)
    # F: range [-50, 120] inside the guard's 10 x 20 + 5 = 205; v1: the guard's 25 inside the range
    assert (low[0], high[0]) == (-50.0, 120.0)
    assert (low[1], high[1]) == (-25.0, 25.0)
    assert (low[2], high[2]) == (0.0, 5.0)  # not numeric: the guard has no say, the range has
    assert (low[3], high[3]) == (-GUARD.limit(FREE), GUARD.limit(FREE))
    for link, lo, hi in zip(plan.outputs[:2], low, high, strict=False):
        assert not _acts(link, ranges, lo) and not _acts(link, ranges, hi)
        assert _acts(link, RangeMonitor(RANGES), math.nextafter(hi, math.inf))
        assert _acts(link, RangeMonitor(RANGES), math.nextafter(lo, -math.inf))


def test_without_a_range_check_the_interval_is_the_guards_and_unbounded_for_other_types():
    plan = SimpleNamespace(outputs=[FORCE, GEAR])
    low, high = Coupling.bounds(SimpleNamespace(guard=GUARD, ranges=None), plan)
    assert (low, high) == ([-205.0, -math.inf], [205.0, math.inf])


def test_a_range_check_that_cannot_give_bounds_leaves_every_value_to_the_checks():
    class CheckOnly:
        def check(self, key: str, value: float, time: float) -> None:
            pass

    plan = SimpleNamespace(outputs=[FORCE])
    assert Coupling.bounds(SimpleNamespace(guard=GUARD, ranges=CheckOnly()), plan) is None


def _change(latest: list, numeric: list[int], previous: list[float], rtol: float, atol: float) -> float:
    return Coupling.change(SimpleNamespace(latest=latest, numeric=numeric), previous, rtol, atol)


def test_change_is_the_largest_difference_over_its_mixed_tolerance():
    latest = [100.0, True, -2.0]  # the Boolean link is not numeric
    # |100 - 99| / (0.1 + 0.01 x 100) = 0.909; |-2 - (-1)| / (0.1 + 0.01 x 2) = 8.33
    assert _change(latest, [0, 2], [99.0, -1.0], 0.01, 0.1) == pytest.approx(1.0 / 0.12)
    assert _change(latest, [0], [99.0], 0.01, 0.1) == pytest.approx(1.0 / 1.1)
    assert _change(latest, [0, 2], [100.0, -2.0], 1e-9, 1e-12) == 0.0
    assert _change(latest, [], [], 1e-9, 1e-12) == 0.0  # no numeric connection: converged


def test_change_refuses_a_previous_iterate_of_another_size():
    with pytest.raises(ValueError):
        _change([1.0, 2.0], [0, 1], [1.0], 1e-9, 1e-12)


def test_check_refuses_outputs_of_another_size_than_the_plans():
    coupling = SimpleNamespace(guard=GUARD, ranges=None, clock=SimpleNamespace(index=100, end=1.0))
    Coupling.check(coupling, SimpleNamespace(outputs=[FORCE, SPEED]), [1.0, 0.5])
    with pytest.raises(ValueError):
        Coupling.check(coupling, SimpleNamespace(outputs=[FORCE, SPEED]), [1.0])


# --- a coupling of instances that answer from a dictionary ---------------------------------------


class DictPort:
    """A port of `DictInstance`: reads and sets its variables' values, counting the reads."""

    prepared = None  # no ctypes fast path: the plans take the general one

    def __init__(self, instance: DictInstance, variables: list) -> None:
        self.instance, self.variables, self.size = instance, variables, len(variables)

    def get(self) -> list:
        self.instance.reads += 1
        if self.instance.rule is not None:
            self.instance.rule(self.instance.values)
        return [self.instance.values[v.name] for v in self.variables]

    def set(self, values) -> None:
        self.instance.values.update(zip((v.name for v in self.variables), values, strict=True))


class DictInstance:
    """An FMU whose variables are a dictionary (all Real); ``rule`` updates its outputs from its
    inputs before each read (none: they do not change)."""

    calls = SimpleNamespace(function=lambda name: None, component=None, fail=None)

    def __init__(self, name: str, rule=None, **values: float) -> None:
        self.name, self.values, self.reads, self.rule = name, dict(values), 0, rule

    def port(self, variables: list) -> DictPort:
        return DictPort(self, variables)

    def variable(self, name: str) -> SimpleNamespace:
        return SimpleNamespace(name=name, type="Real")

    def get_state(self) -> None:
        return None

    set_state = free_state = fail = get_state


def _execution(rule=None) -> SimpleNamespace:
    """a.x (1.5, or as ``rule`` makes it) feeds b.u; b.y (2.0) feeds a.w; b.z (7.0) is linked to
    nothing."""
    a, b = DictInstance("a", rule, x=1.5, w=0.0), DictInstance("b", y=2.0, u=0.0, z=7.0)
    instances = {"a": a, "b": b}
    connections = [
        SimpleNamespace(
            label=f"{s}.{o} -> {d}.{i}", start_element=s, start_connector=o, end_element=d, end_connector=i
        )
        for s, o, d, i in (("a", "x", "b", "u"), ("b", "y", "a", "w"))
    ]

    def resolve(key: str):
        component, _, name = key.partition(".")
        return instances[component], instances[component].variable(name)

    return SimpleNamespace(instances=[a, b], system=SimpleNamespace(connections=connections), resolve=resolve)


def test_a_coupling_refreshes_outputs_unless_told_not_to():
    """The start exchange repeats its sweeps while the values change, only with output refresh:
    outputs that do not change take two sweeps (the second sees no change), one without."""
    for refresh, sweeps in ((None, 2), (True, 2), (False, 1)):
        execution = _execution()
        options = {} if refresh is None else {"refresh": refresh}
        coupling = Coupling(execution, EXTRAPOLATIONS["linear"], DivergenceGuard(), **options)
        coupling.initial_exchange(0.0)
        assert [instance.reads for instance in execution.instances] == [sweeps, sweeps], refresh
        assert [instance.values[name] for instance, name in zip(execution.instances, "wu", strict=True)] == [
            2.0,
            1.5,
        ]
        assert list(coupling.samples) == [(0, [1.5, 2.0])]


def test_an_instance_without_recorded_variables_records_none():
    execution = _execution()
    b = execution.instances[1]
    coupling = Coupling(
        execution, EXTRAPOLATIONS["linear"], DivergenceGuard(), recorded={"b": [b.variable("z")]}
    )
    coupling.initial_exchange(0.0)
    assert coupling.row() == [7.0]  # b.z; a records nothing
    assert Coupling(_execution(), EXTRAPOLATIONS["linear"], DivergenceGuard()).row() == []


def test_the_start_exchange_stops_after_ten_sweeps_and_with_refresh_only():
    """a.x = 1.5 + reads of a: it changes on every read, so the exchange never settles."""

    def counting(values: dict) -> None:
        values["x"] = values.get("x", 1.5) + 1.0

    execution = _execution(counting)
    coupling = Coupling(execution, EXTRAPOLATIONS["linear"], DivergenceGuard())
    coupling.initial_exchange(0.0)
    assert [instance.reads for instance in execution.instances] == [10, 10]  # at most 10 sweeps
    assert list(coupling.samples) == [(0, [11.5, 2.0])]  # the last sweep's values: 1.5 + 10


def test_a_start_value_that_is_not_finite_is_reported_at_step_zero_and_the_start_time():
    def broken(values: dict) -> None:
        values["x"] = math.nan

    coupling = Coupling(_execution(broken), EXTRAPOLATIONS["linear"], DivergenceGuard(step_size=0.01))
    with pytest.raises(DivergenceError, match=r"on connection a\.x -> b\.u at step 0 \(t = 0\.5 s\): the"):
        coupling.initial_exchange(0.5)


def test_the_raw_layout_is_there_only_when_every_plan_that_reads_reads_reals_only():
    def plan(raw, size: int) -> SimpleNamespace:
        return SimpleNamespace(raw=raw, read_port=SimpleNamespace(size=size))

    reals, other = (memoryview(b"12345678"), 1, 1), (memoryview(b"87654321"), 1, 2)
    layout = Coupling.raw_layout(SimpleNamespace(plans=[plan(reals, 1), plan(None, 0), plan(other, 2)]))
    assert layout == [reals, other]  # the plan reading nothing is left out
    assert Coupling.raw_layout(SimpleNamespace(plans=[plan(reals, 1), plan(None, 3)])) is None
    assert Coupling.raw_layout(SimpleNamespace(plans=[])) == []
