"""Stand-alone steering studies: resonance vs tie-rod force (Fig. 5.13) and the Fig. 5.11 case.

``run(out_dir)`` writes ``resonance_vs_force.png``, ``fig_5_11_case.png``,
``frequency_response.png`` and ``summary.md`` (our numbers beside the thesis's) and returns the
numbers. The helpers (:func:`sine_response`, :func:`frequency_sweep`) are
shared with the unit tests, which run them on a few frequencies only.
"""

from __future__ import annotations

import math
import os
import pathlib
from collections.abc import Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor

import numpy as np
from scipy.constants import lbf

from fmus.steering.equations import SteeringModel
from nibble import parameter_sets, plots
from nibble.results_io import write_text_atomic

from ..signals import parabolic_peak
from .simulate import simulate
from .steering_estimates import linear_modes, measured_resonance

#: Table 5.1's ADAMS column where the unit defaults (the F-150 set: K&C column, stick-slip model)
#: depart from it: the thesis set's steering less its column model and its reading of eq. 5.6's
#: input (the tie-rod force's static bias belongs to the road, not to the shaker or Table 5.1).
#: The Ch. 5 studies and their tests run on it; each names its friction model.
TABLE_5_1: dict[str, float | int] = {
    key.split(".", 1)[1]: setting.value
    for key, setting in parameter_sets.THESIS.items()
    if key.startswith("steering.")
    and key not in ("steering.friction_model", "steering.fn_force_measure", "steering.fn_force_bias")
}


def table_model(parameters: Mapping[str, object] | None = None) -> SteeringModel:
    """The steering with Table 5.1's ADAMS values and ``parameters`` on top."""
    return SteeringModel({**TABLE_5_1, **(parameters or {})})


#: Column-friction parameters of friction_model = 1 tuned to eq. 5.6 (see summary.md).
MODEL1_TUNED: dict[str, float | int] = {"friction_model": 1, "Kmesh2": 790.0, "fsc": 0.86}

#: Tie-rod force amplitudes of Fig. 5.13 [lbf].
FORCES_LBF = (5.0, 10.0, 15.0, 20.0, 25.0, 30.0)


def sine_response(
    parameters: Mapping[str, object] | None,
    amplitude: float,
    frequency: float,
    settle: float = 1.2,
    periods: int = 6,
    dt: float = 1e-3,
    keep: bool = False,
) -> dict[str, float | np.ndarray]:
    """Steady-state response to ``F_rack = amplitude sin(2 pi f t)`` from rest.

    Amplitudes are half the peak-to-peak value over the last ``periods`` whole periods after
    ``settle`` seconds. With ``friction_model = 0`` the amplitude estimator starts at
    ``amplitude`` (parameter ``F_rack_amplitude_start``) unless the caller sets it, so the
    settle time need only cover the mechanical transient. ``keep`` adds the time series.
    """
    params = dict(parameters or {})
    params.setdefault("F_rack_amplitude_start", amplitude)
    omega = 2.0 * math.pi * frequency
    n_settle = int(round(settle / dt))
    n_measure = int(round(periods / frequency / dt))
    names = ("sw_angle", "sw_acc", "y_rack", "sw_rate", "ay_rack", "f_column", "f_rack_housing")
    record = simulate(
        table_model(params),
        lambda t: {"F_rack": amplitude * math.sin(omega * t)},
        dt,
        (n_settle + n_measure) * dt,
        record=names,
        refresh_inputs=True,
    )
    result: dict[str, float | np.ndarray] = {}
    for k in names:
        tail = record[k][n_settle:]
        result[k] = 0.5 * float(tail.max() - tail.min())
    if keep:
        result["time"] = record.pop("time")
        result["series"] = record
    return result


def _response_task(args: tuple) -> dict[str, float]:
    parameters, amplitude, frequency, settle = args
    return sine_response(parameters, amplitude, frequency, settle=settle)


