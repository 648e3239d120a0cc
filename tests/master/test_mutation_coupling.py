"""The coupling's fast-path interval (`Coupling.bounds`) and its convergence measure
(`Coupling.change`), on links of known scale and range: inside the interval neither the
divergence guard nor the range check acts, just outside it one of them does."""

from __future__ import annotations

import math
from types import SimpleNamespace

import pytest

from master.coupling import Coupling, DivergenceGuard, Link
from master.errors import DivergenceError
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
