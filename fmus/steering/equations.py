"""Rack-and-pinion steering unit: thesis Ch. 5, eqs. (5.8)-(5.12), parameters of Table 5.1.

The equations are written once, in sympy, in ``derive.py``; this module evaluates the code
generated from it (``generated.py``, and the native build its C) and holds what is not an
equation: the cross-parameter checks, the initial state and the substep grid.

Degrees of freedom (all from the static equilibrium of the design configuration):

* ``y_rack``   rack (with tie-rod inner joints) translation along vehicle +Y [m] (thesis ``x``);
* ``y_housing`` rack-housing translation along +Y on its chassis bushings [m] (thesis ``y``);
* ``sw_angle`` steering-wheel rotation, CCW seen by the driver [rad] (thesis ``theta_sw``).

The gear mesh is ideal, ``theta_p = y_rack / r_p`` (eq. 5.12), so the pinion inertia adds
``Ip / r_p**2`` to the rack mass and the mesh force ``F_p`` is eliminated between (5.8) and (5.10).

Sign convention (the contract's). The front-left tie rod joins the steering arm ahead of the
kingpin (Table 4.1, ``SP_tr`` x = +131 mm), so the rack moving +Y (to the left) steers the wheel
left (toe > 0), which is what a CCW (left-turn) steering-wheel rotation does. Hence the pinion
angle is ``theta_p = +y_rack / r_p`` and in the rigid-column limit ``sw_angle = +y_rack / r_p``.
A force ``F_rack > 0`` pushes the rack (and therefore the steering wheel) in that positive sense.

Equations (``windup = sw_angle - theta_p``, ``T_tb = Ktbar windup + Ctbar d(windup)/dt`` is the
torsion-bar torque on the pinion, ``v_rel = vy_rack - vy_housing``, ``F_a`` the assist force)::

    (Mr + Ip/r_p^2) a_rack = F_rack - f_rh - Cd v_rel + F_a + T_tb / r_p
    Mh a_housing           = f_rh + Cd v_rel - F_a - Kh y_housing - Ch vy_housing
    Isw sw_acc             = -T_tb - Kb2 sw_angle - Cb2 sw_rate - f_rp

Hydraulic assist. The rotary valve opens with the torsion bar's windup and the cylinder, part of
the housing, pushes the rack: "a power boost force proportional to the windup of the torsion bar"
(thesis Ch. 5), eqs. 5.1/5.2 ``B (theta_sw - theta_p)`` on rack and housing, linear "up to about
one degree" of windup (Fig. 5.7: about 2500 psi at 4 degrees). The thesis writes it with a minus
on the rack, which would oppose the driver; a power assist acts with the torsion-bar torque (it
is a boost), so here it is ``+F_a`` on the rack, the reaction on the housing. Its static curve is
``F_s = B windup`` up to ``assist_linear_windup``, above it rising with the same slope and zero
curvature into a tanh that stays below ``assist_force_max`` (the relief pressure times the piston
area). With an on-centre gain ``B = N Ktbar / r_p`` a quasi-static rack force winds the bar up
and the assist opposes it with N times the pinion's share: the pinion carries ``1 / (1 + N)`` of
the rack force that the rack-housing friction does not. The valve, lines and chambers lag the
windup: ``tau dF_a/dt = F_s - F_a`` (state ``assist_force_lagged``, ``tau =
assist_time_constant``); ``tau = 0`` is no lag (``F_a = F_s``, the state rests). A high valve gain
makes a hydraulic rack self-excite (SAE 2003-01-0580, Self-Excited Vibration in Hydraulic
Steering Racks; Rösth, Hydraulic Power Steering System Design in Road Vehicles, Linköping 2007,
treats the valve and line dynamics): here a lag of a few ms turns the assist against the damping
of the rack-pinion mode on the torsion bar (~100-150 Hz), unstable from a boost ratio of ~2 with
Table 5.1's Cd = 30 N.s/m (tau 2 ms) and of ~5 with the K&C column's 2000 N.s/m; without a lag
the assist stiffens that mode (stable to a boost ratio of 10 with both columns). Defaults:
Table 5.1's B = 3.67 (0.03 % of ``Ktbar / r_p``: practically no assist), no lag, saturation at
13.9 kN (declarations.md gives the sources). Eq. (5.1) adds ``B windup`` to forces, so B is in
N/rad (Table 5.1 prints "N-m/rad").

Compliant friction (Fig. 5.5, Takegawa): a spring in series with a break-away slider, its state
the spring deflection ``z``, its force ``K z`` (+ ``Csc dz/dt`` for the column element). ``f_rh``
acts between rack and housing (Kmesh, break-away ``fr``); ``f_rp`` is the thesis's rack-pinion
friction, which eq. (5.11) applies to the steering wheel against ground (Kmesh2, break-away
``fsc``, structural damping ``Csc``). The slider is the elasto-plastic model of Dupont et al.
(2002): ``dz/dt = v (1 - alpha(z) |z| / z_ss)`` while ``z v > 0`` and ``dz/dt = v`` while
unloading, with ``z_ss = F_breakaway / K`` and ``alpha`` rising smoothly (C1) from 0 at
``|z| = z_ba = friction_breakaway_ratio * z_ss`` to 1 at ``z_ss``. Below ``z_ba`` the element is
a pure spring (true sticking, no drift); at ``z_ss`` the force is the break-away force and the
slider slides. ``friction_model``:

* 0 - the thesis's empirical model: the column element never slips and its stiffness is set from
  the tie-rod force amplitude, ``Kmesh2 = (2 pi f_n)^2 Isw`` (eq. 5.7) with
  ``f_n = 21.286 exp(-0.0281 TRF)`` Hz, TRF in lbf (eq. 5.6), evaluated at the amplitude clamped
  to its fitted range ``[fn_force_min, fn_force_max]`` (5-30 lbf, Fig. 5.4; at 90 lbf the curve
  would put the column at 1.7 Hz). With a slider at fsc = 0.452 N.m this element would slip at
  every amplitude of the fit (its force amplitude there is > 1 N.m), which would destroy the
  fitted frequencies; the thesis says the element "behaves as if part of a linear system", so it
  is kept stuck by default. ``empirical_column_slip`` gives it the "fixed static (slip) friction
  threshold" of Ch. 5 literally (slider of break-away ``fsc`` on the eq. 5.7 stiffness): at 15 lbf
  and more the stand-alone resonance then collapses to the torsion-bar mode (~7 Hz) instead of
  following eq. 5.6 (Fig. 5.13). The rack-housing element keeps its slider. The amplitude is
  estimated online from ``F_rack`` by two first-order filters with time constant
  ``tau = amplitude_time_constant``: the mean ``m' = (F - m)/tau`` and the variance
  ``s' = ((F - m)^2 - s)/tau``; a sinusoid of amplitude A has variance A^2/2, so
  ``A = sqrt(2 s)``. tau = 0.5 s is long against the nibble period (the 2f ripple of the
  variance, relative size 1/(4 pi f tau), modulates Kmesh2 by < 2 % at 9 Hz, far below the
  ~30 % of a parametric resonance) and short against the seconds over which a speed sweep
  changes the excitation; the mean removal keeps a steady rack force from being read as
  vibration.
* 1 - elasto-plastic stick-slip on both interfaces with fixed sticking stiffnesses ``Kmesh`` and
  ``Kmesh2``: the effective stiffness falls as the slip fraction of each cycle grows, so the
  softening of Fig. 5.4 emerges from the break-away forces instead of being imposed. With
  Table 5.1's ADAMS column (Kmesh2 = 790 N.m/rad, fsc = 0.452 N.m) eq. 5.6 is followed best with
  fsc = 0.86 N.m; with 0.452 N.m the slider's dissipation saturates near 18 lbf.

The right-hand corner on the rack: ``opposite_corner.py``; the driver's hands: ``driver.py``.

Defaults are the F-150 case (nibble/parameter_sets.py ``F150``), so that a host that applies no
parameter set gets it: model 1, the K&C test column of Table 5.1 (Cd = 2000 N.s/m, Cb2 = 0.89
N.m.s/rad, r_p = 7.856 mm), the hydraulic assist B = 31660 N/rad with a 5 ms valve lag, and
Kmesh2 = 742.7 N.m/rad, fsc = 0.2938 N.m identified on eq. 5.6 with that assist
(results/calibration/f150.md). The thesis set selects model 0 and Table 5.1's ADAMS values.

Integration: TR-BDF2 (:func:`..common.integrate.advance`) in fixed substeps of at most
``max_substep``; the 470 Hz housing mode and the stick-slip switching make the system stiff.
The Newton matrix is the derivation's analytic Jacobian.

The glue around the generated functions (the variant's functions and constants, the initial
state, the substep grid and the retry of a failed substep in 8 shorter ones: ~60 lines) is
written here and again in C (``native/steering_unit.c``, 199 lines). It is control flow and data
layout, not equations: generating it would need a second description language with its own
Python and C printers, more code than the glue, and the native equality tests (1e-9 on the unit's
acceptance inputs; in practice ~1e-14) hold the two together.
"""

