"""The integrated f150 corner across the assist and the tie rod: does any pair that the truck's
K&C test allows give the road's SW acceleration and tie-rod force together?

The identification (nibble.studies.identification) fixes the boost ratio N on the steering alone
and the tie rod Ktr on the K&C rig; the integrated corner then predicts the road. This scan moves
the two away from their identified values, over the bounds of the road fit and from Table 4.2's
tie rod to above the identified one, with every other value of f150 held, and reports the 28 g
speed response with the K&C compliance that each tie rod gives at the identified assist.
"""

from __future__ import annotations

import math

import numpy as np

from ..defaults import IMBALANCE_G
from ..studies import cases as studies
from ..studies.identification import BOOST_RATIO
from ..studies.kc import MEASURED_DEG_PER_NM
from .runs import Runner

#: The boost ratios of the scan: the road fit's bounds and its result (nibble/parameter_sets.py).
SCAN_BOOST_RATIOS = (BOOST_RATIO.lower, 1.0, 2.3, BOOST_RATIO.upper)
#: The tie rods [N/m]: Table 4.2, half-way, the K&C-identified value, and stiffer.
SCAN_TIE_RODS = (6.5e5, 1.0e6, 1.53e6, 2.2e6)


def boost_gain(boost_ratio: float, steering: dict[str, float]) -> float:
    """B = N Ktbar / r_p [N/rad]: the assist carries N times the pinion's share of a slow rack force."""
    return boost_ratio * steering["Ktbar"] / steering["r_p"]


def _in_band(values: list[float], bands: tuple[tuple[float, float], ...]) -> int:
    return sum(1 for v, (lo, hi) in zip(values, bands, strict=True) if lo <= v <= hi)


def assist_scan_section(runner: Runner, steering: dict[str, float], kc_deg_per_nm: dict[float, float]) -> str:
    """Section: SW, tie rod and their ratio over (N, Ktr) at 28 g, 65-80 mph; ``kc_deg_per_nm``
    maps a tie rod to its K&C compliance at the identified assist (Fig. 5.10: 0.0031)."""
    speeds = studies.THESIS_SPEEDS_MPH
    grid = [(n, k) for n in SCAN_BOOST_RATIOS for k in SCAN_TIE_RODS]
    cases = [
        runner.case("F150", v, IMBALANCE_G, **{"steering.B": boost_gain(n, steering), "suspension.Ktr": k})
        for n, k in grid
        for v in speeds
    ]
    summaries = runner.summaries(cases, "assist x tie-rod scan")
    rows, best, fitting = [], (math.inf, None), []
    kc_ok = {k for k, c in kc_deg_per_nm.items() if abs(c / MEASURED_DEG_PER_NM - 1.0) <= 0.2}
    for i, (n, k) in enumerate(grid):
        chunk = summaries[i * len(speeds) : (i + 1) * len(speeds)]
        if any(s is None or not s.stable for s in chunk):
            rows.append(f"| {n:g} | {k / 1e6:.2f} | unstable or failed | | | |")
            continue
        sw = [s.sw_acc_deg_s2 for s in chunk]
        tr = [s.tie_rod_force_lbf for s in chunk]
        rms = float(np.sqrt(np.mean(np.log(np.array(sw) / studies.MEASURED_SW_ACC) ** 2)))
        if rms < best[0]:
            best = (rms, (n, k))
        if k in kc_ok and _in_band(tr, studies.MEASURED_TIE_ROD_BANDS_LBF) >= 3:
            fitting.append(f"N = {n:g} with Ktr = {k / 1e6:.2f} MN/m")
        rows.append(
            f"| {n:g} | {k / 1e6:.2f} | {' / '.join(f'{x:.0f}' for x in sw)} |"
            f" {' / '.join(f'{x:.1f}' for x in tr)} | {_in_band(tr, studies.MEASURED_TIE_ROD_BANDS_LBF)} of 4"
            f" | {rms:.2f} |"
        )
    kc = ", ".join(f"{k / 1e6:.2f} MN/m {kc_deg_per_nm[k]:.4f}" for k in SCAN_TIE_RODS if k in kc_deg_per_nm)
    rms, (n_best, k_best) = best if best[1] else (math.nan, (math.nan, math.nan))
    return "\n".join(
        [
            f"## 2b. The corner across the assist and the tie rod ({IMBALANCE_G:g} g, f150)",
            "",
            "Boost ratio N and tie-rod stiffness Ktr moved away from their identified values (2.3, 1.53"
            " MN/m), everything else f150. Tie-rod bands: Fig. 7.5's 10-20 lbf at 65 mph, 20-40 at"
            " 70-80.",
            "",
            "| N | Ktr [MN/m] | SW 65/70/75/80 [deg/s2] | tie rod 65/70/75/80 [lbf] | tie rod in band"
            " | RMS ln SW |",
            "|---|---|---|---|---|---|",
            *rows,
            "",
            f"K&C compliance of each tie rod at N = 2.3 [deg/N.m] (Fig. 5.10: 0.0031): {kc}.",
            "",
            f"Closest to the measured SW: N = {n_best:g}, Ktr = {k_best / 1e6:.2f} MN/m, RMS ln {rms:.2f}."
            f" Pairs whose tie rod keeps the K&C compliance within +-20 % of Fig. 5.10 and whose tie-rod"
            f" force is in Fig. 7.5's bands at 3 or more speeds: {'; '.join(fitting) or 'none'}.",
            "",
        ]
    )
