"""Where 400 deg/s2 is first crossed at 28 g (both sets), and the stability grid of f150:
every case of 40-90 mph x 0-36 g settles or is named unstable, never reported as nibble."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ..defaults import IMBALANCE_G
from ..nvh import NIBBLE_THRESHOLD_DEG_S2, NibbleSummary
from ..results_io import write_columns_csv
from ..studies import cases as studies
from .runs import Runner

STABILITY_IMBALANCES_G = (0.0, 12.0, 24.0, 36.0)


def _sw(s: NibbleSummary | None) -> float:
    return s.sw_acc_deg_s2 if s is not None and s.stable else math.nan


def threshold_section(runner: Runner, out: Path, quick: bool) -> tuple[str, float | None]:
    """Section 5; returns it and f150's crossing speed."""
    grid = [float(v) for v in np.arange(40.0, 90.01, 5.0 if quick else 2.5)]
    curves = {
        name: runner.summaries([runner.case(name, v, IMBALANCE_G) for v in grid], f"{name} {IMBALANCE_G:g} g")
        for name in ("Thesis", "F150")
    }
    columns: dict[str, list[float]] = {"speed_mph": grid}
    lines = ["## 5. Nibble threshold, 28 g", ""]
    crossings = {}
    for name, summaries in curves.items():
        sw = [_sw(s) for s in summaries]
        columns[f"sw_acc_deg_s2_{name.lower()}"] = sw
        columns[f"tie_rod_force_lbf_{name.lower()}"] = [
            s.tie_rod_force_lbf if s is not None and s.stable else math.nan for s in summaries
        ]
        crossing = studies.threshold_crossing(grid, sw, NIBBLE_THRESHOLD_DEG_S2)
        crossings[name] = crossing
        if crossing is not None:
            verdict = f"first rises through 400 deg/s2 at **{crossing:.1f} mph**"
        elif math.isfinite(sw[0]) and sw[0] >= NIBBLE_THRESHOLD_DEG_S2:
            verdict = f"is above 400 deg/s2 already at {grid[0]:.0f} mph"
        else:
            verdict = "does not rise through 400 deg/s2 over the sweep"
        peak = int(np.nanargmax(sw)) if np.isfinite(sw).any() else 0
        lines.append(
            f"- {name} set: SW acceleration {verdict}; peak {sw[peak]:.0f} deg/s2 at {grid[peak]:g} mph."
        )
    write_columns_csv(out / "speed_sweep_28g.csv", columns)
    lines += [
        "",
        f"Measured (Fig. 7.1): crossed between 65 and 70 mph. Sweep {grid[0]:g}-{grid[-1]:g} mph,"
        " `speed_sweep_28g.csv`.",
        "",
    ]
    return "\n".join(lines), crossings["F150"]


def stability_section(runner: Runner, quick: bool) -> tuple[str, tuple[str, bool, str]]:
    """Section 6 and its acceptance item."""
    speeds: Sequence[float] = (40.0, 60.0, 80.0, 90.0) if quick else tuple(np.arange(40.0, 90.01, 10.0))
    cases = [runner.case("F150", v, g) for g in STABILITY_IMBALANCES_G for v in speeds]
    summaries = runner.summaries(cases, "stability grid")
    table = {(c.speed_mph, c.imbalance_g): s for c, s in zip(cases, summaries, strict=True)}
    header = "| mph | " + " | ".join(f"{g:g} g" for g in STABILITY_IMBALANCES_G) + " |"
    rows = [header, "|---|" + "---|" * len(STABILITY_IMBALANCES_G)]
    for v in speeds:
        cells = []
        for g in STABILITY_IMBALANCES_G:
            s = table[(v, g)]
            if s is None:
                cells.append("failed")
            elif not s.stable:
                cells.append(f"**unstable** (x{s.growth:.2f})")
            else:
                cells.append(f"{s.sw_acc_deg_s2:.0f} / {s.tie_rod_force_lbf:.1f}")
        rows.append(f"| {v:g} | " + " | ".join(cells) + " |")
    unstable = [k for k, s in table.items() if s is not None and not s.stable]
    failed = [k for k, s in table.items() if s is None]
    growth = [s.growth for s in summaries if s is not None and s.stable and s.residual_deg_s2 > 1.0]
    verdict = (
        f"{len(table) - len(unstable) - len(failed)} settle, {len(unstable)} unstable"
        + (f" ({', '.join(f'{v:g} mph / {g:g} g' for v, g in unstable)})" if unstable else "")
        + f", {len(failed)} failed"
    )
    lines = [
        "## 6. Stability, f150: 40-90 mph x 0-36 g",
        "",
        "First-order SW acceleration [deg/s2] / tie-rod force [lbf] of each case that settles; a case"
        " whose non-wheel-order SW acceleration grows (a shimmy-like, self-excited oscillation,"
        " `nibble.nvh`) is named unstable instead. "
        + verdict
        + "."
        + (f" Growth of the settled cases: {min(growth):.3f}-{max(growth):.3f}." if growth else ""),
        "",
        *rows,
        "",
    ]
    item = ("f150: every case of 40-90 mph x 0-36 g settles or is named unstable", not failed, verdict)
    return "\n".join(lines), item