from __future__ import annotations

import math

import numpy as np

from ..common.errors import InvalidValueError, StepFailedError
from ..common.integrate import advance
from ..common.roles import STEERING
from ..common.unit import Inputs, UnitModel
from . import generated as gen
from .parameters import OUTPUTS, PARAMETERS, STATES

__all__ = ["N_STATES", "OUTPUTS", "STATES", "SteeringModel"]

N_STATES = len(gen.STATE_NAMES)
_INDEX = {name: i for i, name in enumerate(gen.STATE_NAMES)}
I_Y_RACK, I_Y_HOUSING, I_SW = _INDEX["y_rack"], _INDEX["y_housing"], _INDEX["sw_angle"]
I_V_RACK, I_V_HOUSING, I_W_SW = _INDEX["vy_rack"], _INDEX["vy_housing"], _INDEX["sw_rate"]
I_Z_RH, I_Z_RP = _INDEX["z_rack_housing"], _INDEX["z_column"]
I_F_MEAN, I_F_VAR = _INDEX["F_rack_mean"], _INDEX["F_rack_variance"]
_ROWS = np.array(gen.JACOBIAN_ROWS, dtype=np.intp)
_COLS = np.array(gen.JACOBIAN_COLS, dtype=np.intp)
_CONSTANT_ROWS = np.array(gen.JACOBIAN_CONSTANT_ROWS, dtype=np.intp)
_CONSTANT_COLS = np.array(gen.JACOBIAN_CONSTANT_COLS, dtype=np.intp)
_I_VARIANT = gen.CONSTANT_NAMES.index("variant")
#: Outputs that are states (the others come from ``generated.outputs``).
_STATE_OUTPUTS = tuple((s.name, _INDEX[s.name]) for s in OUTPUTS if s.name in _INDEX)
_EQUATION_OUTPUTS = tuple((name, i) for i, name in enumerate(gen.OUTPUT_NAMES))


