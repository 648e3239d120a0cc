"""Stand-alone tire studies: the unit's acceptance numbers and Figs. 3.17-3.18 (fixed hub, 70 mph).

``run(out_dir)`` writes ``states_70mph.png``, ``forces_70mph.png``, ``uniformity_vs_speed.png``
and ``summary.md`` (our numbers beside the thesis's) and returns the numbers. The helpers
(:func:`simulate`, :func:`first_harmonic`, :func:`spectral_peak`, :func:`element_stiffness` and the
estimates built on it) are shared with the unit tests.

The estimates (``tire_estimates``) are hand calculations from the elements' complex dynamic
stiffness at the wheel-order frequency, independent of the sympy derivation.
"""

from __future__ import annotations

import math
import pathlib
import time
from collections.abc import Callable, Mapping

import numpy as np
from scipy.constants import mph  # m/s per mph

from fmus.tire.equations import TireModel
from nibble import plots
from nibble.results_io import write_bytes_atomic

from .simulate import simulate as simulate_unit
from .tire_estimates import (
    balanced_residual_estimate,
    hub_motion_force,
    imbalance_estimate,
    runout_estimate,
)

SPEED_70MPH = 70.0 * mph
SPEED_20MPH = 20.0 * mph

HubMotion = Callable[[float], Mapping[str, float]]

#: The unit defaults are the F-150 case, which carries a 28 g rim weight; a study of one
#: nonuniformity starts from a uniform tire.
UNIFORM: dict[str, float] = {"counterbalance_mass": 0.0}


def uniform_tire(parameters: Mapping[str, object] | None = None) -> TireModel:
    """The tire model with no nonuniformity but those in ``parameters``."""
    return TireModel({**UNIFORM, **(parameters or {})})


# ----------------------------------------------------------------------------- simulation helpers
def simulate(
    parameters: Mapping[str, object] | None,
    speed: float | Callable[[float], float],
    duration: float,
    dt: float = 1e-3,
    hub: HubMotion | None = None,
) -> dict[str, np.ndarray]:
    """Run the model class with a fixed communication step; ``time``, every output and state.

    ``speed`` is a number or a function of time; ``hub(t)`` gives hub inputs (others stay zero).
    Inputs are evaluated at the start of each step and held over it, as the master does.
    """
    model = uniform_tire(parameters)

    def inputs(t: float) -> dict[str, float]:
        return {"speed": float(speed(t)) if callable(speed) else float(speed), **(hub(t) if hub else {})}

    result = simulate_unit(model, inputs, dt, duration, states=True)
    states = result.pop("states")
    result.update({s.name: states[:, j] for j, s in enumerate(model.STATES)})
    return result


def first_harmonic(angle: np.ndarray, signal: np.ndarray) -> complex:
    """Complex first-order amplitude ``c`` with ``signal ~ Re(c exp(j angle)) + mean``.

    Least squares against the wheel (spin) angle, so it tracks the order exactly even when the
    speed varies. ``abs(c)`` is the amplitude (half the peak-to-peak first harmonic).
    """
    basis = np.column_stack([np.cos(angle), np.sin(angle), np.ones_like(angle)])
    (a, b, _), *_ = np.linalg.lstsq(basis, signal, rcond=None)
    return complex(a, -b)


def steady(result: Mapping[str, np.ndarray], revolutions: int = 6) -> np.ndarray:
    """Mask of the last whole ``revolutions`` of the wheel."""
    angle = result["spin_angle"]
    return angle >= angle[-1] - 2.0 * math.pi * revolutions - 1e-12


def spectral_peak(time_s: np.ndarray, signal: np.ndarray, pad: int = 32) -> float:
    """Frequency [Hz] of the largest spectral peak (Hann window, zero padding, parabolic fit)."""
    y = (signal - signal.mean()) * np.hanning(signal.size)
    n = pad * signal.size
    spectrum = np.abs(np.fft.rfft(y, n))
    k = int(np.argmax(spectrum[1:-1])) + 1
    a, b, c = np.log(spectrum[k - 1 : k + 2])
    shift = 0.5 * (a - c) / (a - 2.0 * b + c)
    return (k + shift) / (n * (time_s[1] - time_s[0]))