def frequency_sweep(
    parameters: Mapping[str, object] | None,
    amplitude: float,
    frequencies: Sequence[float],
    settle: float = 1.2,
    workers: int = 1,
) -> list[dict[str, float]]:
    """Steady-state responses at each frequency, each from rest (``workers`` processes)."""
    tasks = [(dict(parameters or {}), amplitude, float(f), settle) for f in frequencies]
    if workers <= 1:
        return [_response_task(task) for task in tasks]
    with ProcessPoolExecutor(max_workers=workers) as pool:
        return list(pool.map(_response_task, tasks))


def _timing(parameters: Mapping[str, object], steps: int = 2000) -> float:
    """Wall-clock microseconds per ``step(..., 1e-3)`` (+ outputs) of the plain model under a 15 lbf sine."""
    import time

    model = table_model({**parameters, "F_rack_amplitude_start": 15 * lbf})
    best = math.inf
    for _ in range(3):  # best of three: the machine is shared
        start = time.perf_counter()
        simulate(
            model, lambda t: {"F_rack": 15 * lbf * math.sin(2 * math.pi * 13.8 * t)}, 1e-3, steps * 1e-3, ()
        )
        best = min(best, (time.perf_counter() - start) / steps * 1e6)
    return best


def _resonance_curves(workers: int) -> dict[str, dict]:
    """Peak frequency and the sw_angle FRF for each force of Fig. 5.13.

    Model 0 and tuned model 1 on 0.2 Hz grids around eq. 5.6; model 1 with Table 5.1's fsc on a
    1-20 Hz grid (its resonance leaves the eq. 5.6 band) with a longer settle for the slow mode.
    """
    curves: dict[str, dict] = {}
    for label, parameters, span, settle in (
        ("model 0 (empirical)", {"friction_model": 0}, 2.0, 1.2),
        ("model 1 (stick-slip, tuned)", MODEL1_TUNED, 3.0, 1.2),
        ("model 1, Table 5.1 fsc = 0.452 N.m", {"friction_model": 1}, None, 3.0),
    ):
        rows = []
        for force_lbf in FORCES_LBF:
            target = measured_resonance(force_lbf)
            if span is None:
                frequencies = np.arange(1.0, 20.0 + 1e-9, 1.0)
            else:
                frequencies = np.round(np.arange(target - span, target + span + 1e-9, 0.2), 3)
            responses = frequency_sweep(parameters, force_lbf * lbf, frequencies, settle, workers=workers)
            angles = np.array([float(r["sw_angle"]) for r in responses])
            i_max = int(np.argmax(angles))
            rows.append(
                {
                    "force_lbf": force_lbf,
                    "measured_hz": target,
                    "peak_hz": parabolic_peak(frequencies, angles),
                    "at_band_edge": i_max in (0, len(angles) - 1),
                    "frequencies": frequencies,
                    "sw_angle": angles,
                    "sw_acc_at_peak": float(responses[i_max]["sw_acc"]),
                }
            )
        curves[label] = {"parameters": dict(parameters), "rows": rows}
    return curves