class SteeringModel(UnitModel):
    """Rack, housing and steering wheel with compliant stick-slip friction (thesis Ch. 5)."""

    MODEL_NAME = "Steering"
    DESCRIPTION = (
        "Rack-and-pinion steering (Mangun 2006, Ch. 5): rack, housing and steering wheel, torsion bar, "
        "column bushing, hydraulic assist, compliant stick-slip friction; input tie-rod force on the rack."
    )
    PARAMETERS = PARAMETERS
    INPUTS = STEERING.inputs
    OUTPUTS = OUTPUTS
    STATES = STATES
    DEFAULT_STEP = 1e-3
    DEFAULT_STOP = 2.0

    def check_parameters(self) -> None:
        """Each parameter's own limits are checked by its declaration; here those between them,
        and the constants of the equations (``generated.constants``)."""
        p = self.p
        if not p.fn_force_min <= p.fn_force_max:
            raise InvalidValueError("fn_force_max", p.fn_force_max, f">= fn_force_min = {p.fn_force_min:g} N")
        knee_force = p.B * p.assist_linear_windup
        if not p.assist_force_max > knee_force:
            raise InvalidValueError(
                "assist_force_max", p.assist_force_max, f"> B * assist_linear_windup = {knee_force:g} N"
            )
        c = gen.constants([float(getattr(p, n)) for n in gen.PARAMETER_NAMES])
        self.constants = c
        #: The friction variant the parameters select (its rhs, Jacobian entries and outputs).
        self.variant = gen.VARIANTS[int(c[_I_VARIANT])]
        self._rhs_function = getattr(gen, f"rhs_{self.variant}")
        self._jacobian_function = getattr(gen, f"jacobian_entries_{self.variant}")
        self._outputs_function = getattr(gen, f"outputs_{self.variant}")
        self._rhs_constants = getattr(gen, f"rhs_{self.variant}_constants")(c)
        self._jacobian_constants = getattr(gen, f"jacobian_entries_{self.variant}_constants")(c)
        self._outputs_constants = getattr(gen, f"outputs_{self.variant}_constants")(c)
        self._jacobian_constant = np.zeros((N_STATES, N_STATES))
        self._jacobian_constant[_CONSTANT_ROWS, _CONSTANT_COLS] = gen.jacobian_constant_entries(c)

    def _ode(self, force: float) -> tuple:
        """dx/dt and the Newton matrix with ``F_rack = force`` held, as functions of (t, x)."""
        u, c = [force], self.constants
        rhs, rhs_constants = self._rhs_function, self._rhs_constants
        entries, entries_constants = self._jacobian_function, self._jacobian_constants
        constant_part = self._jacobian_constant

        def f(_t: float, x: np.ndarray) -> np.ndarray:
            return np.array(rhs(x.tolist(), u, c, rhs_constants))

        def jacobian(_t: float, x: np.ndarray) -> np.ndarray:
            j = constant_part.copy()
            j[_ROWS, _COLS] = entries(x.tolist(), u, c, entries_constants)
            return j

        return f, jacobian

    # --- UnitModel interface -----------------------------------------------------------------

    def initial_state(self, t0: float, u: Inputs) -> np.ndarray:
        """At rest in the design position; the amplitude estimate starts at F_rack_amplitude_start.

        The mean filter starts at the initial force so a constant force is not read as vibration.
        """
        x = np.zeros(N_STATES)
        x[I_F_MEAN] = float(u["F_rack"])
        x[I_F_VAR] = 0.5 * self.p.F_rack_amplitude_start**2
        return x

    def derivatives(self, t: float, x: np.ndarray, u: Inputs) -> np.ndarray:
        return self._ode(float(u["F_rack"]))[0](t, np.asarray(x, dtype=float))

    def jacobian(self, t: float, x: np.ndarray, u: Inputs) -> np.ndarray:
        """The Newton matrix d(dx/dt)/dx of the derivation."""
        return self._ode(float(u["F_rack"]))[1](t, np.asarray(x, dtype=float))

    def outputs(self, t: float, x: np.ndarray, u: Inputs) -> dict[str, float]:
        xs = np.asarray(x, dtype=float).tolist()
        out = self._outputs_function(xs, [float(u["F_rack"])], self.constants, self._outputs_constants)
        return {
            **{name: xs[i] for name, i in _STATE_OUTPUTS},
            **{name: out[i] for name, i in _EQUATION_OUTPUTS},
        }

    def step(self, t: float, x: np.ndarray, u: Inputs, dt: float) -> np.ndarray:
        """Advance over ``dt`` in equal TR-BDF2 substeps no longer than ``max_substep``.

        A substep whose simplified Newton fails (a stick-to-slip switch inside it) is redone in 8
        shorter ones. The substeps depend only on ``max_substep`` and ``dt``: steps that are
        multiples of ``max_substep`` share one grid, and a shorter step only refines it, so the
        result changes by the integrator's own error (~0.1 % at the 1 ms default).
        """
        rhs, jac = self._ode(float(u["F_rack"]))
        state = np.asarray(x, dtype=float)
        if dt <= 0.0:
            return state.copy()
        n = max(1, math.ceil(dt / self.p.max_substep - 1e-9))
        h = dt / n
        for i in range(n):
            t_i = t + i * h
            try:
                state = advance(rhs, jac, t_i, state, h, h)
            except StepFailedError:
                state = advance(rhs, jac, t_i, state, h, h / 8.0)
        return state
