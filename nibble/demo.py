"""The default case of ``make demo``.

Until the co-simulation master exists, the default case is the stand-alone steering case of
thesis Fig. 5.11: a 15 lbf sinusoidal tie-rod force at 13.8 Hz (the wheel-order frequency at
75 mph) on the rack, run through the built ``dist/Steering.fmu``.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .fmu_run import simulate_fmu
from .results_io import save_figure_atomic, write_columns_csv, write_text_atomic
from .signals import LBF, harmonic_amplitude, steady_window

REPO = Path(__file__).resolve().parent.parent
STEERING_FMU = REPO / "dist" / "Steering.fmu"

RACK_FORCE_AMPLITUDE_LBF = 15.0
FREQUENCY_HZ = 13.8
DURATION_S = 4.0
STEP_S = 1e-3


def run_steering_case(out_dir: Path) -> dict[str, float]:
    """Simulate the Fig. 5.11 case and write CSV, plot and summary into ``out_dir``."""
    amplitude = RACK_FORCE_AMPLITUDE_LBF * LBF
    result = simulate_fmu(
        STEERING_FMU,
        DURATION_S,
        STEP_S,
        inputs=lambda t: {"F_rack": amplitude * math.sin(2.0 * math.pi * FREQUENCY_HZ * t)},
        outputs=["y_rack", "vy_rack", "sw_angle", "sw_rate", "sw_acc"],
    )
    t = result["time"]
    window = steady_window(t, FREQUENCY_HZ, periods=10)
    summary = {
        "sw_acc_deg_s2": math.degrees(harmonic_amplitude(t[window], result["sw_acc"][window], FREQUENCY_HZ)),
        "sw_angle_deg": math.degrees(harmonic_amplitude(t[window], result["sw_angle"][window], FREQUENCY_HZ)),
        "y_rack_m": harmonic_amplitude(t[window], result["y_rack"][window], FREQUENCY_HZ),
    }
    force = amplitude * np.sin(2.0 * np.pi * FREQUENCY_HZ * t)
    write_columns_csv(
        out_dir / "steering_fig5_11.csv",
        {"time": t, "F_rack": force, **{k: v for k, v in result.items() if k != "time"}},
        header=f"Steering FMU stand-alone: F_rack = {RACK_FORCE_AMPLITUDE_LBF} lbf sine at {FREQUENCY_HZ} Hz",
    )
    _plot(out_dir / "steering_fig5_11.png", t, result)
    lines = [
        "# Stand-alone steering, thesis Fig. 5.11 case",
        "",
        f"F_rack = {RACK_FORCE_AMPLITUDE_LBF} lbf sine at {FREQUENCY_HZ} Hz, {DURATION_S} s"
        f" at {STEP_S * 1e3:g} ms, default parameters; first-harmonic amplitudes over the last 10 periods.",
        "",
        "| quantity | nibble | thesis (Fig. 5.11) |",
        "|---|---|---|",
        f"| SW acceleration [deg/s2] | {summary['sw_acc_deg_s2']:.0f} | ~1500 |",
        f"| SW angle [deg] | {summary['sw_angle_deg']:.3f} | ~0.15 |",
        f"| rack displacement [m] | {summary['y_rack_m']:.2e} | ~8e-5 |",
        "",
    ]
    write_text_atomic(out_dir / "steering_fig5_11.md", "\n".join(lines))
    return summary


def _plot(path: Path, t: np.ndarray, result: dict[str, np.ndarray]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
    axes[0].plot(t, np.degrees(result["sw_acc"]))
    axes[0].set_ylabel("SW acceleration [deg/s²]")
    axes[1].plot(t, np.degrees(result["sw_angle"]))
    axes[1].set_ylabel("SW angle [deg]")
    axes[2].plot(t, result["y_rack"])
    axes[2].set_ylabel("rack y [m]")
    axes[2].set_xlabel("time [s]")
    fig.suptitle(f"Steering FMU, {RACK_FORCE_AMPLITUDE_LBF} lbf tie-rod force at {FREQUENCY_HZ} Hz")
    save_figure_atomic(fig, path)
    plt.close(fig)


def run_default_case(out_dir: Path) -> int:
    if not STEERING_FMU.exists():
        print(f"{STEERING_FMU} is missing: run `nibble build` first")
        return 2
    summary = run_steering_case(out_dir)
    print("Stand-alone steering, 15 lbf at 13.8 Hz (thesis Fig. 5.11):")
    print(f"  SW acceleration  {summary['sw_acc_deg_s2']:8.0f} deg/s2   (thesis ~1500)")
    print(f"  SW angle         {summary['sw_angle_deg']:8.3f} deg      (thesis ~0.15)")
    print(f"  rack             {summary['y_rack_m']:8.2e} m        (thesis ~8e-5)")
    print(f"  written: {out_dir}/steering_fig5_11.csv, .png, .md")
    return 0
