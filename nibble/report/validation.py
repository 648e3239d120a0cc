"""Measured, the thesis's model, ours with the ``thesis`` set and ours with ``f150``, side by side:
the 30 g / 70 mph integrated case (Ch. 6) and 28 g at 65-80 mph (Ch. 7), with the acceptance
figures of both sets each reported as met or missed. The thesis's figures are read as bands (the
axis-tick interval a trace's peak lies in) where the acceptance asks for a band."""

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
#: The thesis's integrated 30 g / 70 mph case (Figs. 6.4-6.7): (low, high) of a range.
THESIS_30G_70MPH = {
    "Fx_hub [N]": ("fx_hub_n", (80.0, 100.0)),
    "Fz_hub [N]": ("fz_hub_n", (80.0, 100.0)),
    "tie-rod force [lbf]": ("tie_rod_force_lbf", (10.0, 15.0)),
    "SW acceleration [deg/s2]": ("sw_acc_deg_s2", (800.0, 800.0)),
    "rack displacement [m]": ("rack_m", (4e-5, 4e-5)),
}
WITHIN_30G = 0.35  # +-35 % of the middle of the thesis's range; the tie rod: inside the range itself
RMS_SW_LIMIT = 0.25  # f150 against the measured SW at the four speeds
SW_PER_TIE_ROD_LIMIT = 25.0  # deg/s2 per lbf at 70 and 75 mph: Figs. 7.1/7.5 at their most generous
IN_BANDS_NEEDED = 3  # of the four speeds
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
        " set must be inside the thesis's range where it gives one (Fx, Fz: within"
        f" +-{WITHIN_30G * 100:.0f} % of its middle; tie rod: inside 10-15 lbf) and within"
        f" +-{WITHIN_30G * 100:.0f} % of its value otherwise.",
        "",
        "| first-order amplitude | thesis model | ours, thesis set | accepted | ours, f150 set |",
        "|---|---|---|---|---|",
    ]
    acceptance = []
    for label, (attribute, (low, high)) in THESIS_30G_70MPH.items():
        thesis_value = 0.5 * (low + high)
        ours = _value(summaries["Thesis"], attribute)
        if attribute == "tie_rod_force_lbf":  # Fig. 6.6's 10-15 lbf: inside it
            ok = math.isfinite(ours) and low <= ours <= high
            test = f"within {low:g}-{high:g}"
        else:
            ok = math.isfinite(ours) and abs(ours / thesis_value - 1.0) <= WITHIN_30G
            test = "within +-35 %"
        acceptance.append((f"thesis set, 30 g / 70 mph, {label} {test}", ok, f"{ours:.3g}"))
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
    measured_sw_bands = ("-400..300", "+-500", "+-500", "-600..800")  # Fig. 7.1's axis reach
    sw_bands, tr_bands = studies.THESIS_MODEL_SW_BANDS, studies.MEASURED_TIE_ROD_BANDS_LBF
    rows = []
    for i, v in enumerate(r.speeds):
        rows.append(
            f"| {v:g} | {measured_sw[i]:.0f} ({measured_sw_bands[i]}) | {_band(sw_bands[i])}"
            f" | {_number(r.sw['Thesis'][i], '.0f')} | {_number(r.sw['F150'][i], '.0f')}"
            f" | {_band(tr_bands[i])} | {_number(r.tie_rod['Thesis'][i], '.1f')}"
            f" | {_number(r.tie_rod['F150'][i], '.1f')}"
            f" | {_number(r.sw['F150'][i] / r.tie_rod['F150'][i], '.1f')} |"
        )
    rms = {
        "ours, thesis set": rms_ln(r.sw["Thesis"], measured_sw),
        "ours, f150 set": rms_ln(r.sw["F150"], measured_sw),
    }
    acceptance = _speed_acceptance(r, rms["ours, f150 set"])
    lines = [
        "## 2. 28 g at 65, 70, 75 and 80 mph (thesis Figs. 7.1-7.6)",
        "",
        "First-order amplitudes over the second half of each run. The thesis's figures are read as"
        " the level a trace reaches (Fig. 7.1, with its axis's reach) or as the axis-tick interval"
        " its peak lies in (Figs. 7.2 and 7.5). Road (measured) SW per lbf of tie rod:"
        f" {' / '.join(f'{a / b:.1f}' for a, b in zip(measured_sw, measured_tr, strict=True))}"
        " deg/s2/lbf.",
        "",
        "| speed [mph] | SW measured (Fig. 7.1) | SW thesis model (Fig. 7.2) | SW ours thesis | SW ours f150"
        " | tie rod measured (Fig. 7.5) [lbf] | ours thesis | ours f150 | f150 SW / tie rod |",
        "|---|---|---|---|---|---|---|---|---|",
        *rows,
        "",
        "RMS over the four speeds of ln(model / measured SW): "
        + ", ".join(f"{k} {v:.2f}" for k, v in rms.items())
        + f" (f150 target <= {RMS_SW_LIMIT}). The integrated corner is fitted to none of these"
        " numbers: the f150 steering and tie rod come from the truck's shaker, K&C and"
        " steering-alone road tests (the identification below).",
        "",
        *consistency_lines(r.sw["F150"], r.tie_rod["F150"], identified_boost_ratio()),
        "![SW acceleration vs speed](fig7_1_sw_acc_vs_speed.png)",
        "![tie-rod force vs speed](fig7_5_tie_rod_vs_speed.png)",
        "",
    ]
    return "\n".join(lines), acceptance


