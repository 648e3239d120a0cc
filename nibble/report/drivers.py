"""What drives the tie-rod force (thesis Figs. 6.10-6.11), and each departure of f150 from the
thesis with its measured effect (each taken out of f150 on its own)."""

from __future__ import annotations

import dataclasses
import math

from ..defaults import IMBALANCE_G
from ..nvh import NibbleSummary
from ..studies import cases as studies
from .runs import Runner

#: Each thing f150 adds or changes against the thesis's model, and the values that take it out
#: again (the thesis's form). PARAMETER_SETS.md gives the sources.
DEPARTURES: tuple[tuple[str, dict[str, object]], ...] = (
    ("wheel assembly on the knuckle (App. C has none)", {"suspension.appendix_c_kinetic_energy": True}),
    ("Fy at the contact point (App. C: at the wheel centre)", {"suspension.appendix_c_lateral_force": True}),
    ("strut damper on its own axis (App. C: whole mount velocity)", {"suspension.appendix_c_damper": True}),
    ("transient slip, relaxation length 0.45 m", {"tire.relaxation_length": 0.0}),
    ("slip from the contact-point velocity (not toe only)", {"tire.toe_only_slip_angle": True}),
    ("aligning and turn-slip moment Mz_contact", {"tire.no_contact_moment": True}),
    ("imbalance as a rim weight (thesis: on the tread ring)",
     {"tire.counterbalance_mass": 0.0, "tire.imbalance_mass": 0.028}),
    ("stick-slip column friction (thesis: eq. 5.6 element)", {"steering.friction_model": 0}),
    ("K&C damping and pinion radius (thesis: ADAMS column)",
     {"steering.Cd": 30.0, "steering.Cb2": 0.64, "steering.r_p": 7.23e-3}),
    ("C_alpha 60 kN/rad, the literature's low end (Table 3.1: 15 kN/rad)", {"tire.C_alpha": 15000.0}),
    ("tie rod Ktr 1.53 MN/m from the K&C rig (Table 4.2: 650 kN/m)", {"suspension.Ktr": 650000.0}),
    ("hydraulic assist N 2.3 with a 5 ms lag (thesis: B 508 N/rad, no lag)",
     {"steering.B": 507.6, "steering.assist_time_constant": 0.0}),
)  # fmt: skip


def _pct(a: float, b: float) -> str:
    return "-" if not (math.isfinite(a) and math.isfinite(b)) or b == 0 else f"{100 * (a / b - 1):+.0f} %"


def _cells(s: NibbleSummary | None, base: NibbleSummary | None) -> str:
    if s is None:
        return "failed | - | - | -"
    if not s.stable:
        return f"unstable (growth x{s.growth:.2f}) | - | - | -"
    b_sw = base.sw_acc_deg_s2 if base else math.nan
    b_tr = base.tie_rod_force_lbf if base else math.nan
    return (
        f"{s.sw_acc_deg_s2:.0f} | {_pct(s.sw_acc_deg_s2, b_sw)} | {s.tie_rod_force_lbf:.1f}"
        f" | {_pct(s.tie_rod_force_lbf, b_tr)}"
    )


def departures_section(runner: Runner, speed_mph: float = 70.0, imbalance_g: float = IMBALANCE_G) -> str:
    cases = [runner.case("F150", speed_mph, imbalance_g)]
    for _, overrides in DEPARTURES:
        extra = dict(overrides)
        if "tire.imbalance_mass" in extra:  # the case's imbalance goes on the ring, not the rim
            extra["tire.imbalance_mass"] = imbalance_g * 1e-3
        case = runner.case("F150", speed_mph, imbalance_g)
        cases.append(dataclasses.replace(case, extra=tuple(sorted({**dict(case.extra), **extra}.items()))))
    base, *each = runner.summaries(cases, "departures")
    rows = [
        f"| {label} | {', '.join(f'`{k}`={v}' for k, v in overrides.items())} | {_cells(s, base)} |"
        for (label, overrides), s in zip(DEPARTURES, each, strict=True)
    ]
    return "\n".join(
        [
            f"## 3. Departures from the thesis, measured effects ({imbalance_g:g} g, {speed_mph:g} mph)",
            "",
            "Each row takes one item out of f150 again (back to the thesis's form) and nothing else;"
            f" f150 itself: {_cells(base, base).split(' | ')[0]} deg/s2,"
            f" {base.tie_rod_force_lbf if base else math.nan:.1f} lbf. Sources: PARAMETER_SETS.md.",
            "",
            "| item of f150 | taken out with | SW acc. [deg/s2] | change | tie rod [lbf] | change |",
            "|---|---|---|---|---|---|",
            *rows,
            "",
        ]
    )


def drivers_section(runner: Runner, speed_mph: float = 70.0, imbalance_g: float = 30.0) -> str:
    """Toe locked, Fx only, Fz only at 30 g / 70 mph, for both sets (variants of the system only)."""
    lines = [
        f"## 4. What drives the tie-rod force (Figs. 6.10-6.11), {imbalance_g:g} g at {speed_mph:g} mph",
        "",
        "Variants change the system description only: `suspension.lock_toe = true`, or the connection of"
        " one hub force replaced by a held value (Fz_hub at the static load, or Fx_hub at 0).",
        "",
    ]
    for name in ("Thesis", "F150"):
        system = runner.system.with_parameter_set(name)
        case = runner.case(name, speed_mph, imbalance_g)
        free, locked = runner.summaries(
            [case, dataclasses.replace(case, extra=(*case.extra, ("suspension.lock_toe", True)))]
        )
        fz_static = float(system.parameters["suspension.Fz_static"].value)
        fx_only = studies.summarize(
            studies.run_case(studies.hold_input(system, "suspension", "Fz_hub", fz_static), case)
        )
        fz_only = studies.summarize(
            studies.run_case(studies.hold_input(system, "suspension", "Fx_hub", 0.0), case)
        )
        rows = {
            "toe free": free,
            "toe locked": locked,
            "Fx only (Fz held)": fx_only,
            "Fz only (Fx held)": fz_only,
        }
        if any(s is None for s in rows.values()):
            lines += [f"{name} set: a run failed ({', '.join(k for k, v in rows.items() if v is None)}).", ""]
            continue
        toe = studies.relative(free.tie_rod_force_lbf, locked.tie_rod_force_lbf)
        direction = studies.relative(fx_only.tie_rod_force_lbf, fz_only.tie_rod_force_lbf)
        lines += [
            f"**{name} set**",
            "",
            studies.amplitude_table(rows),
            "",
            f"- toe free / toe locked tie-rod force: **{toe}** (thesis: at least 10)",
            f"- Fx-only / Fz-only tie-rod force: **{direction}**"
            " (thesis: T1H drives the tie rod far more than R1H)",
            "",
        ]
    return "\n".join(lines)
