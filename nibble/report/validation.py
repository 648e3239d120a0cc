"""Measured, the thesis's model, ours with the ``thesis`` set and ours with ``f150``, side by side:
the 30 g / 70 mph integrated case (Ch. 6) and 28 g at 65-80 mph (Ch. 7), with the acceptance
figures of both sets (issue 11) each reported as met or missed."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..nvh import NIBBLE_THRESHOLD_DEG_S2, NibbleSummary
from ..studies import cases as studies
from .consistency import consistency_lines
from .figures import speed_figure

SETS = ("Thesis", "F150")
#: The thesis's integrated 30 g / 70 mph case (DESIGN sec. 7; Figs. 6.4-6.7): (low, high) of a range.
THESIS_30G_70MPH = {
    "Fx_hub [N]": ("fx_hub_n", (80.0, 100.0)),
    "Fz_hub [N]": ("fz_hub_n", (80.0, 100.0)),
    "tie-rod force [lbf]": ("tie_rod_force_lbf", (10.0, 15.0)),
    "SW acceleration [deg/s2]": ("sw_acc_deg_s2", (800.0, 800.0)),
    "rack displacement [m]": ("rack_m", (4e-5, 4e-5)),
}
WITHIN_30G = 0.35  # +-35 % of the thesis's value (issue 11)
FACTOR_28G = 1.5  # within a factor 1.5 of the thesis model at each speed
RMS_SW_LIMIT, RMS_TIE_ROD_LIMIT = 0.25, 0.35  # f150 against the measurements
CROSSING_RANGE_MPH = (62.0, 70.0)


def _mark(ok: bool) -> str:
    return "met" if ok else "**missed**"


def _value(s: NibbleSummary | None, attribute: str) -> float:
    return math.nan if s is None or not s.stable else float(getattr(s, attribute))


def rms_ln(model: Sequence[float], measured: Sequence[float]) -> float:
    """RMS over the speeds of ln(model / measured); NaN if a value is missing."""
    r = np.log(np.asarray(model, dtype=float) / np.asarray(measured, dtype=float))
    return float(np.sqrt(np.mean(r**2)))


def _number(x: float, fmt: str) -> str:
    return "unstable/failed" if not math.isfinite(x) else format(x, fmt)


def integrated_section(
    summaries: dict[str, NibbleSummary | None], figures: Sequence[str]
) -> tuple[str, list]:
    """Section 1 and the thesis set's acceptance items for it."""
    lines = [
        "## 1. Integrated model, 30 g at 70 mph (thesis Figs. 6.4-6.8)",
        "",
        "Each set with its imbalance where it puts it (thesis: tread ring; f150: rim). The thesis"
        f" set must be within +-{WITHIN_30G * 100:.0f} % of the thesis's value (middle of its range).",
        "",
        "| first-order amplitude | thesis model | ours, thesis set | within +-35 % | ours, f150 set |",
        "|---|---|---|---|---|",
    ]
    acceptance = []
    for label, (attribute, (low, high)) in THESIS_30G_70MPH.items():
        thesis_value = 0.5 * (low + high)
        ours = _value(summaries["Thesis"], attribute)
        ok = math.isfinite(ours) and abs(ours / thesis_value - 1.0) <= WITHIN_30G
        acceptance.append((f"thesis set, 30 g / 70 mph, {label} within +-35 %", ok, f"{ours:.3g}"))
        fmt = ".1e" if attribute == "rack_m" else ".1f"
        shown = f"{low:g}" if low == high else f"{low:g}-{high:g}"
        lines.append(
            f"| {label} | {shown} | {_number(ours, fmt)} ({ours / thesis_value:.2f}x) | {_mark(ok)}"
            f" | {_number(_value(summaries['F150'], attribute), fmt)} |"
        )
    lines += ["", "Time histories of the f150 run:", "", *[f"![{n}]({n})" for n in figures], ""]
    return "\n".join(lines), acceptance


@dataclass
class SpeedResults:
    speeds: tuple[float, ...]
    sw: dict[str, list[float]]  # per set
    tie_rod: dict[str, list[float]]


def speed_results(summaries: dict[str, list[NibbleSummary | None]]) -> SpeedResults:
    return SpeedResults(
        tuple(studies.THESIS_SPEEDS_MPH),
        {k: [_value(s, "sw_acc_deg_s2") for s in v] for k, v in summaries.items()},
        {k: [_value(s, "tie_rod_force_lbf") for s in v] for k, v in summaries.items()},
    )