def _band(band: tuple[float, float]) -> str:
    return f"{band[0]:g}-{band[1]:g}"


def _inside(values: Sequence[float], bands: Sequence[tuple[float, float]]) -> int:
    return sum(1 for x, (lo, hi) in zip(values, bands, strict=True) if math.isfinite(x) and lo <= x <= hi)


def identified_boost_ratio() -> float:
    """The f150 steering's boost ratio from its declared defaults: N = B r_p / Ktbar."""
    from fmus.registry import declared_parameter

    def default(name: str) -> float:
        return float(declared_parameter("steering." + name).default)

    return default("B") * default("r_p") / default("Ktbar")


def _speed_acceptance(r: SpeedResults, f150_rms: float) -> list:
    items = []
    inside = _inside(r.sw["Thesis"], studies.THESIS_MODEL_SW_BANDS)
    items.append(
        (
            f"thesis set, 28 g: SW inside Fig. 7.2's bands at >= {IN_BANDS_NEEDED} of 4 speeds",
            inside >= IN_BANDS_NEEDED,
            f"{inside} of 4 ({' / '.join(_number(x, '.0f') for x in r.sw['Thesis'])})",
        )
    )
    sw = np.asarray(r.sw["Thesis"])
    peak = r.speeds[int(np.nanargmax(sw))] if np.isfinite(sw).any() else math.nan
    items.append(("thesis set, 28 g: SW peak at 75 mph", peak == 75.0, f"peak at {peak:g} mph"))
    items.append(("f150: RMS ln SW <= 0.25", f150_rms <= RMS_SW_LIMIT, f"{f150_rms:.3f}"))
    f150 = np.asarray(r.sw["F150"])
    rising = bool(np.all(np.diff(f150) > 0))
    items.append(("f150: SW rises with speed over 65-80 mph", rising, " / ".join(f"{x:.0f}" for x in f150)))
    inside = _inside(r.tie_rod["F150"], studies.MEASURED_TIE_ROD_BANDS_LBF)
    items.append(
        (
            f"f150: tie rod (held out) inside Fig. 7.5's bands at >= {IN_BANDS_NEEDED} of 4 speeds",
            inside >= IN_BANDS_NEEDED,
            f"{inside} of 4 ({' / '.join(_number(x, '.1f') for x in r.tie_rod['F150'])} lbf)",
        )
    )
    ratios = [r.sw["F150"][i] / r.tie_rod["F150"][i] for i, v in enumerate(r.speeds) if v in (70.0, 75.0)]
    items.append(
        (
            f"f150: SW per lbf of tie rod <= {SW_PER_TIE_ROD_LIMIT:g} deg/s2/lbf at 70 and 75 mph",
            all(math.isfinite(x) and x <= SW_PER_TIE_ROD_LIMIT for x in ratios),
            " / ".join(f"{x:.1f}" for x in ratios),
        )
    )
    return items


def crossing_acceptance(crossing: float | None) -> tuple[str, bool, str]:
    low, high = CROSSING_RANGE_MPH
    ok = crossing is not None and low <= crossing <= high
    shown = "not crossed" if crossing is None else f"{crossing:.1f} mph"
    return (f"f150, 28 g: 400 deg/s2 first crossed between {low:g} and {high:g} mph", ok, shown)


def identification_acceptance(record: dict | None) -> list:
    """The road fit's leave-one-speed-out check, from the identification's record (None: not run)."""
    label = "f150 road fit: each leave-one-speed-out prediction within |ln| <= 0.25"
    if record is None:
        return [(label, False, "not run: nibble calibrate --parameter-set f150 writes it")]
    errors = [r["ln_error"] for r in record["leave_one_speed_out"]]
    return [(label, all(abs(e) <= 0.25 for e in errors), " / ".join(f"{e:+.3f}" for e in errors))]


def acceptance_section(items: Sequence[tuple[str, bool, str]]) -> str:
    missed = [i for i in items if not i[1]]
    lines = [
        "## Acceptance, met or missed",
        "",
        f"{len(items) - len(missed)} of {len(items)} met. A missed figure is reported as missed; its"
        " reason is in the section that measures it (the f150 tie rod: sections 2 and 2b; the thesis"
        " set's 28 g response: section 2 and docs/DECISIONS.md).",
        "",
        "| item | result | |",
        "|---|---|---|",
        *[f"| {name} | {value} | {_mark(ok)} |" for name, ok, value in items],
        "",
    ]
    return "\n".join(lines)
