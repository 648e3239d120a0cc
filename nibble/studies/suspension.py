"""Suspension stand-alone study: design point, modes, sine sweeps, 14 Hz tie-rod forces.

``run(out_dir)`` writes ``summary.md`` and figures; the same functions serve the tests.
"""

from __future__ import annotations

import math
import pathlib

import numpy as np

from fmus.suspension.equations import SuspensionModel
from nibble import parameter_sets, plots
from nibble.results_io import write_text_atomic
from nibble.signals import power_spectrum

from .simulate import simulate

MODE_LABELS = ("wheel vertical (hop)", "fore-aft / bushing", "toe (kingpin)")
#: Table 4.2 where the unit defaults (the F-150 set) depart from it: the stand-alone study and its
#: tests reproduce the thesis's suspension (the App. C switches stay off: our corrected model).
TABLE_4_2: dict[str, float] = {"Ktr": float(parameter_sets.THESIS["suspension.Ktr"].value)}


def table_model(parameters: dict | None = None) -> SuspensionModel:
    """The suspension with Table 4.2's values and ``parameters`` on top."""
    return SuspensionModel({**TABLE_4_2, **(parameters or {})})


def linearize(model: SuspensionModel, inputs: dict | None = None) -> dict:
    """State-space matrices of the model about its rest state: x' = A x + B u, y = C x + D u."""
    u0 = dict(model._static_u if inputs is None else inputs)
    x0 = model.initial_state(0.0, u0)
    in_names = [s.name for s in model.INPUTS]
    out_names = [s.name for s in model.OUTPUTS]
    A = model.jacobian(0.0, x0, u0)
    B = np.empty((x0.size, len(in_names)))
    D = np.empty((len(out_names), len(in_names)))
    C = np.empty((len(out_names), x0.size))
    for j, name in enumerate(in_names):
        step = 1e-3 if name.startswith("F") else 1e-7
        up, um = dict(u0), dict(u0)
        up[name] += step
        um[name] -= step
        B[:, j] = (model.derivatives(0.0, x0, up) - model.derivatives(0.0, x0, um)) / (2 * step)
        op, om = model.outputs(0.0, x0, up), model.outputs(0.0, x0, um)
        D[:, j] = [(op[n] - om[n]) / (2 * step) for n in out_names]
    for i in range(x0.size):
        step = 1e-8
        xp, xm = x0.copy(), x0.copy()
        xp[i] += step
        xm[i] -= step
        op, om = model.outputs(0.0, xp, u0), model.outputs(0.0, xm, u0)
        C[:, i] = [(op[n] - om[n]) / (2 * step) for n in out_names]
    return {"A": A, "B": B, "C": C, "D": D, "inputs": in_names, "outputs": out_names, "x0": x0}


def frequency_response(lin: dict, freqs: np.ndarray, input_name: str, output_name: str) -> np.ndarray:
    """Complex FRF output/input of the linearised model at ``freqs`` [Hz]."""
    j = lin["inputs"].index(input_name)
    i = lin["outputs"].index(output_name)
    n = lin["A"].shape[0]
    out = np.empty(freqs.size, dtype=complex)
    for k, f in enumerate(freqs):
        s = 2j * math.pi * f
        out[k] = lin["C"][i] @ np.linalg.solve(s * np.eye(n) - lin["A"], lin["B"][:, j]) + lin["D"][i, j]
    return out


def modes(model: SuspensionModel) -> list[dict]:
    """Modes of the linearised model (drift eigenvalues at 0 removed), with a label from the shape."""
    lin = linearize(model)
    ev, vec = np.linalg.eig(lin["A"])
    keep = np.abs(ev) > 1e-2
    result = []
    C = lin["C"]
    outs = lin["outputs"]
    rows = [outs.index("z_hub"), outs.index("x_hub"), outs.index("toe")]
    scale = np.array([1.0, 1.0, 0.14])  # toe as motion of the tie-rod arm (~0.14 m)
    for lam, v in zip(ev[keep], vec[:, keep].T, strict=True):
        if lam.imag < -1e-9:
            continue
        shape = np.abs(C[rows] @ v) * scale
        label = MODE_LABELS[int(np.argmax(shape))]
        wn = abs(lam)
        result.append(
            {
                "frequency_hz": wn / (2 * math.pi),
                "damped_hz": abs(lam.imag) / (2 * math.pi),
                "damping_ratio": -lam.real / wn,
                "label": label,
                "oscillatory": abs(lam.imag) > 1e-6,
            }
        )
    return sorted(result, key=lambda r: r["frequency_hz"])


