"""The run monitor's energies, ranges and verdict on signals whose energies are known in closed
form (master.monitor), and on the toy system, whose coupling force and velocity are a power bond."""

from __future__ import annotations

import math
from collections import deque
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from toy_support import toy

from master.coupling import Link
from master.errors import DivergenceError
from master.monitor import (
    DIVERGED_RANGES,
    MIN_TURNS,
    MIN_WINDOW_STEPS,
    QUIET_POWER_W,
    BondEnergy,
    EnergyMonitor,
    RangeMonitor,
    accuracy_verdict,
)
from master.simulation import run
from master.ssp import Monitoring, PowerBond, Range, load_system

BOND = PowerBond("b.F", "a.v1")
OMEGA, H, PERIODS = 2 * math.pi * 5.0, 1e-3, 4


def _energy(effort, flow, held_effort=None, held_flow=None, h=H, steps=None) -> BondEnergy:
    """A bond fed with samples of effort(t) and flow(t) at the ends of each step; the held values
    default to the exact step means (trapezoid), i.e. no coupling error."""
    steps = steps or round(PERIODS * 2 * math.pi / OMEGA / h)
    energy = BondEnergy(BOND)
    for n in range(steps):
        t0, t1 = n * h, (n + 1) * h
        f0, f1, v0, v1 = effort(t0), effort(t1), flow(t0), flow(t1)
        f_held = 0.5 * (f0 + f1) if held_effort is None else held_effort(t0, t1)
        v_held = 0.5 * (v0 + v1) if held_flow is None else held_flow(t0, t1)
        energy.add(h, f0, f1, v0, v1, f_held, v_held)
    return energy


def test_a_steady_bond_carries_effort_times_flow_and_no_dynamics():
    energy = _energy(lambda t: 3.0, lambda t: -2.0, steps=50)
    assert energy.steps == 50 and energy.duration == pytest.approx(50 * H)
    assert energy.net == pytest.approx(-6.0 * 50 * H)
    assert energy.oscillating_power == pytest.approx(0.0, abs=1e-12)
    assert energy.quiet and not energy.judged and energy.relative_error == 0.0
    assert energy.defects == pytest.approx((0.0, 0.0), abs=1e-15)


@pytest.mark.parametrize("phase", [0.0, 0.7, math.pi / 2])
def test_oscillating_power_is_the_product_of_the_rms_of_the_oscillating_parts(phase):
    """F = 40 + 3 sin wt, v = -0.5 + 2 sin(wt + phase) over whole periods: rms(F') rms(v') = 3 x 2 / 2
    whatever the means and the phase; the energy through the bond is T (40 (-0.5) + 3 cos(phase))."""
    energy = _energy(
        lambda t: 40.0 + 3.0 * math.sin(OMEGA * t), lambda t: -0.5 + 2.0 * math.sin(OMEGA * t + phase)
    )
    T = energy.duration
    assert pytest.approx(PERIODS * 2 * math.pi / OMEGA) == T
    assert energy.oscillating_power == pytest.approx(3.0, rel=1e-3)
    assert energy.net == pytest.approx(T * (-20.0 + 3.0 * math.cos(phase)), rel=1e-3, abs=1e-3 * T)
    # held at their step means: no energy defect, a judged bond without error
    assert energy.judged and energy.relative_error == pytest.approx(0.0, abs=1e-12)
    report = energy.report()
    assert report["effort"] == "b.F" and report["flow"] == "a.v1"
    assert report["window_s"] == T and report["net_J"] == energy.net
    assert report["oscillating_power_W"] == energy.oscillating_power
    assert (report["effort_defect_J"], report["flow_defect_J"]) == energy.defects
    assert report["relative_error"] == energy.relative_error
    assert report["quiet"] is False and report["judged"] is True


