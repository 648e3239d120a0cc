"""What tells a finished run from a right one: the energy each power bond carries, as both sides
of each of its connections see it, and the physical ranges of the exchanged values.

**Energy of a connection, from both of its sides.** A power bond is a force (effort) produced by
one component and the velocity (flow) of the same point produced by the other, e.g.
``tire.Fx_hub`` and ``suspension.vx_hub``; each is one connection. Over a step the source of a
connection produces a trajectory (its mean over the step is taken from the samples at both
ends, the trapezoid) while the destination holds one value (FMI 2.0 CS). The energy the
connection carries into its destination is therefore computed twice: from the source's side
(source trajectory x the conjugate variable of the destination, e.g. the force the tire
produced x the velocity the suspension moved with) and from the destination's side (the held
value x the same conjugate). Their difference, the *energy defect* of the connection, is energy
the destination received or lost only because of the coupling; in a lightly damped system it is
what makes a coupling act as negative or positive damping (Sadjina et al., "Energy conservation
and power bonds in co-simulations", Proc. IMechE K 231, 2017). The two defects of a bond do not
cancel each other: each is an error in one unit's energy balance (their signed sum telescopes
to a boundary term for Gauss-Seidel with constant hold, which is why the bond's net residual
alone says nothing there).

The estimated coupling error of a bond is the larger defect over the *oscillating* energy the
bond carries (mean parts removed, so a static load passing energy back and forth does not hide
it): ``|defect| / (T rms(F') rms(v'))``, over the second half of the run (the steady state the
nibble metrics use). On the front corner at 28 g / 75 mph (Gauss-Seidel, constant hold) it is
0.5 / 2.2 / 4.3 / 8.5 / 17 / 40 / 83 % at 0.125 / 0.5 / 1 / 2 / 4 / 10 / 20 ms, where the
first-order tie-rod force differs from a 0.125 ms run by 0 / 1.1 / 2.6 / 5.1 / 9.6 / 37 / 52 %
(the SW acceleration by less): an upper estimate up to 4 ms, which keeps growing where the step
no longer resolves the wheel order and amplitudes go wrong in either direction. A bond whose
oscillating power is below `QUIET_POWER_W` carries no dynamics and is not judged (a run without
excitation has rounding noise there, not a coupling error).

**Ranges.** A declared physical range per variable (``nibble.system`` derives them from the
static wheel load: a hub or rack force beyond it means the tire leaves the road or slides,
outside what the model describes). A value outside its range makes the run *inaccurate*; a
value outside ten times the range about its centre is a divergence and stops the run.

Bonds and ranges come from the SSD (``master.ssp``, annotation ``org.nibble.master``), so the
master knows no unit.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

from .coupling import Coupling
from .errors import DivergenceError
from .plan import Plan
from .ssp import PowerBond, Range

#: Estimated coupling error (see the module docstring) above which a run is reported inaccurate.
DEFAULT_ENERGY_TOLERANCE = 0.05
#: How many range half-widths away from the centre of a range a value counts as diverged.
DIVERGED_RANGES = 10.0
#: Steps the judged window (the second half of the run) needs for the energies to say anything.
MIN_WINDOW_STEPS = 8
#: Direction changes of a bond's effort the window needs: two hold a swing there and back, over
#: which the energies are balanced (a shorter window sees part of a swing, not its energy).
MIN_TURNS = 2
#: Oscillating power [W] below which a bond carries no dynamics worth judging (SI units: 1 nW).
QUIET_POWER_W = 1e-9


@dataclass
class BondEnergy:
    """Energies of one bond over the window [J]; sums over steps of length ``h``."""

    bond: PowerBond
    steps: int = 0
    duration: float = 0.0  # T = steps * h
    force: float = 0.0  # h * sum of the effort's step mean
    velocity: float = 0.0  # h * sum of the flow's step mean
    force_squared: float = 0.0
    velocity_squared: float = 0.0
    net: float = 0.0  # h * sum(effort mean * flow mean): energy through the bond
    force_defect: float = 0.0  # h * sum((held effort - effort mean) * flow mean)
    velocity_defect: float = 0.0  # h * sum(effort mean * (held flow - flow mean))
    force_hold: float = 0.0  # h * sum(held effort - effort mean)
    velocity_hold: float = 0.0  # h * sum(held flow - flow mean)
    turns: int = 0  # direction changes of the effort's step mean (see MIN_TURNS)
    _last: tuple[float, float] | None = None  # previous effort mean and its change

    def add(self, h: float, f0: float, f1: float, v0: float, v1: float, f_held: float, v_held: float) -> None:
        f, v = 0.5 * (f0 + f1), 0.5 * (v0 + v1)
        df, dv = f_held - f, v_held - v
        self.steps += 1
        self.duration += h
        self.force += h * f
        self.velocity += h * v
        self.force_squared += h * f * f
        self.velocity_squared += h * v * v
        self.net += h * f * v
        self.force_defect += h * df * v
        self.velocity_defect += h * f * dv
        self.force_hold += h * df
        self.velocity_hold += h * dv
        if self._last is not None:
            change = f - self._last[0]
            if change * self._last[1] < 0.0:
                self.turns += 1
            self._last = (f, change if change != 0.0 else self._last[1])
        else:
            self._last = (f, 0.0)

    def _means(self) -> tuple[float, float]:
        return self.force / self.duration, self.velocity / self.duration

    @property
    def oscillating_power(self) -> float:
        """rms(F') rms(v') [W]: the power the bond's oscillating parts can carry (the scale)."""
        if self.duration <= 0.0:
            return 0.0
        f, v = self._means()
        var_f = max(self.force_squared / self.duration - f * f, 0.0)
        var_v = max(self.velocity_squared / self.duration - v * v, 0.0)
        return math.sqrt(var_f * var_v)

    @property
    def defects(self) -> tuple[float, float]:
        """Energy defects [J] of the effort and of the flow connection, mean parts removed."""
        if self.duration <= 0.0:
            return 0.0, 0.0
        f, v = self._means()
        return self.force_defect - v * self.force_hold, self.velocity_defect - f * self.velocity_hold

    @property
    def quiet(self) -> bool:
        return self.oscillating_power < QUIET_POWER_W

    @property
    def judged(self) -> bool:
        """A bond with dynamics whose window holds a whole oscillation of its effort."""
        return not self.quiet and self.turns >= MIN_TURNS

    @property
    def relative_error(self) -> float:
        """The larger energy defect over the oscillating energy (0 for a quiet bond)."""
        if self.quiet:
            return 0.0
        return max(map(abs, self.defects)) / (self.duration * self.oscillating_power)

    def report(self) -> dict[str, object]:
        force_defect, velocity_defect = self.defects
        return {
            "effort": self.bond.effort,
            "flow": self.bond.flow,
            "window_s": self.duration,
            "net_J": self.net,
            "oscillating_power_W": self.oscillating_power,
            "effort_defect_J": force_defect,
            "flow_defect_J": velocity_defect,
            "relative_error": self.relative_error,
            "quiet": self.quiet,
            "judged": self.judged,
        }