def kingpin_lever_of_vertical_force(model: SuspensionModel) -> float:
    """Moment about the kingpin axis (upwards) of a unit upward force at the wheel centre [m]."""
    R = model.R_design
    kingpin = R @ model._vec("SP_uj")
    kingpin /= np.linalg.norm(kingpin)
    arm = R @ model._vec("Wf")  # from the LCA ball joint, a point of the axis
    return float(kingpin @ np.cross(arm, [0.0, 0.0, 1.0]))


def _sine_input(model: SuspensionModel, input_name: str, amplitude: float, phase: object) -> object:
    """Inputs at rest plus ``amplitude sin(phase(t))`` on ``input_name`` (a function of time)."""
    base = model._static_u[input_name]
    return lambda t: {input_name: base + amplitude * math.sin(phase(t))}


def step_cost(model: SuspensionModel, steps: int = 2000) -> float:
    """Wall time of step(..., 1 ms) + outputs() under a 14 Hz force [us], best of three runs."""
    import time

    inputs = _sine_input(model, "Fx_hub", 100.0, lambda t: 2 * math.pi * 14.0 * t)
    best = float("inf")
    for _ in range(3):
        start = time.perf_counter()
        simulate(model, inputs, 1e-3, steps * 1e-3, record=["F_tierod"])
        best = min(best, (time.perf_counter() - start) / steps * 1e6)
    return best


def sine_amplitude(
    model: SuspensionModel, input_name: str, amplitude: float, freq: float, output: str, duration: float = 4.0
) -> float:
    """Steady-state amplitude of ``output`` under a sine of ``input_name`` (time-domain, 1 ms steps)."""
    inputs = _sine_input(model, input_name, amplitude, lambda t: 2 * math.pi * freq * t)
    result = simulate(model, inputs, 1e-3, duration, record=[output])
    values = result[output][result["time"] > duration - 1.0]
    return float(np.ptp(values) / 2)


def quasi_static_tierod(model: SuspensionModel, input_name: str, delta: float) -> float:
    """Tie-rod force change for a static input change (static equilibrium solve, rack held)."""
    u = dict(model._static_u)
    u[input_name] += delta
    q = model.static_equilibrium(u)
    return model.outputs(0.0, np.concatenate([q, np.zeros(7)]), u)["F_tierod"]


def sweep(
    model: SuspensionModel, input_name: str, amplitude: float, f0: float, f1: float, duration: float
) -> dict:
    """Linear chirp of ``input_name`` from f0 to f1 Hz (rack held); time series of key outputs."""
    k = (f1 - f0) / duration
    inputs = _sine_input(model, input_name, amplitude, lambda t: 2 * math.pi * (f0 * t + 0.5 * k * t * t))
    names = ("x_hub", "z_hub", "toe", "F_tierod", "constraint_residual", "alpha_lca", "psi")
    rec = {name: values[1:] for name, values in simulate(model, inputs, 1e-3, duration, record=names).items()}
    rec["frequency"] = f0 + k * rec["time"]
    return rec