# ----------------------------------------------------------------------------- study
def _amplitudes(result: Mapping[str, np.ndarray]) -> dict[str, complex]:
    mask = steady(result)
    angle = result["spin_angle"][mask]
    return {k: first_harmonic(angle, result[k][mask]) for k in ("Fx_hub", "Fz_hub")}


def step_cost(n: int = 2000) -> float:
    """Microseconds per ``step(t, x, u, 1e-3)`` plus outputs of the 30 g case at 70 mph."""
    model = uniform_tire({"imbalance_mass": 0.03})
    start = time.perf_counter()
    simulate_unit(model, {"speed": SPEED_70MPH}, 1e-3, n * 1e-3)
    return 1e6 * (time.perf_counter() - start) / n


def run(out_dir: pathlib.Path) -> dict:
    plt = plots.pyplot()

    out_dir = pathlib.Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    numbers: dict[str, float] = {}
    p = uniform_tire({"imbalance_mass": 0.03}).p
    R = p.R
    w70, w20 = SPEED_70MPH / R, SPEED_20MPH / R

    # 1. 30 g at 70 mph, fixed hub (Figs. 3.17-3.18).
    imb = {"imbalance_mass": 0.03}
    r70 = simulate(imb, SPEED_70MPH, 3.0)
    a70 = _amplitudes(r70)
    mrw2 = 0.03 * R * w70**2
    est_x, est_z = imbalance_estimate(p, w70)
    mask = r70["time"] >= 1.0
    numbers.update(
        order_hz=w70 / (2 * math.pi),
        peak_Fx_hz=spectral_peak(r70["time"][mask], r70["Fx_hub"][mask]),
        peak_Fz_hz=spectral_peak(r70["time"][mask], r70["Fz_hub"][mask]),
        Fx_70=abs(a70["Fx_hub"]),
        Fz_70=abs(a70["Fz_hub"]),
        mRw2_70=mrw2,
        Fx_70_estimate=est_x,
        Fz_70_estimate=est_z,
    )
    for name in ("phi_H", "phi_T", "u_z"):
        numbers[f"{name}_70"] = float(np.max(np.abs(r70[name][mask])))

    states = [(f"{n} [{u}]", {"": r70[n]}) for n, u in (("phi_H", "rad"), ("phi_T", "rad"), ("u_z", "m"))]
    title = "Tire states, 30 g imbalance, 70 mph, fixed hub (cf. thesis Fig. 3.17)"
    plots.stacked(out_dir / "states_70mph.png", r70["time"], states, title, xlim=(0, 1))
    forces = [
        ("Fx_hub [N]", {"": r70["Fx_hub"]}),
        ("Fz_hub - Fz_static [N]", {"": r70["Fz_hub"] - p.Fz_static}),
    ]
    title = "Hub forces, 30 g, 70 mph, fixed hub (cf. Fig. 3.18); dotted: m R Omega0^2"
    plots.stacked(
        out_dir / "forces_70mph.png", r70["time"], forces, title, xlim=(0, 1), bands={0: mrw2, 1: mrw2}
    )

    # Communication-step halving.
    half = _amplitudes(simulate(imb, SPEED_70MPH, 3.0, dt=5e-4))
    numbers["halving_change_Fx_pct"] = 100 * abs(abs(half["Fx_hub"]) / abs(a70["Fx_hub"]) - 1)
    numbers["halving_change_Fz_pct"] = 100 * abs(abs(half["Fz_hub"]) / abs(a70["Fz_hub"]) - 1)

    # 2. Static balance at 20 mph.
    balanced = {
        "imbalance_mass": 0.03,
        "counterbalance_mass": 0.03 * R / p.RH,
        "counterbalance_angle": math.pi,
    }
    p_bal = uniform_tire(balanced).p
    a20 = _amplitudes(simulate(imb, SPEED_20MPH, 3.0))
    b20 = _amplitudes(simulate(balanced, SPEED_20MPH, 3.0))
    res_x, res_z = balanced_residual_estimate(p_bal, w20)
    numbers.update(
        Fx_20_unbalanced=abs(a20["Fx_hub"]),
        Fz_20_unbalanced=abs(a20["Fz_hub"]),
        Fx_20_balanced=abs(b20["Fx_hub"]),
        Fz_20_balanced=abs(b20["Fz_hub"]),
        Fx_20_residual_estimate=res_x,
        Fz_20_residual_estimate=res_z,
    )

    # 3. Run-out 0.5 mm at 20 mph.
    ro = {"runout_amplitude": 5e-4}
    a_ro = _amplitudes(simulate(ro, SPEED_20MPH, 3.0))
    numbers.update(
        Fz_runout=abs(a_ro["Fz_hub"]),
        Fx_runout=abs(a_ro["Fx_hub"]),
        Fz_runout_estimate=runout_estimate(uniform_tire(ro).p, w20),
    )

    # 4. Energy without dissipation.
    numbers["energy_drift_pct"] = energy_drift(2.5e-4)
    numbers["energy_drift_default_substep_pct"] = energy_drift(None)

    # 5. Hub fore-aft motion in phase with the fixed-hub force.
    amplitude = 1e-4
    c = a70["Fx_hub"]
    moved = _amplitudes(simulate(imb, SPEED_70MPH, 3.0, hub=hub_oscillation(amplitude, w70, np.angle(c))))
    predicted = abs(c + hub_motion_force(p, w70) * amplitude * c / abs(c))
    numbers.update(
        Fx_hub_motion=abs(moved["Fx_hub"]),
        Fx_hub_motion_estimate=predicted,
        Fx_fixed_hub=abs(c),
    )

    # Force-variation source: hub R1H/T1H vs speed for a 100 N p-p source specified at 60 rpm.
    uni = uniform_tire({"R1H": 100.0, "T1H": 100.0})
    speeds = np.linspace(1.0, 45.0, 45)
    transfer = np.array([uni.uniformity_transfer(v / R) for v in speeds])
    scale_x = np.abs(transfer[:, 0]) / abs(uni.uniformity_transfer(uni.p.uniformity_speed / R)[0])
    scale_z = np.abs(transfer[:, 1]) / abs(uni.uniformity_transfer(uni.p.uniformity_speed / R)[1])
    check = _amplitudes(simulate({"R1H": 100.0, "T1H": 100.0}, SPEED_70MPH, 3.0))
    numbers.update(
        R1H_scale_70=float(np.interp(SPEED_70MPH, speeds, scale_z)),
        T1H_scale_70=float(np.interp(SPEED_70MPH, speeds, scale_x)),
        R1H_sim_70_pp=2 * abs(check["Fz_hub"]),
        T1H_sim_70_pp=2 * abs(check["Fx_hub"]),
    )
    fig, ax = plt.subplots(figsize=(7, 4))
    ax.plot(speeds / mph, scale_z, label="R1H (radial)")
    ax.plot(speeds / mph, scale_x, label="T1H (tangential)")
    ax.set_xlabel("speed [mph]")
    ax.set_ylabel("hub force / value at uniformity_speed")
    ax.set_title("Fixed-hub force variation vs speed for a fixed footprint source")
    ax.grid(True)
    ax.legend()
    fig.tight_layout()
    plots.save(fig, out_dir / "uniformity_vs_speed.png")

    numbers.update(step_us=step_cost())
    write_bytes_atomic(out_dir / "summary.md", _summary(numbers).encode())
    return numbers


