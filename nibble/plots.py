"""One matplotlib set-up for every figure the product writes, and their atomic saving.

Figures are made without a display (the Agg backend) and saved through a temporary file, so a
reader never sees half a PNG and an interrupted run keeps the previous figure.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from .results_io import atomic_path

#: Style shared by all figures: light grid, small legends.
STYLE = {"axes.grid": True, "grid.alpha": 0.3, "legend.fontsize": 8, "figure.dpi": 100}


def pyplot() -> Any:
    """``matplotlib.pyplot`` on the Agg backend with the product's style."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plt.rcParams.update(STYLE)
    return plt


def save(fig: Any, path: Path, dpi: int = 120) -> None:
    """Save a figure (format from the suffix of ``path``) atomically, then close it."""
    path = Path(path)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=dpi, bbox_inches="tight", format=path.suffix.lstrip("."))
    import matplotlib.pyplot as plt

    plt.close(fig)


def stacked(
    path: Path,
    time: Any,
    panels: list[tuple[str, dict[str, Any]]],
    title: str,
    xlim: tuple[float, float] | None = None,
    height: float = 2.3,
    bands: dict[int, float] | None = None,
) -> None:
    """Time histories one above the other: each panel is ``(y label, {curve label: values})``;
    ``bands`` draws dotted lines at +-value on the panels it names (e.g. a threshold)."""
    plt = pyplot()
    fig, axes = plt.subplots(
        len(panels), 1, figsize=(8, 1.2 + height * len(panels)), sharex=True, squeeze=False
    )
    for k, (ax, (ylabel, curves)) in enumerate(zip(axes[:, 0], panels, strict=True)):
        for label, values in curves.items():
            ax.plot(time, values, label=label or None)
        if bands and k in bands:
            for sign in (1.0, -1.0):
                ax.axhline(sign * bands[k], color="k", ls=":", lw=0.8)
        ax.set_ylabel(ylabel)
        if len(curves) > 1:
            ax.legend(loc="upper right")
    axes[-1, 0].set_xlabel("time [s]")
    if xlim is not None:
        axes[-1, 0].set_xlim(*xlim)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    save(fig, path)


#: Points of each time history in a run's figure; samples of the SW acceleration its PSD reads at
#: most (the end of a long run).
RUN_PLOT_POINTS = 20_000
RUN_PSD_SAMPLES = 1 << 20


def run_figure(path: Path, summary: Any, rows: Any) -> None:
    """The figure of ``nibble run``: time histories of the exchanged quantities and the
    SW-acceleration PSD (Welch), from the run's summary (``nibble.nvh.NibbleSummary``) and its
    recorded summary variables (``nibble.recorded.SummaryRows``)."""
    import numpy as np

    from .nvh import NIBBLE_THRESHOLD_DEG_S2
    from .signals import power_spectrum

    time, columns, (psd_time, psd_acc) = rows.plot_data(RUN_PLOT_POINTS, summary.window_s[0], RUN_PSD_SAMPLES)
    plt = pyplot()
    fig, axes = plt.subplots(5, 1, figsize=(9, 12))
    axes[0].plot(time, columns["tire.Fx_hub"], label="Fx_hub")
    axes[0].plot(time, columns["tire.Fz_hub"] - np.mean(columns["tire.Fz_hub"]), label="Fz_hub - mean")
    axes[0].set_ylabel("hub force [N]")
    axes[1].plot(time, columns["suspension.F_tierod"], color="C2")
    axes[1].set_ylabel("tie-rod force [N]")
    axes[2].plot(time, columns["steering.y_rack"], color="C3")
    axes[2].set_ylabel("rack y [m]")
    axes[3].plot(time, np.degrees(columns["steering.sw_acc"]), color="C4")
    for sign in (1, -1):
        axes[3].axhline(sign * NIBBLE_THRESHOLD_DEG_S2, color="k", lw=0.8, ls="--")
    axes[3].set_ylabel("SW acc. [deg/s²]")
    axes[3].set_xlabel("time [s]")
    for ax in axes[:2]:
        if ax.get_legend_handles_labels()[0]:
            ax.legend(loc="upper right")
    f, psd = power_spectrum(psd_time, np.degrees(psd_acc))
    axes[4].semilogy(f, psd)
    axes[4].axvline(summary.wheel_order_hz, color="k", lw=0.8, ls=":", label="wheel order")
    axes[4].set_xlim(0, 40)
    axes[4].set_xlabel("frequency [Hz]")
    axes[4].set_ylabel("PSD [(deg/s²)²/Hz]")
    axes[4].legend()
    fig.tight_layout()
    save(fig, path)