def run(out_dir: pathlib.Path) -> dict:
    """Compute the unit's acceptance numbers and figures; write summary.md and PNGs into out_dir."""
    plt = plots.pyplot()

    out_dir = pathlib.Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    free = table_model()
    locked = table_model({"lock_toe": True})
    res: dict = {}
    q0 = free.q_design
    res["design_deg"] = {n: math.degrees(q0[i]) for n, i in (("alpha_uca", 0), ("theta", 4), ("phi", 5))}
    res["tie_rod_design_length_mm"] = free.tr_design_length * 1e3
    res["tie_rod_free_length_mm"] = free.tr_free * 1e3
    res["tie_rod_static_force"] = free.tr_preload
    res["spring_design_length_mm"] = free.spring_design_length * 1e3
    res["spring_free_length_mm"] = free.spring_free * 1e3
    res["spring_static_force"] = free.p.Ksp * (free.spring_free - free.spring_design_length)
    res["bushing_preloads"] = tuple(free.bushing_preload)
    res["kingpin_lever_mm"] = kingpin_lever_of_vertical_force(free) * 1e3
    res["us_per_step"] = step_cost(free)
    res["modes_free"] = modes(free)
    res["modes_locked"] = modes(locked)
    res["modes_klca_n_per_mm"] = modes(table_model({"Klca": 497500e3}))
    # App. C's own inertia (no wheel assembly): where the thesis's toe mode sat
    bare = table_model({"M_T": 7.0, "M_ring": 6.96, "It": 0.001})
    res["modes_without_wheel_assembly"] = modes(bare)
    # quasi-static cross-check
    res["qs_Fx"] = quasi_static_tierod(free, "Fx_hub", 100.0)
    res["qs_Fz"] = quasi_static_tierod(free, "Fz_hub", 100.0)
    res["qs_Fx_noload"] = quasi_static_tierod(table_model({"Fz_static": 0.0}), "Fx_hub", 100.0)
    res["qs_Fz_noload"] = quasi_static_tierod(table_model({"Fz_static": 0.0}), "Fz_hub", 100.0)
    # 14 Hz tie-rod force amplitudes, time domain and linear FRF
    lin_free, lin_locked = linearize(free), linearize(locked)
    f14 = np.array([14.0])
    res["amp14"] = {}
    for label, model, lin in (("free", free, lin_free), ("locked", locked, lin_locked)):
        for inp in ("Fx_hub", "Fz_hub"):
            td = sine_amplitude(model, inp, 100.0, 14.0, "F_tierod")
            fr = float(abs(frequency_response(lin, f14, inp, "F_tierod")[0]) * 100.0)
            res["amp14"][(label, inp)] = (td, fr)
    # FRFs 1-20 Hz
    freqs = np.linspace(0.5, 25.0, 400)
    fig, axes = plt.subplots(2, 2, figsize=(11, 7), sharex=True)
    for col, inp in enumerate(("Fx_hub", "Fz_hub")):
        for label, lin in (("toe free", lin_free), ("toe locked", lin_locked)):
            axes[0, col].semilogy(freqs, np.abs(frequency_response(lin, freqs, inp, "F_tierod")), label=label)
            axes[1, col].semilogy(
                freqs, np.abs(frequency_response(lin, freqs, inp, "z_hub")) * 1e3, label=f"z_hub, {label}"
            )
            axes[1, col].semilogy(
                freqs,
                np.abs(frequency_response(lin, freqs, inp, "x_hub")) * 1e3,
                "--",
                label=f"x_hub, {label}",
            )
        axes[0, col].set_title(f"tie-rod force per N of {inp} (rack held)")
        axes[1, col].set_title(f"hub displacement [mm/N] per N of {inp}")
        axes[1, col].set_xlabel("frequency [Hz]")
        axes[0, col].axvline(14.0, color="k", lw=0.5)
        axes[0, col].legend()
        axes[1, col].legend(fontsize=7)
    fig.tight_layout()
    plots.save(fig, out_dir / "frf.png")
    # time-domain sine sweeps 1-20 Hz, 200 N (thesis Figs. 4.7-4.8)
    fig, axes = plt.subplots(3, 2, figsize=(11, 8), sharex=True)
    psd_fig, psd_axes = plt.subplots(1, 2, figsize=(11, 4))
    res["sweep_max_residual"] = 0.0
    for col, inp in enumerate(("Fx_hub", "Fz_hub")):
        rec = sweep(free, inp, 200.0, 1.0, 20.0, 10.0)
        for ax, name, title in ((psd_axes[0], "alpha_lca", "LCA rotation"), (psd_axes[1], "psi", "toe psi")):
            f, pxx = power_spectrum(rec["time"], rec[name], max_hz=25.0)
            ax.plot(f, 10 * np.log10(pxx + 1e-30), label=f"{inp} sweep")
            ax.set_title(f"PSD of {title} (cf. thesis Fig. {'4.7' if name == 'alpha_lca' else '4.8'})")
            ax.set_xlabel("frequency [Hz]")
            ax.set_ylabel("dB (rad^2/Hz)")
            ax.legend()
        res["sweep_max_residual"] = max(res["sweep_max_residual"], float(rec["constraint_residual"].max()))
        axes[0, col].plot(rec["frequency"], rec["z_hub"] * 1e3, lw=0.6, label="z_hub")
        axes[0, col].plot(rec["frequency"], rec["x_hub"] * 1e3, lw=0.6, label="x_hub")
        axes[1, col].plot(rec["frequency"], np.degrees(rec["toe"]), lw=0.6)
        axes[2, col].plot(rec["frequency"], rec["F_tierod"], lw=0.6)
        axes[0, col].set_title(f"200 N {inp} sweep 1-20 Hz in 10 s (rack held)")
        axes[0, col].set_ylabel("hub [mm]")
        axes[1, col].set_ylabel("toe [deg]")
        axes[2, col].set_ylabel("F_tierod [N]")
        axes[2, col].set_xlabel("instantaneous frequency [Hz]")
        axes[0, col].legend()
    fig.tight_layout()
    plots.save(fig, out_dir / "sweep.png")
    psd_fig.tight_layout()
    plots.save(psd_fig, out_dir / "sweep_psd.png")
    write_text_atomic(out_dir / "summary.md", _summary(res))
    return res