@pytest.mark.parametrize("offset", [(0.0, 0.0), (25.0, -1.5)])
def test_holding_the_start_value_of_a_quadrature_bond_misplaces_omega_h_over_two(offset):
    """F = A sin wt held at its value at t_n (constant extrapolation) over each step, v = B cos wt:
    held - mean = -(h/2) F'(t_mid) + O(h^2), so the effort's defect is -(h/2) w A B T / 2 against
    the oscillating energy T A B / 2: a relative coupling error of w h / 2, the flow's defect 0.
    The mean parts of effort and flow do not change it (they are removed)."""
    f0, v0 = offset
    A, B = 3.0, 2.0
    effort = lambda t: f0 + A * math.sin(OMEGA * t)  # noqa: E731
    flow = lambda t: v0 + B * math.cos(OMEGA * t)  # noqa: E731
    energy = _energy(effort, flow, held_effort=lambda t0, t1: effort(t0))
    T = energy.duration
    effort_defect, flow_defect = energy.defects
    assert effort_defect == pytest.approx(-0.5 * H * OMEGA * A * B * T / 2, rel=0.02)
    assert flow_defect == pytest.approx(0.0, abs=1e-9)
    assert energy.relative_error == pytest.approx(OMEGA * H / 2, rel=0.02)
    # the same hold on the flow side puts the defect there: v(t_n) - mean = (h/2) w B sin(w t_mid)
    other = _energy(effort, flow, held_flow=lambda t0, t1: flow(t0))
    assert other.defects[0] == pytest.approx(0.0, abs=1e-9)
    assert other.defects[1] == pytest.approx(0.5 * H * OMEGA * A * B * T / 2, rel=0.02)
    assert other.relative_error == pytest.approx(OMEGA * H / 2, rel=0.02)


def test_a_constant_bias_of_a_held_value_is_a_mean_part_and_no_defect():
    """Held values off their step means by a constant (2 N, 0.3 m/s) misplace only the product of
    that bias with the other side's mean, a steady transfer the mean removal takes out."""
    effort = lambda t: 25.0 + 3.0 * math.sin(OMEGA * t)  # noqa: E731
    flow = lambda t: -1.5 + 2.0 * math.cos(OMEGA * t + 0.4)  # noqa: E731
    biased = _energy(
        effort,
        flow,
        held_effort=lambda t0, t1: 0.5 * (effort(t0) + effort(t1)) + 2.0,
        held_flow=lambda t0, t1: 0.5 * (flow(t0) + flow(t1)) + 0.3,
    )
    assert biased.defects == pytest.approx((0.0, 0.0), abs=1e-9)
    assert biased.force_hold == pytest.approx(2.0 * biased.duration)
    assert biased.velocity_hold == pytest.approx(0.3 * biased.duration)
    assert biased.judged and biased.relative_error == pytest.approx(0.0, abs=1e-9)


def test_turns_count_the_direction_changes_of_the_effort_through_plateaus():
    """A sinusoid over whole periods turns twice per period; a plateau between a rise and a fall
    is one turn (the direction before the plateau is remembered); a monotonic effort never turns."""
    energy = _energy(lambda t: math.sin(OMEGA * t), lambda t: math.cos(OMEGA * t))
    assert abs(energy.turns - 2 * PERIODS) <= 1
    samples = [0.0, 1.0, 2.0, 2.0, 2.0, 2.0, 1.0, 0.0, 0.0, 1.0]
    plateau = BondEnergy(BOND)
    for a, b in zip(samples, samples[1:], strict=False):
        plateau.add(H, a, b, 0.0, 0.0, 0.5 * (a + b), 0.0)
    assert plateau.turns == 2
    falling = BondEnergy(BOND)  # a fall and a rise: one turn, whatever the first direction
    for a, b in zip([2.0, 1.0, 0.0, 1.0], [1.0, 0.0, 1.0, 2.0], strict=True):
        falling.add(H, a, b, 0.0, 0.0, 0.5 * (a + b), 0.0)
    assert falling.turns == 1
    rising = _energy(lambda t: t, lambda t: math.cos(OMEGA * t))
    assert rising.turns == 0 and not rising.judged and not rising.quiet


def test_a_bond_below_the_quiet_power_is_not_judged():
    scale = math.sqrt(QUIET_POWER_W) / 10  # amplitudes whose rms product is 1/200 of the limit
    energy = _energy(
        lambda t: scale * math.sin(OMEGA * t),
        lambda t: scale * math.cos(OMEGA * t),
        held_effort=lambda t0, t1: 0.0,
    )
    assert energy.oscillating_power < QUIET_POWER_W
    assert energy.quiet and not energy.judged and energy.relative_error == 0.0
    assert energy.turns >= MIN_TURNS
    empty = BondEnergy(BOND)
    assert empty.oscillating_power == 0.0 and empty.defects == (0.0, 0.0)


def test_a_range_is_told_by_its_key():
    ranges = RangeMonitor({"b.F": Range("b.F", -10.0, 30.0)})
    assert ranges.bounds("b.F") == (-10.0, 30.0)
    assert ranges.bounds("a.v1") is None