def speed_section(r: SpeedResults, out: Path) -> tuple[str, list]:
    """Section 2: the table, the four curves and their tie-rod twin, RMS figures, acceptance."""
    measured_sw, thesis_sw = studies.MEASURED_SW_ACC, studies.THESIS_MODEL_SW_ACC
    measured_tr, thesis_tr = studies.MEASURED_TIE_ROD_LBF, studies.THESIS_MODEL_TIE_ROD_LBF
    for measured, thesis, ours, label, title, name, threshold in (
        (measured_sw, thesis_sw, r.sw, "first-order SW acc. [deg/s²]", "28 g: SW acceleration vs speed",
         "fig7_1_sw_acc_vs_speed.png", NIBBLE_THRESHOLD_DEG_S2),
        (measured_tr, thesis_tr, r.tie_rod, "first-order tie-rod force [lbf]", "28 g: tie-rod force vs speed",
         "fig7_5_tie_rod_vs_speed.png", None),
    ):  # fmt: skip
        figure = "7.1" if threshold else "7.5"
        curves = {
            f"measured (Fig. {figure})": (r.speeds, measured),
            "thesis model (Fig. 7.2)" if threshold else "thesis model (Fig. 7.6, ~half)": (r.speeds, thesis),
            "ours, thesis set": (r.speeds, ours["Thesis"]),
            "ours, f150 set": (r.speeds, ours["F150"]),
        }
        speed_figure(curves, label, title, out / name, threshold)
    rows = []
    for i, v in enumerate(r.speeds):
        rows.append(
            f"| {v:g} | {measured_sw[i]:.0f} | {thesis_sw[i]:.0f} | {_number(r.sw['Thesis'][i], '.0f')}"
            f" | {_number(r.sw['F150'][i], '.0f')} | {measured_tr[i]:.0f} | {thesis_tr[i]:.0f}"
            f" | {_number(r.tie_rod['Thesis'][i], '.1f')} | {_number(r.tie_rod['F150'][i], '.1f')} |"
        )
    rms = {
        "thesis model": (rms_ln(thesis_sw, measured_sw), rms_ln(thesis_tr, measured_tr)),
        "ours, thesis set": (rms_ln(r.sw["Thesis"], measured_sw), rms_ln(r.tie_rod["Thesis"], measured_tr)),
        "ours, f150 set": (rms_ln(r.sw["F150"], measured_sw), rms_ln(r.tie_rod["F150"], measured_tr)),
    }
    acceptance = _speed_acceptance(r, rms)
    lines = [
        "## 2. 28 g at 65, 70, 75 and 80 mph (thesis Figs. 7.1-7.6)",
        "",
        "First-order amplitudes over the second half of each run. Measured and thesis-model values are"
        " read off the thesis's figures (peaks).",
        "",
        "| speed [mph] | SW measured | SW thesis model | SW ours thesis | SW ours f150"
        " | tie rod measured [lbf] | thesis model | ours thesis | ours f150 |",
        "|---|---|---|---|---|---|---|---|---|",
        *rows,
        "",
        "RMS over the four speeds of ln(model / measured):",
        "",
        "| model | SW acceleration | tie-rod force |",
        "|---|---|---|",
        *[f"| {k} | {a:.2f} | {b:.2f} |" for k, (a, b) in rms.items()],
        "",
        f"f150 targets: SW <= {RMS_SW_LIMIT}, tie rod <= {RMS_TIE_ROD_LIMIT} (the tie rod is held out of"
        " the calibration).",
        "",
        *consistency_lines(r.sw["F150"], r.tie_rod["F150"]),
        "![SW acceleration vs speed](fig7_1_sw_acc_vs_speed.png)",
        "![tie-rod force vs speed](fig7_5_tie_rod_vs_speed.png)",
        "",
    ]
    return "\n".join(lines), acceptance


def _speed_acceptance(r: SpeedResults, rms: dict[str, tuple[float, float]]) -> list:
    thesis_sw, thesis_tr = studies.THESIS_MODEL_SW_ACC, studies.THESIS_MODEL_TIE_ROD_LBF
    items = []
    for i, v in enumerate(r.speeds):
        ratio = r.sw["Thesis"][i] / thesis_sw[i]
        ok = math.isfinite(ratio) and 1 / FACTOR_28G <= ratio <= FACTOR_28G
        items.append(
            (f"thesis set, 28 g, {v:g} mph: SW within 1.5x of the thesis model", ok, f"{ratio:.2f}x")
        )
    sw = np.asarray(r.sw["Thesis"])
    peak = r.speeds[int(np.nanargmax(sw))] if np.isfinite(sw).any() else math.nan
    items.append(("thesis set, 28 g: SW peak at 75 mph", peak == 75.0, f"peak at {peak:g} mph"))
    for i, v in enumerate(r.speeds):
        ratio = r.tie_rod["Thesis"][i] / thesis_tr[i]
        ok = math.isfinite(ratio) and 1 / FACTOR_28G <= ratio <= FACTOR_28G
        items.append(
            (f"thesis set, 28 g, {v:g} mph: tie rod within 1.5x of the thesis model", ok, f"{ratio:.2f}x")
        )
    sw_rms, tr_rms = rms["ours, f150 set"]
    items.append(("f150: RMS ln SW <= 0.25", sw_rms <= RMS_SW_LIMIT, f"{sw_rms:.3f}"))
    items.append(("f150: RMS ln tie rod <= 0.35 (held out)", tr_rms <= RMS_TIE_ROD_LIMIT, f"{tr_rms:.3f}"))
    f150 = np.asarray(r.sw["F150"])
    rising = bool(np.all(np.diff(f150) > 0))
    items.append(("f150: SW rises with speed over 65-80 mph", rising, " / ".join(f"{x:.0f}" for x in f150)))
    return items


def crossing_acceptance(crossing: float | None) -> tuple[str, bool, str]:
    low, high = CROSSING_RANGE_MPH
    ok = crossing is not None and low <= crossing <= high
    shown = "not crossed" if crossing is None else f"{crossing:.1f} mph"
    return (f"f150, 28 g: 400 deg/s2 first crossed between {low:g} and {high:g} mph", ok, shown)


def acceptance_section(items: Sequence[tuple[str, bool, str]]) -> str:
    missed = [i for i in items if not i[1]]
    lines = [
        "## Acceptance (issue 11), met or missed",
        "",
        f"{len(items) - len(missed)} of {len(items)} met. A missed figure is reported as missed; the"
        " reasons are in PHYSICS_NOTES.md (sections 1, 2.5, 6 and 7).",
        "",
        "| item | result | |",
        "|---|---|---|",
        *[f"| {name} | {value} | {_mark(ok)} |" for name, ok, value in items],
        "",
    ]
    return "\n".join(lines)