def _modes_table(rows: list[dict]) -> str:
    lines = ["| mode | f_n [Hz] | damping ratio |", "|---|---|---|"]
    for r in rows:
        kind = r["label"] if r["oscillatory"] else r["label"] + " (overdamped pole)"
        lines.append(f"| {kind} | {r['frequency_hz']:.2f} | {r['damping_ratio']:.3f} |")
    return "\n".join(lines)


def _amp_row(title: str, a: dict, case: str) -> str:
    fx, fz = a[(case, "Fx_hub")], a[(case, "Fz_hub")]
    return f"| {title} | {fx[0]:.2f} / {fx[1]:.2f} N | {fz[0]:.2f} / {fz[1]:.2f} N |"


def _summary(r: dict) -> str:
    d = r["design_deg"]
    a = r["amp14"]
    toe_free = [m for m in r["modes_free"] if m["label"].startswith("toe") and m["oscillatory"]]
    toe_bare = [
        m for m in r["modes_without_wheel_assembly"] if m["label"].startswith("toe") and m["oscillatory"]
    ]
    f_toe = toe_free[0]["frequency_hz"] if toe_free else float("nan")
    f_bare = toe_bare[0]["frequency_hz"] if toe_bare else float("nan")
    ratio_fx = a[("free", "Fx_hub")][0] / a[("locked", "Fx_hub")][0]
    ratio_fz = a[("free", "Fz_hub")][0] / a[("locked", "Fz_hub")][0]
    ratio_free = a[("free", "Fx_hub")][0] / a[("free", "Fz_hub")][0]
    return f"""# Suspension unit: stand-alone results

## Design configuration (alpha_lca = 0, DX_uca = DX_lca = 0, psi = 0)

| quantity | ours | thesis / hand estimate |
|---|---|---|
| alpha_uca | {d["alpha_uca"]:.3f} deg | ~9.28 deg |
| camber theta | {d["theta"]:.3f} deg | ~14.76 deg |
| caster phi | {d["phi"]:.3f} deg | ~-6.41 deg |
| tie-rod length at design | {r["tie_rod_design_length_mm"]:.2f} mm | ~347.8 mm |
| tie-rod free length (from equilibrium) | {r["tie_rod_free_length_mm"]:.2f} mm | 348.2 mm (Table 4.2) |
| static tie-rod force | {r["tie_rod_static_force"]:.1f} N | a "bias"; 348.2 vs 347.8 mm: -260 N |
| spring length at design | {r["spring_design_length_mm"]:.1f} mm | - |
| spring free length (from equilibrium) | {r["spring_free_length_mm"]:.1f} mm | - |
| static spring force (compression) | {r["spring_static_force"]:.0f} N | ~10.2 kN (by hand, no weights) |
| bushing preloads UCA / LCA | {r["bushing_preloads"][0]:.1f} / {r["bushing_preloads"][1]:.1f} N | - |

Ride height: the design configuration (alpha_lca = 0) is the static equilibrium under
Fz_hub = Fz_static = 6500 N plus gravity on arms, spindle and wheel assembly (45 kg, the 52 kg
assembly without the 6.96 kg tread ring that the tire unit carries). The spring free length and
the bushing preloads are solved so that this holds with DX = 0. A vertical load at the wheel
centre has a lever of {r["kingpin_lever_mm"]:.2f} mm about the inclined kingpin (moment about the
upward axis per newton), so the knuckle needs a static tie-rod force; no free length avoids it.
In the vehicle the right-hand tie rod pushes the rack equally from the other side, so
`F_tierod` and `F_rack` are reported relative to this balanced preload (zero at rest;
`F_tierod_static` gives the preload). The free length that results,
{r["tie_rod_free_length_mm"]:.2f} mm, is the thesis's 348.2 mm: the thesis's "bias in the tie rod
force" was most likely this static steering moment rather than round-off.

## Klca unit decision: N/m

Table 4.2 prints Klca = 497,500 "N/mm". We use **497,500 N/m**: it is Kuca's order (303,000 N/m),
the thesis says the bushings are ~30x stiffer radially than axially (0.5 kN/mm axial -> ~15 kN/mm
radial is a typical control-arm bushing; 497.5 kN/mm axial would imply ~1.5e10 N/m radially),
and with N/m the fore-aft modes are heavily damped (damping ratio ~0.9 or overdamped: no
resonant peak below 20 Hz, as the thesis found). N/mm would move them up (tables below), adding
a lightly damped bushing mode of several hundred Hz, and would not change the 1-20 Hz picture:
the data cannot distinguish the units by the 20 Hz criterion, the stiffness ratios can.

Modes (rack held, toe free, Klca = 497,500 N/m):

{_modes_table(r["modes_free"])}

Klca = 497,500 N/mm instead:

{_modes_table(r["modes_klca_n_per_mm"])}

Toe locked:

{_modes_table(r["modes_locked"])}

App. C's inertia only (no wheel assembly, as in the Maple listing):

{_modes_table(r["modes_without_wheel_assembly"])}

**Toe mode.** With the wheel assembly's 1.2 kg.m2 about the kingpin on the tie rod (Ktr times
the ~0.13 m steering-arm lever squared) the kingpin mode sits at {f_toe:.1f} Hz with ~2 %
damping when the rack is held. App. C's Maple code has no wheel assembly; with its spindle
inertia alone the toe mode is at {f_bare:.1f} Hz, "much higher than the range of consideration" as
the thesis says. The wheel and hop modes agree with the thesis (no resonance in 1-20 Hz for the
vertical and fore-aft modes); the toe mode does not, for this inertia reason, which the
Klca decision does not affect. In the coupled model the rack is not held: the steering unit's
compliance lowers this mode further, towards the 13.8 Hz steering-wheel mode.

## Quasi-static tie-rod force (toe free, rack held)

| input | ours (Fz_static = 6.5 kN) | ours (no static load) | hand estimate |
|---|---|---|---|
| +100 N Fx | {r["qs_Fx"]:.2f} N | {r["qs_Fx_noload"]:.2f} N | ~46 N |
| +100 N Fz | {r["qs_Fz"]:.2f} N | {r["qs_Fz_noload"]:.2f} N | ~5 N |

(negative = compression: a forward hub force steers the left wheel right, toe-in, and pushes the
tie rod inboard.)

## Tie-rod force amplitude, 100 N sine at 14 Hz (rack held), time domain / linear FRF

| case | Fx | Fz |
|---|---|---|
{_amp_row("toe free", a, "free")}
{_amp_row("toe locked", a, "locked")}

Ratios: free/locked = {ratio_fx:.0f} (Fx), {ratio_fz:.1f} (Fz); Fx/Fz (toe free) = {ratio_free:.1f}.
Thesis (Figs. 6.10, 6.11, integrated model): free/locked >= 10, Fx >> Fz. Both hold. The
amplitudes are ~9x the quasi-static values because 14 Hz is just below the {f_toe:.1f} Hz toe mode
(dynamic amplification 1/(1 - (14/f_toe)^2)); with the toe locked the only path is bump steer
of the small hub motion, so the free/locked ratio is far above the thesis's 10. (At low
frequency the picture reverses for Fz: stand-alone there is no tire spring, the hub moves
~5 mm per 100 N and a locked knuckle turns that bump steer into ~0.7 N/N of tie-rod force, see
frf.png; at 14 Hz the hub motion is mass-controlled and small.)

## Sine sweeps 1-20 Hz, 200 N (sweep.png, sweep_psd.png, frf.png)

Largest constraint residual over both sweeps: {r["sweep_max_residual"]:.2e} m.
Vertical: the only vertical mode is the wheel on the suspension spring at
{r["modes_free"][0]["frequency_hz"]:.2f} Hz, 44 % damped (stand-alone the chassis is fixed and there
is no tire spring; in the coupled model the tire stiffness raises it), so the LCA response falls
off monotonically through the band as in the thesis's Fig. 4.7. Fore-aft: overdamped. The toe
(and, through the 61 mm kingpin offset of the wheel centre, x_hub) peaks at the toe mode.

## Cost

step(..., 1 ms) + outputs(): {r["us_per_step"]:.0f} us per communication step on this machine
(2 right-hand sides of the 10x10 KKT system per substep, one projection).
"""


if __name__ == "__main__":
    import sys

    print(run(pathlib.Path(sys.argv[1] if len(sys.argv) > 1 else "results/suspension")))