class EnergyMonitor:
    """Accumulates the energies of each bond whose two connections the system has."""

    def __init__(
        self, bonds: Sequence[PowerBond], coupling: Coupling, step: float, window_start: int
    ) -> None:
        links = coupling.links
        by_source = {f"{k.source.name}.{k.source_variable.name}": k for k in links if k.numeric}
        self.coupling = coupling
        self.step = step
        self.window_start = window_start
        self.window_steps = 0
        self.energies: list[BondEnergy] = []
        self.missing: list[PowerBond] = []
        self._where: list[tuple[BondEnergy, int, int, Plan, int, Plan, int]] = []
        for bond in bonds:
            effort, flow = by_source.get(bond.effort), by_source.get(bond.flow)
            # the effort must feed the flow's component and vice versa, or this is no bond
            if (
                effort is None
                or flow is None
                or effort.dest is not flow.source
                or flow.dest is not effort.source
            ):
                self.missing.append(bond)
                continue
            energy = BondEnergy(bond)
            self.energies.append(energy)
            effort_plan = coupling.plan_of[effort.dest.name]  # where each held value is
            flow_plan = coupling.plan_of[flow.dest.name]
            self._where.append(
                (
                    energy,
                    effort.index,
                    flow.index,
                    effort_plan,
                    [k is effort for k in effort_plan.inputs].index(True),
                    flow_plan,
                    [k is flow for k in flow_plan.inputs].index(True),
                )
            )

    def update(self, step_index: int) -> None:
        """After the samples at ``step_index`` are committed: add the step that ended there."""
        if step_index <= self.window_start:
            return
        self.window_steps += 1
        h = self.step
        samples = self.coupling.samples
        before, after = samples[-2][1], samples[-1][1]
        for energy, e, f, effort_plan, e_held, flow_plan, f_held in self._where:
            held_effort, held_flow = effort_plan.held[e_held], flow_plan.held[f_held]
            energy.add(h, before[e], after[e], before[f], after[f], held_effort, held_flow)

    def too_short(self) -> str | None:
        """Why the window cannot be judged (too few steps, less than one oscillation), or None."""
        if not self.energies:
            return None
        if self.window_steps < MIN_WINDOW_STEPS:
            return (
                f"the second half of the run has {self.window_steps} communication steps, too few to"
                f" estimate the coupling error (at least {MIN_WINDOW_STEPS}): run longer"
            )
        unjudged = [e for e in self.energies if not e.quiet and not e.judged]
        if unjudged:
            return (
                f"the second half of the run holds less than one oscillation of {unjudged[0].bond.effort},"
                " too short to estimate the coupling error: run longer"
            )
        return None

    def worst(self) -> BondEnergy | None:
        """The bond with the largest estimated error, or None (no bond, window too short)."""
        if self.too_short() is not None:
            return None
        return max(self.energies, key=lambda e: e.relative_error, default=None)


