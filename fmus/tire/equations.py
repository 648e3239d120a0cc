"""Nonuniform integration tire (thesis Ch. 6, "Nonuniform Tire Model for Integration").

Planar rigid tread ring on a hub that translates with the suspension (Model 2 kinematics), joined
by Model 5 hysteretic sidewall elements (spring + viscous damper + two Maxwell elements) in the
tangential, radial and torsional directions; contact-patch spring and damper; no longitudinal
slip. The equations of motion are derived symbolically in ``derive.py`` from the thesis's
energies and generated into ``generated.py``; this module only wraps them.

Sign conventions (docs/CONTRACT.md, ISO 8855: X forward, Z up, Y left/outboard):

* ``Fx_hub``, ``Fz_hub`` are the force of the wheel ON the spindle at the wheel centre. At rest
  the wheel pushes the spindle up with the static wheel load: ``Fz_hub = +Fz_static`` (it is the
  load the spindle carries; the suspension applies ``+Fz_hub`` upward on its spindle). ``Fx_hub``
  is positive forward: a tread ring ahead of the hub (``u_x > 0``) pulls the spindle forward.
  They are the sidewall element forces on the hub plus the reaction of the counterbalance mass to
  its acceleration relative to the hub centre (thesis p. 23). The translational inertia of the hub
  (and of the counterbalance moving with it) belongs to the suspension's spindle/wheel mass; the
  tread ring's reaches the spindle through these sidewall forces.
* ``Fy_contact`` and ``Mz_contact`` (the road's force along +Y and moment about +Z at the contact
  patch) come from the first-order transient slip model of ``lateral.py`` (Pacejka, "Tire and
  Vehicle Dynamics", 3rd ed., ch. 5 and 7): slip angle ``toe - vy_contact / speed`` relaxed over
  ``relaxation_length``, ``Fy = C_alpha alpha'``, aligning moment ``-pneumatic_trail Fy`` and the
  turn-slip yaw moment ``-C_Mphi toe_rate / speed`` (``C_Mphi = C_Fkappa b^2 / 3``) relaxed over
  ``turn_slip_relaxation_length``. A wheel steered left (toe > 0) is pushed left; a positive toe
  rate meets a negative (opposing) moment. With ``relaxation_length = 0``, ``toe_only_slip_angle``
  and ``no_contact_moment`` on this is the thesis's ``Fy_contact = C_alpha * toe`` and no moment.
* ``wheel_angle`` is the hub's spin angle about +Y (forward rolling positive), the integral of the
  wheel's spin rate: ``spin_angle + phi_H`` with ``d(spin_angle)/dt = speed / R``. It is a state,
  so a speed ramp (run-up) gives the right angle.
* Angles of nonuniformities (``imbalance_angle``, ``counterbalance_angle``, ``runout_phase``,
  ``radial_stiffness_phase``, ``R1H_phase``, ``T1H_phase``) are positions on the tire from its
  reference mark: a feature at angle ``a`` sits at ``psi + a`` from the downward vertical, measured
  in the spin direction (``psi`` the ring's or, for the counterbalance, the hub's spin angle), so
  it is in the contact patch when ``psi + a = 0 (mod 2 pi)``. All zero puts every feature at the
  bottom at t = 0 (``wheel_angle`` starts at 0).

Nonuniformities:

* imbalance point mass on the tread ring at R, counterbalance point mass on the hub at RH;
* radial run-out ``z_RO = A cos(psi_T + runout_phase)`` at the contact patch (eq. 6.4);
* first-harmonic radial sidewall stiffness variation ``kz (1 + e cos(psi_T + phase))``; under the
  static load it gives a radial force ``e Fz_static`` (shared between hub and road) and a rolling
  torque;
* a harmonic force-variation source in the footprint given as a uniformity machine reports it:
  ``R1H``/``T1H`` peak-to-peak first-harmonic radial/tangential force at the hub with the hub fixed,
  at ``uniformity_speed``, with their phases. The source is a road force on the tread ring (radial)
  and a rolling moment ``R T`` on it (tangential) of CONSTANT amplitude: the force variations of
  geometry and stiffness do not grow with speed. Its amplitude is set so that the fixed-hub model at
  ``uniformity_speed`` reproduces R1H/2 and T1H/2 at the hub; at another speed the hub sees the
  same source through the tire's dynamic transfer at the new wheel-order frequency
  (``TireModel.uniformity_transfer``), which is nearly flat far below the tire's ~20-40 Hz modes
  (e.g. a low-speed 60 rpm measurement) and grows toward them. Speed-squared (mass) contributions
  belong in ``imbalance_mass``, not here.

Hub kinematics within a step: the held inputs x, v, a of the hub define the quadratic the hub
follows over the step, and the outputs are evaluated where it ends (state ``hub_input_age``);
see :meth:`TireModel.step`. ``derivatives`` (monolithic solver) uses the inputs as given.

Integration: TR-BDF2 (fmus.common.integrate.advance) with the analytic Jacobian generated from the
derivation, fixed ``max_substep`` (default 1 ms; the sidewall modes are overdamped and the
first-harmonic forces change by < 0.01 % against a 10 us reference). The mean spin angle is
advanced exactly and enters the implicit stages as a known function of time.

Left out (small; documented): the spin-acceleration torque of a run-up (the mean spin
``Omega0 = speed / R`` is taken quasi-steady; (I_H + 2 mT R^2) dOmega0/dt ~ 4 N m, i.e. ~10 N of
steady Fx per m/s2 of vehicle acceleration, not at the wheel order), gravity on the imbalance
masses (m g = 0.3 N against m R Omega0^2 = 77 N), and the vehicle's longitudinal acceleration.

Defaults are the F-150 case (nibble/parameter_sets.py ``F150``; docs/DECISIONS.md), so that a host
that applies no parameter set gets it: 28 g on the rim (``counterbalance_mass``) at 75 mph (the
``speed`` input's start value), the calibrated ``C_alpha = 60 kN/rad``, transient slip and the
contact moment on. The thesis set puts the 28 g on the tread ring and uses Table 3.1's ks.

The glue around the generated equations (the parameter vector, the force-variation source from
the fixed-hub transfer, the hub path over a step, the exact spin-angle advance, the initial state:
~200 lines) is written here and again in C (``native/tire_unit.c`` and ``tire_uniformity.c``, 364
lines). It is control flow and data layout, not equations: generating it would need a second
description language with its own Python and C printers, more code than the glue, and the native
equality tests (1e-9 on the unit's acceptance inputs; in practice ~1e-13) hold the two together.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from ..common.integrate import advance
from ..common.unit import Inputs, UnitModel
from . import generated as gen
from .parameters import INPUTS, OUTPUTS, PARAMETERS, STATES

_N = len(gen.STATE_NAMES)
_ROWS = np.array(gen.JACOBIAN_ROWS, dtype=np.intp)
_COLS = np.array(gen.JACOBIAN_COLS, dtype=np.intp)
_OUT = {name: i for i, name in enumerate(gen.OUTPUT_NAMES)}
# Jacobian entries without the spin-angle row and column (step() integrates the spin angle exactly).
_ALPHA = gen.STATE_NAMES.index("slip_angle_lagged")
_KEEP = [k for k, (r, c) in enumerate(zip(gen.JACOBIAN_ROWS, gen.JACOBIAN_COLS, strict=True)) if r and c]
_ROWS_12 = _ROWS[_KEEP] - 1
_COLS_12 = _COLS[_KEEP] - 1


class TireModel(UnitModel):
    """Rigid-ring nonuniform tire with hysteretic sidewalls, driven by the hub kinematics."""

    MODEL_NAME = "Tire"
    DESCRIPTION = (
        "Planar rigid-ring nonuniform tire (Mangun 2006, Ch. 6): hub translation, Model 5 hysteretic "
        "sidewalls, contact patch, no slip; imbalance, counterbalance, run-out, stiffness and force "
        "variation."
    )
    PARAMETERS = PARAMETERS
    INPUTS = INPUTS
    OUTPUTS = OUTPUTS
    STATES = STATES
    DEFAULT_STEP = 1e-3
    DEFAULT_STOP = 1.0
    #: Newton tolerance of the implicit stages (relative to 1 + |state|).
    NEWTON_TOL = 1e-8

    def __init__(self, parameters: Mapping[str, object] | None = None) -> None:
        super().__init__(parameters)
        assert tuple(s.name for s in self.STATES[:_N]) == gen.STATE_NAMES
        p = self.p
        self._maxwell_gains = {}
        values = {
            "mT": p.mT,
            "R": p.R,
            "mH": p.mH,
            "RH": p.RH,
            "m": p.imbalance_mass,
            "theta_m": p.imbalance_angle,
            "mw": p.counterbalance_mass,
            "theta_mw": p.counterbalance_angle,
            "kx": p.kx,
            "cvx": p.cvx,
            "kz": p.kz,
            "cvz": p.cvz,
            "ktheta": p.ktheta,
            "cvtheta": p.cvtheta,
            "kT": p.kT,
            "cT": p.cT,
            "Fz_static": p.Fz_static,
            "A_RO": p.runout_amplitude,
            "alpha_RO": p.runout_phase,
            "eps_kz": p.radial_stiffness_variation,
            "theta_kz": p.radial_stiffness_phase,
            "Sx": 0.0,
            "phase_Sx": 0.0,
            "Sz": 0.0,
            "phase_Sz": 0.0,
            **self._lateral_constants(),
        }
        for direction in ("x", "z", "theta"):
            for i in (1, 2):
                k, c = getattr(p, f"k{i}{direction}"), getattr(p, f"c{i}{direction}")
                # A Maxwell element with zero spring or zero damper transmits no force: leave it out.
                active = k > 0.0 and c > 0.0
                values[f"g{i}{direction}"] = k if active else 0.0
                values[f"r{i}{direction}"] = k / c if active else 0.0
                self._maxwell_gains[f"{'M' if direction == 'theta' else 'F'}{i}{direction}"] = values[
                    f"g{i}{direction}"
                ]
        self._values = values
        self._par = tuple(values[n] for n in gen.PARAMETER_NAMES)
        # Force-variation source amplitudes from the fixed-hub transfer at the measuring speed.
        omega_ref = p.uniformity_speed / p.R
        h_x, h_z = self.uniformity_transfer(omega_ref)
        values["Sx"] = 0.5 * p.T1H / abs(h_x)
        values["phase_Sx"] = p.T1H_phase - float(np.angle(h_x))
        values["Sz"] = 0.5 * p.R1H / abs(h_z)
        values["phase_Sz"] = p.R1H_phase - float(np.angle(h_z))
        self._par = tuple(values[n] for n in gen.PARAMETER_NAMES)
        self.source_amplitudes = {"Sx": values["Sx"], "Sz": values["Sz"]}

    def _lateral_constants(self) -> dict[str, float]:
        """Constants of the lateral force and contact moment (generated from lateral.py)."""
        values = gen.lateral_constants([float(getattr(self.p, n)) for n in gen.LATERAL_PARAMETERS])
        return dict(zip(gen.LATERAL_NAMES, values, strict=True))

    @property
    def turn_slip_moment_stiffness(self) -> float:
        """C_Mphi = C_Fkappa b^2 / 3 [N.m per 1/m of turn slip] (brush model with tread width)."""
        return self.p.longitudinal_slip_stiffness * self.p.contact_half_width**2 / 3.0

    # ------------------------------------------------------------------ linear analysis helpers
    def _uniform_par(self, **changes: float) -> tuple[float, ...]:
        """Constants of the uniform tire (no nonuniformity), with ``changes`` applied."""
        v = dict(self._values)
        v.update(m=0.0, mw=0.0, A_RO=0.0, eps_kz=0.0, Sx=0.0, Sz=0.0, phase_Sx=0.0, phase_Sz=0.0)
        v.update(changes)
        return tuple(v[n] for n in gen.PARAMETER_NAMES)

    def linear_system(self, omega: float) -> tuple[np.ndarray, dict[str, np.ndarray], dict[str, np.ndarray]]:
        """State matrix A of the uniform tire with a fixed hub, input columns B for the footprint
        sources (``Sx``, ``Sz``, unit amplitude) and output rows C of ``Fx_hub``/``Fz_hub``."""
        x0 = [0.0] * _N
        hub = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, omega, 0.0, 0.0, 0.0)
        par0 = self._uniform_par()
        a = np.zeros((_N, _N))
        a[_ROWS, _COLS] = gen.jacobian_entries(x0, hub, par0)
        f0 = np.array(gen.rhs(x0, hub, par0))
        b = {s: np.array(gen.rhs(x0, hub, self._uniform_par(**{s: 1.0}))) - f0 for s in ("Sx", "Sz")}
        out0 = np.array(gen.hub_outputs(x0, hub, par0, 0.0))
        c = {"Fx_hub": np.zeros(_N), "Fz_hub": np.zeros(_N)}
        for j in range(_N):
            xj = list(x0)
            xj[j] = 1.0
            dout = np.array(gen.hub_outputs(xj, hub, par0, 0.0)) - out0  # linear in x (mw = 0)
            c["Fx_hub"][j] = dout[_OUT["Fx_sidewall"]]
            c["Fz_hub"][j] = dout[_OUT["Fz_sidewall"]]
        return a, b, c

    def uniformity_transfer(self, omega: float) -> tuple[complex, complex]:
        """Complex fixed-hub transfer from the footprint sources to the hub force at the wheel-order
        frequency ``omega`` [rad/s]: (tangential source -> Fx_hub, radial source -> Fz_hub)."""
        a, b, c = self.linear_system(omega)
        resolvent = np.linalg.inv(1j * omega * np.eye(_N) - a)
        return complex(c["Fx_hub"] @ resolvent @ b["Sx"]), complex(c["Fz_hub"] @ resolvent @ b["Sz"])

    # ------------------------------------------------------------------ UnitModel interface
    def _hub(self, u: Inputs, age: float = 0.0, held: bool | None = None) -> tuple[float, ...]:
        """Hub kinematics ``age`` seconds after the held inputs were sampled (see :meth:`step`).

        ``held`` (default: the parameter ``hub_held_over_step``) stands the hub still at its input
        position. That switch is the thesis's co-simulation scheme, not physics: with it the tire
        ignores the hub velocity and acceleration everywhere (also in :meth:`derivatives`), so a
        monolithic reference is meant to be run without it.
        """
        if self.p.hub_held_over_step if held is None else held:  # the thesis's three-step scheme
            x_H, z_H, vx_H, vz_H, ax_H, az_H = float(u["x_hub"]), float(u["z_hub"]), 0.0, 0.0, 0.0, 0.0
        else:
            ax_H, az_H = float(u["ax_hub"]), float(u["az_hub"])
            vx_H = float(u["vx_hub"]) + age * ax_H
            vz_H = float(u["vz_hub"]) + age * az_H
            x_H = float(u["x_hub"]) + age * (float(u["vx_hub"]) + 0.5 * age * ax_H)
            z_H = float(u["z_hub"]) + age * (float(u["vz_hub"]) + 0.5 * age * az_H)
        toe_rate = float(u["toe_rate"])
        toe = float(u["toe"]) + age * toe_rate
        vy_c = float(u.get("vy_contact", 0.0))
        return (x_H, z_H, vx_H, vz_H, ax_H, az_H, float(u["speed"]) / self.p.R, toe, toe_rate, vy_c)

    def initial_state(self, t0: float, u: Inputs) -> np.ndarray:
        """Static equilibrium of the uniform tire at the given hub position (rates and Maxwell forces
        zero): the ring rolled with the hub (u_x = 0) and the radial springs in series."""
        self.check_inputs(u)
        x = np.zeros(_N + 1)
        rolled = float(u["x_hub"]) / self.p.R
        x[1] = x[2] = rolled
        x[3] = -self.p.kT * float(u["z_hub"]) / (self.p.kz + self.p.kT)
        x[_ALPHA] = float(u["toe"])  # steady slip of a wheel at rest on its path (vy_contact = 0)
        return x

    def derivatives(self, t: float, x: np.ndarray, u: Inputs) -> np.ndarray:
        """dx/dt with the inputs as given at ``t`` (for the monolithic solver: the hub kinematics are
        current, so the input-age entry is not used and stays constant)."""
        self.check_inputs(u)
        xl = np.asarray(x, dtype=float).tolist()
        return np.array([*gen.rhs(xl[:_N], self._hub(u), self._par), 0.0])

    def jacobian(self, t: float, x: np.ndarray, u: Inputs) -> np.ndarray:
        """Analytic d(derivatives)/dx (generated from the symbolic derivation)."""
        xl = np.asarray(x, dtype=float).tolist()
        jac = np.zeros((_N + 1, _N + 1))
        jac[_ROWS, _COLS] = gen.jacobian_entries(xl[:_N], self._hub(u), self._par)
        return jac

    def resample(self, x: np.ndarray) -> np.ndarray:
        """New hub inputs set at the current time are samples of now: the held path restarts."""
        x = np.array(x, dtype=float)
        x[_N] = 0.0
        return x

    def outputs(self, t: float, x: np.ndarray, u: Inputs) -> dict[str, float]:
        """Outputs at the state ``x``; the hub kinematics are taken ``x[hub_input_age]`` after the
        inputs' sampling time, i.e. where the last step moved the hub (see :meth:`step`)."""
        self.check_inputs(u)
        xl = np.asarray(x, dtype=float).tolist()
        hub = self._hub(u, xl[_N])
        xl = xl[:_N]
        phi_H_acc = gen.rhs(xl, hub, self._par)[4]
        o = gen.hub_outputs(xl, hub, self._par, phi_H_acc)
        fx_sw, fz_sw = o[_OUT["Fx_sidewall"]], o[_OUT["Fz_sidewall"]]
        fx_cb, fz_cb = o[_OUT["Fx_counterbalance"]], o[_OUT["Fz_counterbalance"]]
        return {
            "Fx_hub": fx_sw + fx_cb,
            "Fz_hub": fz_sw + fz_cb,
            "Fy_contact": o[_OUT["Fy_contact"]],
            "Mz_contact": o[_OUT["Mz_contact"]],
            "wheel_angle": xl[0] + xl[1],
            "spin_rate": hub[6] + xl[4],
            "u_x": o[_OUT["u_x"]],
            "Fx_sidewall": fx_sw,
            "Fz_sidewall": fz_sw,
            "Fx_counterbalance": fx_cb,
            "Fz_counterbalance": fz_cb,
            "Fz_road": o[_OUT["Fz_road"]],
        }

    def step(self, t: float, x: np.ndarray, u: Inputs, dt: float) -> np.ndarray:
        """Advance over ``dt`` with the inputs held.

        The held hub inputs are the hub's position, velocity and acceleration at ``t``; over the
        step the hub moves on the quadratic they define, x_hub + vx_hub s + ax_hub s^2 / 2
        (s = time since ``t``), rather than standing at x_hub while moving at vx_hub. The last
        state entry records s = dt, so that :meth:`outputs` evaluates the sidewall forces at the hub
        position the step ended with. Why it matters: the sidewalls are stiff (~0.6 MN/m) against a
        prescribed hub displacement, so a hub position frozen over a 1 ms step misplaces the force
        caused by hub motion by ~kx vx_hub dt (~15 % of it in the 70 mph case, and a delayed stiff
        spring is a negative damper); the quadratic leaves a third-order error.

        With ``hub_inputs_at_step_end`` the held inputs are read as the hub's state at ``t + dt``
        and the quadratic runs backward from them (s - dt): the tire replays the hub motion the
        suspension has just made instead of extrapolating it. That is first order in the step, but
        it extrapolates nothing: a light spindle on the stiff, heavily damped sidewall (the thesis
        set's 21.8 kg) makes the forward path's damper force a step late, unstable for
        cvx dt / m > 1 (dt > 3.3 ms there), and the backward path keeps such a corner stable at the
        thesis's 4 ms step (docs/DECISIONS.md, "The thesis set reads the tire's hub inputs at the end
        of the step")."""
        self.check_inputs(u)
        x_H, z_H, vx_H, vz_H, ax_H, az_H, omega0, toe, toe_rate, vy_c = self._hub(u)
        shift = dt if self.p.hub_inputs_at_step_end else 0.0  # where s = 0 of the path lies
        # (with hub_held_over_step the velocity and acceleration are zero: the path is the held point)
        par = self._par
        rhs, jac_entries = gen.rhs, gen.jacobian_entries
        spin0 = float(x[0])
        keep = _KEEP

        def hub_at(s_step: float) -> tuple[float, ...]:
            s = s_step - shift
            return (
                x_H + s * (vx_H + 0.5 * s * ax_H),
                z_H + s * (vz_H + 0.5 * s * az_H),
                vx_H + s * ax_H,
                vz_H + s * az_H,
                ax_H,
                az_H,
                omega0,
                toe + s * toe_rate,
                toe_rate,
                vy_c,
            )

        # The mean spin angle advances exactly (Omega0 is held): it enters the other states'
        # equations as a known function of time, not as an unknown of the Newton iteration, which
        # keeps the implicit stages nearly linear (two Newton iterations instead of four).
        def f(t_: float, y: np.ndarray) -> np.ndarray:
            s = t_ - t
            return np.array(rhs([spin0 + omega0 * s, *y.tolist()], hub_at(s), par)[1:])

        def jac(t_: float, y: np.ndarray) -> np.ndarray:
            s = t_ - t
            entries = jac_entries([spin0 + omega0 * s, *y.tolist()], hub_at(s), par)
            j = np.zeros((_N - 1, _N - 1))
            j[_ROWS_12, _COLS_12] = [entries[k] for k in keep]
            return j

        y_new = advance(
            f, jac, t, np.asarray(x[1:_N], dtype=float), dt, self.p.max_substep, tol=self.NEWTON_TOL
        )
        return np.concatenate(([spin0 + omega0 * dt], y_new, [dt - shift]))

    # ------------------------------------------------------------------ diagnostics
    def energy(self, x: np.ndarray, u: Inputs) -> float:
        """Mechanical energy of the motion relative to steady rolling [J]: kinetic energy of the
        perturbation velocities, sidewall/contact spring energy relative to the static state and the
        energy stored in the Maxwell springs (F^2 / 2k). Constant without dampers, Maxwell elements
        and nonuniformity with a fixed hub (the Jacobi integral of the Lagrangian)."""
        xl = np.asarray(x, dtype=float).tolist()
        e = gen.mechanical_energy(xl[:_N], self._hub(u, xl[_N]), self._par)
        for i, name in enumerate(gen.STATE_NAMES):
            k = self._maxwell_gains.get(name, 0.0)
            if k > 0.0:
                e += xl[i] ** 2 / (2.0 * k)
        return e
