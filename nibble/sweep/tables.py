"""Sweep results as a table (CSV), the threshold crossings and the markdown section of the report."""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from ..nvh import NIBBLE_THRESHOLD_DEG_S2
from ..results_io import write_columns_csv
from ..studies.cases import threshold_crossing

# Table columns written by `write_table`, taken from NibbleSummary.as_dict().
TABLE_COLUMNS = (
    "wheel_order_hz",
    "sw_acc_deg_s2",
    "tie_rod_force_lbf",
    "fx_hub_n",
    "fz_hub_n",
    "sw_angle_deg",
    "rack_m",
    "growth",
)


def table_rows(records: Sequence[dict[str, Any]]) -> list[dict[str, float]]:
    rows = []
    for record in records:
        labels = record["spec"]["labels"]
        row = {"speed_mph": float(labels["speed_mph"]), "imbalance_g": float(labels["imbalance_g"])}
        summary = record.get("summary") or {}
        for column in TABLE_COLUMNS:
            row[column] = float(summary.get(column, math.nan))
        # an unstable run (shimmy-like growth) has no nibble amplitude: NaN in the amplitude columns
        row["stable"] = float(bool(summary.get("stable", True))) if summary else math.nan
        if row["stable"] == 0.0:
            for column in TABLE_COLUMNS:
                if column not in ("wheel_order_hz", "growth"):
                    row[column] = math.nan
        row["exceeds_400_deg_s2"] = float(row["sw_acc_deg_s2"] > NIBBLE_THRESHOLD_DEG_S2)
        row["complete"] = float(record["status"] == "complete")
        row["inaccurate"] = float(record["status"] == "inaccurate")
        error = record.get("coupling_error")
        row["coupling_error"] = float(error) if error is not None else math.nan
        rows.append(row)
    return rows


def write_table(rows: Sequence[dict[str, float]], path: Path, header: str = "") -> None:
    columns = {name: [r[name] for r in rows] for name in rows[0]} if rows else {}
    write_columns_csv(path, columns, header)


def sweep_markdown(
    rows: Sequence[dict[str, float]], summary: Mapping[str, Any], image_prefix: str = ""
) -> str:
    duration, step, algorithm, runup = (summary[k] for k in ("duration_s", "step_s", "algorithm", "runup"))
    lines = [
        "# Speed x imbalance sweep",
        "",
        f"{summary['runs']} runs ({summary['computed']} computed, {summary['cached']} from the cache,"
        f" {summary.get('inaccurate', 0)} inaccurate, {summary['failed']} failed or diverged) in"
        f" {summary['wall_s']:.0f} s wall time"
        f" ({summary['compute_s']:.0f} s of simulation in this invocation; all runs together took"
        f" {summary.get('compute_s_all_runs', 0.0):.0f} s of worker time). Each grid run: {duration:g} s"
        f" at {step * 1e3:g} ms,"
        f" {algorithm}, the {summary.get('build', 'given')} build; first-order amplitudes over the second"
        " half of the run. Table: `sweep_table.csv`"
        " (`inaccurate` = 1: the run's monitor does not vouch for it, see `coupling_error`; `complete` = 0"
        " and no amplitudes: it failed or diverged).",
        "",
        "| imbalance [g] | 400 deg/s2 first crossed at [mph] | peak SW acc. [deg/s2] | at [mph] |",
        "|---|---|---|---|",
    ]
    unstable = [r for r in rows if r.get("stable") == 0.0]
    for g, v in summary["crossings_mph"].items():
        rs = [r for r in rows if r["imbalance_g"] == g and math.isfinite(r["sw_acc_deg_s2"])]
        peak = max(rs, key=lambda r: r["sw_acc_deg_s2"]) if rs else None
        if v is not None:
            crossing = f"{v:.1f}"
        elif rs and min(r["sw_acc_deg_s2"] for r in rs) > NIBBLE_THRESHOLD_DEG_S2:
            crossing = "above at every speed"
        elif rs and max(r["sw_acc_deg_s2"] for r in rs) <= NIBBLE_THRESHOLD_DEG_S2:
            crossing = "never reached"
        else:
            crossing = "not crossed from below"
        if peak is None:
            lines.append(f"| {g:g} | {crossing} | - | - |")
        else:
            lines.append(f"| {g:g} | {crossing} | {peak['sw_acc_deg_s2']:.0f} | {peak['speed_mph']:g} |")
    lines += [
        "",
        "Unstable (a shimmy-like growth, no nibble amplitude; blank in the table): "
        + (", ".join(f"{r['speed_mph']:g} mph / {r['imbalance_g']:g} g" for r in unstable) or "none")
        + ".",
        "",
        f"![SW acceleration vs speed]({image_prefix}sw_acc_vs_speed.png)",
        "",
    ]
    if runup is not None:
        lines += [
            f"Run-up: `tire.speed` ramped {runup[0]:g} -> {runup[1]:g} mph over {runup[2]:g} s at"
            f" {runup[3]:g} g (master `inputs=`), spectra of 1 s Hann windows:",
            "",
            f"![Campbell diagram]({image_prefix}campbell.png)",
            "",
        ]
    return "\n".join(lines)


def sweep_section(out_dir: Path, image_prefix: str = "sweep/") -> str:
    """The sweep section for results/REPORT.md, from ``out_dir/sweep.json``."""
    summary = json.loads((out_dir / "sweep.json").read_text())
    summary["crossings_mph"] = {float(k): v for k, v in summary["crossings_mph"].items()}
    text = sweep_markdown(summary["rows"], summary, image_prefix)
    return text.replace("# Speed x imbalance sweep", "## Speed x imbalance sweep (Dask)", 1)


def crossings(rows: Sequence[dict[str, float]], imbalances_g: Sequence[float]) -> dict[float, float | None]:
    """First speed at which each imbalance's SW acceleration rises through the threshold."""
    out = {}
    for g in imbalances_g:
        rs = sorted((r for r in rows if r["imbalance_g"] == g), key=lambda r: r["speed_mph"])
        out[g] = threshold_crossing(
            [r["speed_mph"] for r in rs], [r["sw_acc_deg_s2"] for r in rs], NIBBLE_THRESHOLD_DEG_S2
        )
    return out