def test_excursions_keep_the_worst_value_and_a_divergence_stops_the_run():
    ranges = RangeMonitor({"b.F": Range("b.F", -10.0, 30.0)})  # centre 10, half width 20
    ranges.check("b.F", 30.0, 0.1)
    ranges.check("a.v1", 1e9, 0.1)  # no range: not checked
    assert ranges.excursions == {}
    ranges.check("b.F", 35.0, 0.2)
    ranges.check("b.F", -20.0, 0.3)  # 30 from the centre: worse than 25
    ranges.check("b.F", 33.0, 0.4)  # milder: the worst stays
    excursion = ranges.excursions["b.F"]
    assert (excursion.worst, excursion.time) == (-20.0, 0.3)
    limit = 10.0 + DIVERGED_RANGES * 20.0
    ranges.check("b.F", limit, 0.5)  # exactly at the divergence limit: still an excursion
    with pytest.raises(DivergenceError, match=r"b\.F = 210\.5 at t = 0\.6 s"):
        ranges.check("b.F", limit + 0.5, 0.6)


def test_a_tie_with_the_worst_excursion_keeps_the_earlier_one():
    ranges = RangeMonitor({"b.F": Range("b.F", -10.0, 30.0)})  # centre 10
    ranges.check("b.F", 35.0, 0.2)
    ranges.check("b.F", -15.0, 0.3)  # 25 from the centre as well
    assert (ranges.excursions["b.F"].worst, ranges.excursions["b.F"].time) == (35.0, 0.2)


def test_a_divergence_tells_the_value_its_range_and_what_to_try():
    ranges = RangeMonitor({"b.F": Range("b.F", -10.0, 30.0)})  # centre 10, half width 20
    with pytest.raises(DivergenceError) as diverged:
        ranges.check("b.F", -500.0, 1.25)
    assert str(diverged.value) == (
        "b.F = -500 at t = 1.25 s is more than 10 times its physical range [-10, 30] away from its"
        " centre. The run has diverged: a coupling that goes unstable grows like this, try a smaller"
        " step (if it does not help, the parameters put the system outside what the model describes)"
    )


def test_the_verdict_names_every_range_left_and_is_complete_otherwise():
    ranges = RangeMonitor({"b.F": Range("b.F", -1.0, 1.0), "a.v1": Range("a.v1", 0.0, 2.0)})
    assert accuracy_verdict(None, ranges) == ("complete", None, None)
    assert accuracy_verdict(None, None) == ("complete", None, None)
    ranges.check("b.F", 2.5, 0.125)
    ranges.check("a.v1", -0.5, 0.25)
    status, reason, error = accuracy_verdict(None, ranges)
    assert status == "inaccurate" and error is None
    assert reason == (
        "a.v1 reached -0.5 at t = 0.25 s, outside its physical range [0, 2]; "
        "b.F reached 2.5 at t = 0.125 s, outside its physical range [-1, 1]"
    )


# --- the monitor of a system's bonds, on a coupling of known samples -------------------------

A, B, C = (SimpleNamespace(name=name) for name in "abc")


def _link(source, variable: str, dest, dest_variable: str, index: int) -> Link:
    return Link(
        f"{source.name}.{variable} -> {dest.name}.{dest_variable}",
        source,
        SimpleNamespace(name=variable, type="Real"),
        dest,
        SimpleNamespace(name=dest_variable),
        index,
    )


#: a's velocities v1, v2 feed b, b's forces F1, F2 feed a (two bonds); a.v3 feeds c only
LINKS = [
    _link(A, "v1", B, "u1", 0),
    _link(A, "v2", B, "u2", 1),
    _link(A, "v3", C, "u", 2),
    _link(B, "F1", A, "f1", 3),
    _link(B, "F2", A, "f2", 4),
]
EXACT, HELD_AT_START = PowerBond("b.F1", "a.v1"), PowerBond("b.F2", "a.v2")
QUARTER = math.pi / 2  # the samples swing with a period of four steps