@dataclass
class RangeExcursion:
    range: Range
    worst: float
    time: float


@dataclass
class RangeMonitor:
    """Checks exchanged values against their physical ranges (see the module docstring)."""

    ranges: dict[str, Range]
    excursions: dict[str, RangeExcursion] = field(default_factory=dict)

    def bounds(self, key: str) -> tuple[float, float] | None:
        r = self.ranges.get(key)
        return None if r is None else (r.minimum, r.maximum)

    def check(self, key: str, value: float, time: float) -> None:
        r = self.ranges.get(key)
        if r is None or (r.minimum <= value <= r.maximum):
            return
        centre, half_width = r.centre_and_half_width()
        if abs(value - centre) > DIVERGED_RANGES * half_width:
            raise DivergenceError(
                f"{key} = {value:.6g} at t = {time:.9g} s is more than {DIVERGED_RANGES:g} times its physical"
                f" range [{r.minimum:g}, {r.maximum:g}] away from its centre. The run has diverged: a"
                " coupling that goes unstable grows like this, try a smaller step (if it does not help, the"
                " parameters put the system outside what the model describes)"
            )
        known = self.excursions.get(key)
        if known is None or abs(value - centre) > abs(known.worst - centre):
            self.excursions[key] = RangeExcursion(r, value, time)


def accuracy_verdict(
    energy: EnergyMonitor | None, ranges: RangeMonitor | None, tolerance: float = DEFAULT_ENERGY_TOLERANCE
) -> tuple[str, str | None, float | None]:
    """``(status, reason, coupling error)``: ``complete`` or ``inaccurate`` with why and the figure."""
    reasons = []
    worst = energy.worst() if energy is not None else None
    error = worst.relative_error if worst is not None else None
    short = energy.too_short() if energy is not None else None
    if short:
        reasons.append(short)
    if worst is not None and error > tolerance:
        reasons.append(
            f"estimated coupling error {100 * error:.1f} % (limit {100 * tolerance:g} %): the held values of"
            f" {worst.bond.effort} x {worst.bond.flow} misplace that share of the energy the bond carries;"
            " use a smaller communication step"
        )
    for key, excursion in sorted((ranges.excursions if ranges else {}).items()):
        r = excursion.range
        reasons.append(
            f"{key} reached {excursion.worst:.6g} at t = {excursion.time:.6g} s, outside its physical range"
            f" [{r.minimum:g}, {r.maximum:g}]"
        )
    if reasons:
        return "inaccurate", "; ".join(reasons), error
    return "complete", None, error