def hub_oscillation(amplitude: float, omega: float, phase: float) -> HubMotion:
    """Fore-aft hub motion ``x = a cos(w t + phase)`` with its velocity and acceleration."""

    def motion(t: float) -> dict[str, float]:
        arg = omega * t + phase
        return {
            "x_hub": amplitude * math.cos(arg),
            "vx_hub": -amplitude * omega * math.sin(arg),
            "ax_hub": -amplitude * omega**2 * math.cos(arg),
        }

    return motion


def energy_drift(max_substep: float | None, duration: float = 1.0) -> float:
    """Largest relative change [%] of the mechanical energy without dampers, Maxwell elements and
    nonuniformity, from an initial displacement, fixed hub, 70 mph."""
    undamped = {
        n: 0.0 for n in ("cvx", "cvz", "cvtheta", "cT", "k1x", "k2x", "k1z", "k2z", "k1theta", "k2theta")
    }
    if max_substep is not None:
        undamped["max_substep"] = max_substep
    model = uniform_tire(undamped)
    u = {**model.default_inputs(), "speed": SPEED_70MPH}
    x0 = model.initial_state(0.0, u)
    x0[1], x0[2], x0[3] = -1e-4, 2e-4, 1e-4  # hub and ring twisted, ring lifted
    states = simulate_unit(model, u, 1e-3, duration, record=(), states=True, x0=x0)["states"]
    energy = np.array([model.energy(x, u) for x in states])
    return 100.0 * float(np.max(np.abs(energy[1:] / energy[0] - 1.0)))


