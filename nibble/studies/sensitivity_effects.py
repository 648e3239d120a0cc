"""The effects of the sensitivity study's factors, read off its results (what
:func:`nibble.studies.sensitivity.run_sensitivity` returns): the text and the figures use them."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np


def variant_of(results: Mapping[str, Any], factor: str, side: str) -> Mapping[str, Any]:
    return next(v for v in results["variants"] if v["factor"] == factor and v["side"] == side)


def effects(results: Mapping[str, Any]) -> list[dict[str, Any]]:
    """Per factor: % change of the peak (max over speeds) SW acceleration for low and high, the
    % change at each speed, and the speed of the peak; sorted by the largest |peak change|."""
    speeds = results["speeds_mph"]
    base = np.asarray(variant_of(results, "nominal", "nominal")["sw_acc_deg_s2"])
    base_peak = float(np.nanmax(base))
    rows = []
    for factor in dict.fromkeys(v["factor"] for v in results["variants"] if v["factor"] != "nominal"):
        row: dict[str, Any] = {"factor": factor}
        for side in ("low", "high"):
            variant = variant_of(results, factor, side)
            values = np.asarray(variant["sw_acc_deg_s2"])
            row[f"{side}_scale"] = variant["scale"]
            row[f"{side}_peak_change_pct"] = 100.0 * (float(np.nanmax(values)) / base_peak - 1.0)
            row[f"{side}_change_pct"] = (100.0 * (values / base - 1.0)).tolist()
            row[f"{side}_peak_speed_mph"] = float(speeds[int(np.nanargmax(values))])
            row[f"{side}_sw_acc"] = values.tolist()
        row["max_peak_change_pct"] = max(abs(row["low_peak_change_pct"]), abs(row["high_peak_change_pct"]))
        per_speed = np.abs(np.asarray([row["low_change_pct"], row["high_change_pct"]])).max(axis=0)
        row["max_speed_change_pct"] = float(np.nanmax(per_speed))
        row["speed_of_max_change_mph"] = float(speeds[int(np.nanargmax(per_speed))])
        rows.append(row)
    rows.sort(key=lambda r: -r["max_peak_change_pct"])
    return rows
