"""Does the truck's road data agree with its own steering identification? A closed-form check
that uses no model of ours.

On the road the truck shows 12.5-17.5 deg/s2 of first-order SW acceleration per lbf of tie-rod
force (Fig. 7.1 over Fig. 7.5, 65-80 mph). Its steering was identified on the shaker (App. D):
eq. 5.6 gives the column's resonance for a tie-rod force amplitude, Table 5.1 the lumped inertia
Isw of wheel and column and the pinion radius r_p. Take the column as one degree of freedom: the
pinion's share of the rack force acts on the pinion radius and drives Isw, which has the
resonance f_n(F) of eq. 5.6. The SW acceleration per unit rack force at the wheel order f is then

    a / F = (r_p / Isw) / (1 + N) |r^2 / (1 - r^2)|,   r = f / f_n(F)   (undamped; Den Hartog,
                                                                         Mechanical Vibrations, ch. 2)

where N is the hydraulic assist's boost ratio: a quasi-static rack force splits between the
cylinder and the pinion as N : 1 (the assist pushes N times what the torsion bar's windup
passes), so the pinion carries 1 / (1 + N) of it. Above the resonance (r > 1), with any damping
ratio up to 0.5, the response is never below the mass line (r_p / Isw) / (1 + N): r^4 >= (r^2 -
1)^2 + (2 zeta r)^2 there. The rack's and pinion's own inertia (Mr r_p^2, Ip: 0.5 % of Isw) is
left out; it would lower the line by 0.5 %. Without an assist (N = 0) the road data and the
column disagree; the smallest N that reconciles them at a speed is line / road - 1.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache

from fmus.registry import declared_parameter

from ..defaults import lbf, mph
from ..studies import cases as studies


@dataclass(frozen=True)
class Column:
    """Table 5.1 and eq. 5.6 as the units declare them (their defaults: f150's K&C pinion radius)."""

    isw: float  # kg.m2, lumped inertia of wheel and column
    r_p: float  # m, pinion radius
    fn_zero_force: float  # Hz
    fn_softening: float  # 1/N
    fn_force_range: tuple[float, float]  # N, eq. 5.6's fitted range (Fig. 5.4)
    wheel_radius: float  # m, the tire's R (Table 3.2)


@lru_cache(maxsize=1)
def declared_column() -> Column:
    def default(key: str) -> float:
        return float(declared_parameter(key).default)

    s = "steering."
    return Column(
        default(s + "Isw"), default(s + "r_p"), default(s + "fn_zero_force"), default(s + "fn_softening"),
        (default(s + "fn_force_min"), default(s + "fn_force_max")), default("tire.R"),
    )  # fmt: skip


def mass_line(c: Column, boost_ratio: float = 0.0) -> float:
    """SW angular acceleration per lbf of rack force of a free column whose pinion carries
    1 / (1 + boost_ratio) of the rack force [deg/s2 per lbf]."""
    return math.degrees(c.r_p * lbf / c.isw) / (1.0 + boost_ratio)


def column_response(c: Column, frequency_hz: float, resonance_hz: float, damping_ratio: float = 0.0) -> float:
    """SW acceleration per lbf of rack force of the one-degree-of-freedom column [deg/s2 per lbf]
    (infinite at an undamped resonance)."""
    r = frequency_hz / resonance_hz
    denominator = math.hypot(1.0 - r * r, 2.0 * damping_ratio * r)
    return math.inf if denominator == 0.0 else mass_line(c) * r * r / denominator


def eq56_resonance_hz(c: Column, tie_rod_lbf: float) -> float:
    """Eq. 5.6 at the force clamped to its fitted range (as the steering unit evaluates it)."""
    force = min(max(tie_rod_lbf * lbf, c.fn_force_range[0]), c.fn_force_range[1])
    return c.fn_zero_force * math.exp(-c.fn_softening * force)


def wheel_order_hz(c: Column, speed_mph: float) -> float:
    return speed_mph * mph / (2.0 * math.pi * c.wheel_radius)


def consistency_lines(
    ours_sw: Sequence[float], ours_tie_rod: Sequence[float], boost_ratio: float
) -> list[str]:
    """The check as a table beside the f150 model's SW per tie rod, with the assist share that
    reconciles the road and the column, and the f150 set's identified ``boost_ratio``."""
    c = declared_column()
    rows, road, above = [], [], []
    for i, v in enumerate(studies.THESIS_SPEEDS_MPH):
        sw, tr = studies.MEASURED_SW_ACC[i], studies.MEASURED_TIE_ROD_LBF[i]
        f, fn = wheel_order_hz(c, v), eq56_resonance_hz(c, tr)
        column = column_response(c, f, fn)
        road.append(sw / tr)
        if f > fn * 1.05:
            above.append(i)
        needed = f"{mass_line(c) / road[i] - 1.0:.2f}" if i in above else "-"
        rows.append(
            f"| {v:g} | {sw / tr:.1f} | {f:.2f} | {fn:.2f} | "
            + ("resonant" if column > 1e3 else f"{column:.0f}")
            + f" | {needed} | {ours_sw[i] / ours_tie_rod[i]:.1f} |"
        )
    line = mass_line(c)
    needed = [line / road[i] - 1.0 for i in above]
    speeds = ", ".join(f"{studies.THESIS_SPEEDS_MPH[i]:g}" for i in above)
    return [
        "Is the truck's road ratio of SW acceleration to tie-rod force consistent with its own steering"
        " data? A closed form that uses no model of ours (`nibble/report/consistency.py`): the column as"
        f" one degree of freedom, the SW inertia Isw {c.isw:g} kg.m2 driven through the pinion (r_p"
        f" {c.r_p * 1e3:g} mm, Table 5.1) by the pinion's share of the rack force, with its eq. 5.6"
        " resonance for the measured tie-rod force (clamped to the fit's 5-30 lbf). Assumption: a"
        " quasi-static split of the rack force, 1 / (1 + N) on the pinion for a boost ratio N. Above"
        f" its resonance such a column gives at least the mass line r_p / (Isw (1 + N)) = {line:.1f} /"
        " (1 + N) deg/s2 per lbf.",
        "",
        "| speed [mph] | road: SW / tie rod [deg/s2/lbf] | wheel order [Hz] | eq. 5.6 column [Hz]"
        " | column, N = 0, undamped [deg/s2/lbf] | smallest N that fits | ours f150 |",
        "|---|---|---|---|---|---|---|",
        *rows,
        "",
        (
            f"Where the column sits below the wheel order ({speeds} mph), a column whose pinion carries"
            f" the whole rack force allows no less than {line:.1f} deg/s2/lbf; the road data give"
            f" {min(road[i] for i in above):.1f}-{max(road[i] for i in above):.1f}. An assist that takes"
            f" N = {min(needed):.2f}-{max(needed):.2f} times the pinion's share reconciles them. The f150"
            f" set's boost ratio, identified on the steering unit under the measured tie-rod force (with"
            f" its lag, damping and the column's own dynamics), is N = {boost_ratio:.2f}: above that lower"
            f" bound, so the truck's road ratio and its steering agree once the assist is in; the model's"
            f" own ratio is in the last column."
            if above
            else "The column is at or above the wheel order at every speed: no bound follows."
        ),
        "",
    ]