def _monitor(
    bonds, steps: int, effort=lambda n: math.sin(QUARTER * n), window_start: int = 0, lag: float = 1.0
) -> EnergyMonitor:
    """The bonds monitored over ``steps`` steps from step 0 (those after ``window_start`` in the
    window): F1 = effort(n) held at its step mean (no coupling error), F2 = 2 effort(n) held at
    its value at the step's start (constant extrapolation; ``lag`` < 1: that share of the way
    from its mean to it), the velocities cos(n pi/2) and cos(n pi/2)/2 at their means.

    With the default effort, per swing of four steps the step means of F2 are 1, 1, -1, -1, its
    held values less those means -1, 1, 1, -1 (times ``lag``) and the flow's means 1/4, -1/4,
    -1/4, 1/4: an effort defect of -lag h per swing against an oscillating energy of 4 h x 1 x
    1/4 = h, a relative coupling error of ``lag``."""
    plans = {
        "a": SimpleNamespace(inputs=[LINKS[3], LINKS[4]], held=()),
        "b": SimpleNamespace(inputs=[LINKS[0], LINKS[1]], held=()),
        "c": SimpleNamespace(inputs=[LINKS[2]], held=()),
    }
    coupling = SimpleNamespace(links=LINKS, plan_of=plans, samples=deque(maxlen=3))
    monitor = EnergyMonitor(bonds, coupling, step=H, window_start=window_start)

    def sample(n: int) -> list[float]:
        return [math.cos(QUARTER * n), 0.5 * math.cos(QUARTER * n), 0.0, effort(n), 2.0 * effort(n)]

    coupling.samples.append((0, sample(0)))
    for n in range(1, steps + 1):
        before, after = sample(n - 1), sample(n)
        mean = [0.5 * (x + y) for x, y in zip(before, after, strict=True)]
        plans["a"].held = [mean[3], mean[4] + lag * (before[4] - mean[4])]
        plans["b"].held = [mean[0], mean[1]]
        coupling.samples.append((n, after))
        monitor.update(n)
    return monitor


def test_a_bond_is_monitored_only_where_its_effort_and_flow_feed_each_others_component():
    """b.F1 feeds a, whose a.v3 feeds c, not b: no bond; b.F1 and b.F2 both feed a: no bond;
    an unknown variable: no bond. Each is listed as missing, the bonds in their order."""
    one_way = PowerBond("b.F1", "a.v3")
    same_side = PowerBond("b.F1", "b.F2")
    unknown = PowerBond("b.F9", "a.v1")
    monitor = _monitor([one_way, EXACT, same_side, HELD_AT_START, unknown], steps=0)
    assert monitor.missing == [one_way, same_side, unknown]
    assert [e.bond for e in monitor.energies] == [EXACT, HELD_AT_START]


@pytest.mark.parametrize("bonds", [(EXACT, HELD_AT_START), (HELD_AT_START, EXACT)])
def test_the_worst_bond_is_the_one_with_the_larger_error_in_either_order(bonds):
    monitor = _monitor(list(bonds), steps=2 * MIN_WINDOW_STEPS)
    exact, held = sorted(monitor.energies, key=lambda e: e.bond is HELD_AT_START)
    assert exact.relative_error == pytest.approx(0.0, abs=1e-12)  # held at the step means
    assert held.relative_error == pytest.approx(1.0)  # see _monitor
    assert monitor.too_short() is None and monitor.worst() is held


def test_the_window_needs_eight_steps_and_a_whole_swing_of_each_effort():
    """Eight steps hold two swings (four steps each): judged; seven are too few steps; a ramp
    never turns however long: less than one oscillation."""
    assert MIN_WINDOW_STEPS == 8
    enough = _monitor([EXACT, HELD_AT_START], steps=MIN_WINDOW_STEPS)
    assert enough.window_steps == 8 and all(e.judged for e in enough.energies)
    assert enough.too_short() is None and enough.worst() is not None
    few = _monitor([EXACT, HELD_AT_START], steps=MIN_WINDOW_STEPS - 1)
    assert few.too_short() == (
        "the second half of the run has 7 communication steps, too few to estimate the coupling"
        " error (at least 8): run longer"
    )
    assert few.worst() is None
    ramp = _monitor([EXACT], steps=4 * MIN_WINDOW_STEPS, effort=float)
    assert ramp.too_short() == (
        "the second half of the run holds less than one oscillation of b.F1, too short to estimate"
        " the coupling error: run longer"
    )
    assert _monitor([], steps=0).too_short() is None  # no bond: nothing to judge
    # the steps up to the window's start (the first half of the run) are not counted
    late = _monitor([EXACT, HELD_AT_START], steps=3 + MIN_WINDOW_STEPS, window_start=3)
    assert late.window_steps == MIN_WINDOW_STEPS