def run(out_dir: pathlib.Path) -> dict:
    """Compute the steering acceptance numbers and figures into ``out_dir``."""
    plt = plots.pyplot()

    out_dir = pathlib.Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    workers = min(2, os.cpu_count() or 1)
    deg = 180.0 / math.pi

    # 1. Resonance vs tie-rod force (Fig. 5.13).
    curves = _resonance_curves(workers)
    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    forces = np.linspace(0.0, 30.0, 61)
    ax.plot(forces, [measured_resonance(f) for f in forces], "k-", label="measured, eq. 5.6")
    for (label, curve), marker in zip(curves.items(), ("o", "s", "x"), strict=True):
        rows = curve["rows"]
        ax.plot(
            [r["force_lbf"] for r in rows], [r["peak_hz"] for r in rows], marker, label=f"simulated, {label}"
        )
    ax.set_xlabel("tie-rod force amplitude (lbf)")
    ax.set_ylabel("resonant frequency (Hz)")
    ax.set_xlim(0, 32)
    ax.set_ylim(0, 22)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper right", fontsize=8)
    ax.set_title("Steering-wheel resonance vs tie-rod force (cf. thesis Fig. 5.13)")
    fig.tight_layout()
    plots.save(fig, out_dir / "resonance_vs_force.png")

    fig, axes = plt.subplots(1, 3, figsize=(15, 4.2), sharey=False)
    for ax, (label, curve) in zip(axes, curves.items(), strict=True):
        for row in curve["rows"]:
            ax.plot(
                row["frequencies"], np.asarray(row["sw_angle"]) * deg, label=f"{row['force_lbf']:.0f} lbf"
            )
        ax.set_xlabel("frequency (Hz)")
        ax.set_ylabel("steady-state SW angle amplitude (deg)")
        ax.set_title(label)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    plots.save(fig, out_dir / "frequency_response.png")

    # 2. Fig. 5.11 case: 15 lbf at 13.8 Hz.
    case = {}
    fig, axes = plt.subplots(2, 2, figsize=(10, 6.5))
    for label, parameters in (("model 0", {"friction_model": 0}), ("model 1 tuned", MODEL1_TUNED)):
        response = sine_response(parameters, 15 * lbf, 13.8, settle=2.0, keep=True)
        case[label] = {k: float(v) for k, v in response.items() if k not in ("time", "series")}
        time_axis = np.asarray(response["time"])
        series = response["series"]
        window = time_axis >= time_axis[-1] - 1.0
        t_plot = time_axis[window] - time_axis[window][0]
        for ax, key, scale, title in (
            (axes[0, 0], "sw_acc", deg, "SW angular acceleration (deg/s2)"),
            (axes[0, 1], "sw_angle", deg, "SW angular position (deg)"),
            (axes[1, 0], "y_rack", 1.0, "rack position (m)"),
            (axes[1, 1], "ay_rack", 1.0, "rack acceleration (m/s2)"),
        ):
            ax.plot(t_plot, series[key][window] * scale, label=label, lw=1)
            ax.set_title(title)
            ax.grid(True, alpha=0.3)
    for ax in axes[1]:
        ax.set_xlabel("time (s), last second of a 2.4 s run")
    axes[0, 0].legend()
    fig.suptitle("15 lbf tie-rod force at 13.8 Hz (cf. thesis Fig. 5.11)")
    fig.tight_layout()
    plots.save(fig, out_dir / "fig_5_11_case.png")

    # 3. Communication-step independence, linear modes, cost.
    halving = {}
    for label, parameters in (("model 0", {"friction_model": 0}), ("model 1 tuned", MODEL1_TUNED)):
        coarse = sine_response(parameters, 15 * lbf, 13.8, dt=1e-3)
        fine = sine_response(parameters, 15 * lbf, 13.8, dt=5e-4)
        halving[label] = float(fine["sw_acc"]) / float(coarse["sw_acc"]) - 1.0
    default_model = table_model()
    modes_451 = linear_modes(default_model, 451.0)
    modes_tuned = linear_modes(table_model(MODEL1_TUNED), float(MODEL1_TUNED["Kmesh2"]))
    timing = {
        label: _timing(parameters)
        for label, parameters in (("model 0", {"friction_model": 0}), ("model 1", MODEL1_TUNED))
    }

    results = {
        "resonance": {
            label: [
                {k: v for k, v in row.items() if k not in ("frequencies", "sw_angle")}
                for row in curve["rows"]
            ]
            for label, curve in curves.items()
        },
        "fig_5_11": case,
        "step_halving_sw_acc_change": halving,
        "linear_modes_hz_Kmesh2_451": modes_451.tolist(),
        "linear_modes_hz_model1_tuned": modes_tuned.tolist(),
        "microseconds_per_step": timing,
        "model1_tuned_parameters": dict(MODEL1_TUNED),
    }
    write_text_atomic(out_dir / "summary.md", _summary(results, curves))
    return results


