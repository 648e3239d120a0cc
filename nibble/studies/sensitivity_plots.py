"""Figures of the sensitivity study: PSD overlays per factor (thesis Figs. 7.7-7.10) and the tornado."""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from .. import plots
from .sensitivity_effects import effects, variant_of


def plot_psd_overlay(results: Mapping[str, Any], factor: str, label: str, path: Path) -> None:
    """PSD of the SW acceleration at each speed, low / nominal / high (thesis Figs. 7.7-7.10);
    ``label`` names the factor."""
    plt = plots.pyplot()
    speeds = results["speeds_mph"]
    rows = max(1, math.ceil(len(speeds) / 2))
    fig, axes = plt.subplots(rows, 2, figsize=(10, 1.5 + 2.6 * rows), sharex=True, sharey=True, squeeze=False)
    for ax in axes.flat[len(speeds) :]:
        ax.set_visible(False)
    curves = [
        ("low", variant_of(results, factor, "low"), "C0"),
        ("nominal", variant_of(results, "nominal", "nominal"), "k"),
        ("high", variant_of(results, factor, "high"), "C3"),
    ]
    for i, (ax, v) in enumerate(zip(axes.flat, speeds, strict=False)):
        for side, variant, colour in curves:
            psd = variant["psd"][i]
            if psd is None:
                continue
            level = 10.0 * np.log10(np.maximum(np.asarray(psd["sw_acc_psd"]), 1e-12))
            label = f"{side} (x{variant['scale']:g})" if side != "nominal" else side
            ax.plot(psd["frequency_hz"], level, color=colour, lw=1.0, label=label)
        ax.set_title(f"{v:g} mph", fontsize=9)
        ax.grid(alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel("frequency [Hz]")
    for ax in axes[:, 0]:
        ax.set_ylabel("PSD [dB re 1 (deg/s²)²/Hz]")
    axes.flat[0].legend(fontsize=8)
    fig.suptitle(f"SW acceleration PSD, {label} varied, {results['imbalance_g']:g} g", fontsize=10)
    plots.save(fig, path)


def plot_tornado(results: Mapping[str, Any], labels: Mapping[str, str], path: Path) -> None:
    """The change of the peak SW acceleration per factor (``labels``: factor -> its name)."""
    plt = plots.pyplot()
    ranked = effects(results)[::-1]  # largest on top
    fig, ax = plt.subplots(figsize=(8, 0.8 + 0.7 * len(ranked)))
    y = np.arange(len(ranked))
    low = [r["low_peak_change_pct"] for r in ranked]
    high = [r["high_peak_change_pct"] for r in ranked]
    ax.barh(y, low, color="C0", label="low")
    ax.barh(y, high, color="C3", alpha=0.7, label="high")
    names = [f"{labels.get(r['factor'], r['factor'])} +-{(1 - r['low_scale']) * 100:.0f} %" for r in ranked]
    ax.set_yticks(y, names, fontsize=8)
    ax.axvline(0, color="k", lw=0.8)
    ax.set_xlabel("change of the peak first-order SW acceleration over the speeds [%]")
    ax.set_title(f"Sensitivity, {results['imbalance_g']:g} g, {min(results['speeds_mph']):g}-"
                 f"{max(results['speeds_mph']):g} mph", fontsize=10)  # fmt: skip
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3, axis="x")
    plots.save(fig, path)