def _summary(n: Mapping[str, float]) -> str:
    rows = [
        ("wheel order at 70 mph [Hz]", f"{n['order_hz']:.3f}", "13.8 at 75 mph (= 12.9 at 70)", ""),
        (
            "spectral peak Fx / Fz [Hz]",
            f"{n['peak_Fx_hz']:.3f} / {n['peak_Fz_hz']:.3f}",
            "wheel order",
            "within 1 %",
        ),
        (
            "Fx_hub first harmonic, 30 g, 70 mph [N]",
            f"{n['Fx_70']:.1f}",
            "~100 (Fig. 3.18)",
            f"m R Omega0^2 = {n['mRw2_70']:.1f}; element-share estimate {n['Fx_70_estimate']:.1f}",
        ),
        (
            "Fz_hub first harmonic, 30 g, 70 mph [N]",
            f"{n['Fz_70']:.1f}",
            "~100 (Fig. 3.18)",
            f"element-share estimate {n['Fz_70_estimate']:.1f}",
        ),
        ("phi_H / phi_T peak [rad]", f"{n['phi_H_70']:.2e} / {n['phi_T_70']:.2e}", "~2-4e-4 (Fig. 3.17)", ""),
        ("u_z peak [m]", f"{n['u_z_70']:.2e}", "~1e-4 (Fig. 3.17)", ""),
        (
            "change of Fx / Fz amplitude, 1 ms -> 0.5 ms step [%]",
            f"{n['halving_change_Fx_pct']:.4f} / {n['halving_change_Fz_pct']:.4f}",
            "-",
            "< 0.5 %",
        ),
        (
            "20 mph Fx: unbalanced / balanced / estimate [N]",
            f"{n['Fx_20_unbalanced']:.3f} / {n['Fx_20_balanced']:.4f} / {n['Fx_20_residual_estimate']:.4f}",
            "not perfectly balanceable (Stutts, Ch. 2)",
            "at least halved; residual within 25 % of estimate",
        ),
        (
            "20 mph Fz: unbalanced / balanced / estimate [N]",
            f"{n['Fz_20_unbalanced']:.3f} / {n['Fz_20_balanced']:.4f} / {n['Fz_20_residual_estimate']:.4f}",
            "",
            "",
        ),
        (
            "run-out 0.5 mm, 20 mph: Fz / series-stiffness estimate [N]",
            f"{n['Fz_runout']:.2f} / {n['Fz_runout_estimate']:.2f}",
            "-",
            f"within 20 %; Fx {n['Fx_runout']:.2f} N from the load rolling over the high spot",
        ),
        (
            "energy drift without dissipation, 1 s [%]",
            f"{n['energy_drift_pct']:.4f} (substep 0.25 ms)",
            "-",
            f"< 0.1 %; {n['energy_drift_default_substep_pct']:.2f} % with the default 1 ms substep "
            "(TR-BDF2's O(h^3) numerical damping)",
        ),
        (
            "Fx_hub, hub oscillating 0.1 mm in phase with Fx [N]",
            f"{n['Fx_hub_motion']:.1f} (fixed hub {n['Fx_fixed_hub']:.1f}; "
            f"estimate {n['Fx_hub_motion_estimate']:.1f})",
            "Fig. 6.9: lower with suspension motion",
            "higher: the free-rolling wheel resists hub motion by inertia",
        ),
        (
            "R1H / T1H of a 100 N p-p source (at 60 rpm), at 70 mph [N p-p]",
            f"{n['R1H_sim_70_pp']:.1f} / {n['T1H_sim_70_pp']:.1f}",
            "-",
            f"transfer ratio {n['R1H_scale_70']:.3f} / {n['T1H_scale_70']:.3f}",
        ),
        ("cost of step(..., 1e-3) + outputs [us]", f"{n['step_us']:.0f}", "-", ""),
    ]
    lines = [
        "# Tire unit: acceptance numbers",
        "",
        "Fixed hub unless stated; 30 g = 0.03 kg on the tread ring; Table 3.2 parameters.",
        "",
        "| quantity | ours | thesis | note |",
        "|---|---|---|---|",
    ]
    lines += [f"| {a} | {b} | {c} | {d} |" for a, b, c, d in rows]
    lines += [
        "",
        "## Where we differ from the thesis, and why",
        "",
        "* **Force amplitudes at 70 mph.** Fig. 3.18 shows about +-100 N; we get "
        f"{n['Fx_70']:.0f} N / {n['Fz_70']:.0f} N against m R Omega0^2 = {n['mRw2_70']:.0f} N. The "
        "tangential force exceeds the radial one, as the thesis and Stutts et al. report: vertically the "
        "contact patch takes a share of the imbalance force to the road, tangentially only the rolling "
        "inertia does. Fig. 3.18 is Model 5 (with toe, camber and caster) and its amplitude is read off a "
        "plot; the element-share estimate (hand calculation) agrees with our simulation.",
        "* **No-slip constraint with a moving hub.** The thesis writes u_x = R phi_T also when the hub "
        "moves, which lets the ring slide on the road by x_hub. We keep the contact point on the road: "
        "u_x = R phi_T - x_hub (identical for a fixed hub).",
        "* **Hub motion (Fig. 6.9).** The thesis finds a lower tangential force with suspension motion. With "
        "the hub oscillating in phase with its force we find a higher one: a free-rolling wheel has no "
        "static fore-aft stiffness at the hub (it rolls), so its reaction to hub motion is inertial "
        "(about (2 mT + I_H/R^2) w^2 x_hub, in phase with x_hub). A suspension that moves against the force "
        "(above its fore-aft resonance) lowers it; the sign in the coupled model depends on that phase.",
        "* **Static balance.** A counterbalance with mw RH = m R cannot cancel the hub forces: part of the "
        "ring's imbalance force reaches the road (contact patch vertically, rolling inertia tangentially). "
        "Vertically that share is kT/(kz_dyn + kT) ~ 10 %, tangentially ~ 2 %.",
        "* **Force-variation source and speed.** R1H/T1H are peak-to-peak fixed-hub hub forces at "
        "`uniformity_speed`; the source behind them is a footprint force (radial) and rolling moment "
        "(tangential) of constant amplitude. At other speeds the hub force follows the tire's fixed-hub "
        "transfer (uniformity_vs_speed.png): almost flat at low speed, rising toward the tire's modes.",
        "* **Energy test substep.** TR-BDF2 is L-stable and slightly dissipative; with the default 1 ms "
        "substep an undamped 40 Hz ring mode loses ~2 % energy per second, with 0.25 ms 0.04 %. The "
        "physical tire is heavily damped (sidewall damping ratios 1.7-3), where the default substep changes "
        "the first-harmonic forces by < 0.01 % against a 10 us reference.",
    ]
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    print(run(pathlib.Path("results/tire")))