def test_the_verdict_tells_the_error_over_its_limit_and_accepts_it_at_the_limit():
    monitor = _monitor([EXACT, HELD_AT_START], steps=2 * MIN_WINDOW_STEPS, lag=0.25)
    error = monitor.worst().relative_error
    assert error == pytest.approx(0.25)  # the lag (see _monitor)
    assert accuracy_verdict(monitor, None, tolerance=error) == ("complete", None, error)
    status, reason, figure = accuracy_verdict(monitor, None, tolerance=0.02)
    assert status == "inaccurate" and figure == error
    assert reason == (
        "estimated coupling error 25.0 % (limit 2 %): the held values of b.F2 x a.v2"
        " misplace that share of the energy the bond carries; use a smaller communication step"
    )


# --- on the toy system ------------------------------------------------------------------------


@pytest.fixture(scope="module")
def toy_system(toy_fmus, tmp_path_factory) -> Path:
    return toy.write_toy_ssp(tmp_path_factory.mktemp("toy_monitor"), toy_fmus)


def _run(directory: Path, ranges=(), bonds=(BOND,), stop_time=1.0, **options):
    system = load_system(directory)
    system.monitoring = Monitoring(list(bonds), {r.variable: r for r in ranges})
    return run(system, stop_time=stop_time, **options)


def test_the_toys_coupling_error_is_first_order_with_a_constant_hold(toy_system):
    """The coupling spring's force and the first mass's velocity are a power bond: with constant
    extrapolation its estimated error halves with the step; with linear it is far smaller."""
    errors = [
        _run(toy_system, step=h, extrapolation="constant", energy_tolerance=1.0).coupling_error
        for h in (2e-3, 1e-3)
    ]
    assert 1.7 < errors[0] / errors[1] < 2.3
    linear = _run(toy_system, step=1e-3, extrapolation="linear", energy_tolerance=1.0)
    assert linear.coupling_error < errors[1] / 10
    (bond,) = linear.energy
    assert bond["effort"] == "b.F" and bond["judged"] and bond["window_s"] == pytest.approx(0.5)
    strict = _run(toy_system, step=2e-3, extrapolation="constant", energy_tolerance=errors[0] / 2)
    assert strict.status == "inaccurate" and "estimated coupling error" in strict.message
    assert strict.coupling_error == pytest.approx(errors[0])


def test_a_bond_the_system_does_not_connect_is_not_monitored(toy_system):
    result = _run(toy_system, bonds=[PowerBond("b.F", "b.v2")], step=1e-3)
    assert result.energy == [] and result.coupling_error is None and result.status == "complete"


def test_a_window_without_a_whole_oscillation_is_too_short_to_judge(toy_system):
    """The toy swings at about 2.6 and 4.1 Hz: 0.1 s holds no whole swing, 6 steps too few steps."""
    short = _run(toy_system, step=1e-3, stop_time=0.1)
    assert short.status == "inaccurate" and "less than one oscillation of b.F" in short.message
    assert short.coupling_error is None
    few = _run(toy_system, step=1e-2, stop_time=0.12)
    assert few.status == "inaccurate" and "6 communication steps, too few" in few.message


def test_the_toys_force_is_checked_against_its_range_on_every_step(toy_system):
    """The coupling force kc (x2 - x1) starts at -20 N and swings up to about +19.5 N at 0.12 s:
    a range up to 15 N is left (an excursion, its worst value reported); one of -20 +- 1 N is left
    by more than ten half-widths within the first swing (a divergence, which stops the run)."""
    result = _run(toy_system, ranges=[Range("b.F", -21.0, 15.0)], step=1e-3)
    peak = int(np.argmax(result["b.F"]))
    assert result.status == "inaccurate"
    assert (
        f"b.F reached {result['b.F'][peak]:.6g} at t = {result.time[peak]:.6g} s, outside its physical"
        " range [-21, 15]" in result.message
    )
    with pytest.raises(DivergenceError, match=r"b\.F = -9\.") as diverged:
        _run(toy_system, ranges=[Range("b.F", -21.0, -19.0)], step=1e-3)
    assert 0.0 < diverged.value.partial_result.time[-1] < 0.119
    wide = _run(toy_system, ranges=[Range("b.F", -25.0, 25.0)], step=1e-3)
    assert wide.status == "complete"