def _summary(results: dict, curves: dict) -> str:
    deg = 180.0 / math.pi
    lines = [
        "# Steering unit (thesis Ch. 5): stand-alone results",
        "",
        "Generated by `nibble/studies/steering.py` (`nibble study steering`). Sinusoidal `F_rack` from rest; "
        "amplitudes are half peak-to-peak over 6 periods after 1.2 s of settling (3 s for the 1-20 Hz "
        "sweep, 2 s for the Fig. 5.11 case); communication step 1 ms, TR-BDF2 substeps <= 1 ms.",
        "",
        "Sign convention: rack +Y (left, outboard for the front-left corner) steers the wheels left, "
        "so `sw_angle = +y_rack / r_p` in the rigid-column limit (CCW seen by the driver is positive).",
        "",
        "## 1. Resonance vs tie-rod force (Fig. 5.13)",
        "",
        "| TRF (lbf) | eq. 5.6 (Hz) | model 0 (Hz) | error | model 1 tuned (Hz) | error | "
        "model 1, Table 5.1 fsc (Hz) |",
        "|---|---|---|---|---|---|---|",
    ]
    rows0, rows1, rows_table = (curve["rows"] for curve in curves.values())
    for r0, r1, r2 in zip(rows0, rows1, rows_table, strict=True):
        edge = [" (band edge)" if r["at_band_edge"] else "" for r in (r0, r1, r2)]
        lines.append(
            f"| {r0['force_lbf']:.0f} | {r0['measured_hz']:.2f} | {r0['peak_hz']:.2f}{edge[0]} | "
            f"{r0['peak_hz'] - r0['measured_hz']:+.2f} | {r1['peak_hz']:.2f}{edge[1]} | "
            f"{r1['peak_hz'] - r1['measured_hz']:+.2f} | {r2['peak_hz']:.2f}{edge[2]} |"
        )
    err0 = [r["peak_hz"] - r["measured_hz"] for r in rows0]
    err1 = [r["peak_hz"] - r["measured_hz"] for r in rows1]
    rms1 = math.sqrt(float(np.mean(np.square(err1))))
    lines += [
        "",
        f"Model 0 max |error| {max(map(abs, err0)):.2f} Hz (acceptance: < 0.3 Hz). "
        f"Model 1 (tuned) max |error| {max(map(abs, err1)):.2f} Hz, RMS {rms1:.2f} Hz.",
        "",
        "Model 0 sits slightly below eq. 5.6: the peak of a damped response (zeta ~ 0.08) lies below the "
        "undamped frequency, and the torsion-bar/Kb2 coupling moves the mode by a few hundredths of a Hz.",
        "",
        "Model 1 tuning (`MODEL1_TUNED` in nibble/studies/steering.py): column sticking stiffness Kmesh2 = "
        f"{MODEL1_TUNED['Kmesh2']:.0f} N.m/rad (Table 5.1's variable Kmesh2 spans 203-640 N.m/rad; eq. 5.6 "
        f"at 5 lbf alone would need >= 815), break-away torque fsc = {MODEL1_TUNED['fsc']} N.m (Table 5.1: "
        "0.452 N.m; a column friction torque of the order of 1 N.m at the wheel is usual for rack-and-pinion "
        "steering), every other parameter Table 5.1. Chosen by a harmonic-balance fit of the slider's "
        "describing function to eq. 5.6, then checked in the time domain (this table). "
        "A single spring-slider softens more abruptly than the measured exponential: the fit is best in "
        "the middle of the range and errs low at 5 and 30 lbf; a distributed (Iwan) friction would follow "
        "the curve more closely. With Table 5.1's fsc = 0.452 N.m (the thesis set's value; the f150 "
        "default is 0.50 N.m) the "
        "slider's friction dissipation saturates at (4/pi) fsc = 0.58 N.m of pinion torque, i.e. near "
        "18 lbf; above it only the small viscous damping limits the amplitude and the largest response "
        "moves to the slipping-column mode at 1-2 Hz (last column; 1.00 is the grid's lower end), so the "
        "measured curve cannot be followed.",
        "",
        "Figures: `resonance_vs_force.png` (Fig. 5.13, measured curve and the models), "
        "`frequency_response.png` (the swept sw_angle amplitudes).",
        "",
        "## 2. Fig. 5.11 case: 15 lbf at 13.8 Hz (steady state)",
        "",
        "| quantity | thesis Fig. 5.11 | model 0 | ratio | model 1 tuned | ratio |",
        "|---|---|---|---|---|---|",
    ]
    c0, c1 = results["fig_5_11"]["model 0"], results["fig_5_11"]["model 1 tuned"]
    for key, thesis, scale, name in (
        ("sw_acc", 1500.0, deg, "SW acceleration (deg/s2)"),
        ("sw_angle", 0.15, deg, "SW angle (deg)"),
        ("y_rack", 8e-5, 1.0, "rack displacement (m)"),
        ("ay_rack", 1.0, 1.0, "rack acceleration (m/s2), axis scale"),
    ):
        v0, v1 = c0[key] * scale, c1[key] * scale
        lines.append(f"| {name} | {thesis:g} | {v0:.4g} | {v0 / thesis:.2f} | {v1:.4g} | {v1 / thesis:.2f} |")
    lines += [
        "",
        "Model 0 gives the SW acceleration and the rack travel within a factor of 2 of the thesis; its SW "
        "angle is ~2.5x the thesis's 0.15 deg. Why: (a) the thesis's traces are not consistent with one "
        "13.8 Hz sinusoid (1500 deg/s2 is 0.20 deg, 0.15 deg is 1130 deg/s2; ours are exactly omega^2 "
        "apart), so at least one of them is read low; (b) our model 0 keeps the column element stuck, a "
        "linear spring Kmesh2 with Table 5.1's damping Cb2 + Csc (zeta ~ 0.08, Q ~ 6). The thesis's "
        "Simulink model also had a slip threshold on that element; whatever friction dissipation it added "
        "cannot be "
        "reconstructed from the text and probably lowered the resonant amplitude (the thesis itself notes "
        "that its model over-predicts the measured response). The thesis's rack/SW ratio (8e-5 m against "
        "0.15 deg, 4x the rigid-column rack travel) also suggests a wheel held back relative to the pinion. "
        "Model 1, whose column friction slips, gives ~0.1 deg and ~740 deg/s2 here; for comparison the "
        "measured vehicle (Fig. 7.1, tie-rod forces of 20-40 lbf) showed 300-700 deg/s2.",
        "",
        "Figure: `fig_5_11_case.png`.",
        "",
        "## 3. Numerics and linear check",
        "",
    ]
    for label, change in results["step_halving_sw_acc_change"].items():
        lines.append(
            f"- Halving the communication step (1 ms -> 0.5 ms), {label}: SW-acceleration amplitude "
            f"changes by {100 * change:+.3f} % (limit 1 %)."
        )
    m451 = results["linear_modes_hz_Kmesh2_451"]
    mt = results["linear_modes_hz_model1_tuned"]
    lines += [
        f"- Linearised modes with both frictions stuck, Table 5.1 defaults and Kmesh2 = 451 N.m/rad: "
        f"{m451[0]:.2f} Hz (steering wheel), {m451[1]:.1f} Hz (rack on the torsion bar), {m451[2]:.0f} Hz "
        "(housing on its bushings; stiff, integrated implicitly).",
        f"- Model 1 tuned, sticking: {mt[0]:.2f} Hz.",
    ]
    for label, us in results["microseconds_per_step"].items():
        lines.append(f"- Cost, {label}: {us:.0f} us per `step(t, x, u, 1e-3)` (plain model, best of 3).")
    lines.append("")
    return "\n".join(lines)
