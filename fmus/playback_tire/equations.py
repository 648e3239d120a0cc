"""Playback tire: measured force harmonics at the hub, a second implementation of the tire role.

Where an OEM has uniformity-machine or road-wheel measurements of a tire but no structural model,
it can drop this unit into the front corner in place of ``Tire`` (same contract, docs/CONTRACT.md):
it replays the measured first- and second-order hub-force harmonics at the wheel order, which it
tracks from its own ``wheel_angle`` state (the integral of ``speed / R``). It has no tire modes.

Force of the wheel on the spindle (signs and angles as the ``Tire`` unit, docs/CONTRACT.md):

    Fx_hub = s(v) [Fx1 cos(th + Fx1_phase) + Fx2 cos(2 th + Fx2_phase)] + Fx_mass
             - moving_mass_x ax_hub
    Fz_hub = Fz_static + s(v) [Fz1 cos(th + Fz1_phase) + Fz2 cos(2 th + Fz2_phase)] + Fz_mass
             + radial_stiffness (runout_amplitude cos(th + runout_phase) - z_hub) - radial_damping vz_hub
             - moving_mass_z az_hub

with ``th = wheel_angle``. An angle of the tire (a phase) is where on the tire the feature sits,
measured from its reference mark; the feature is in the contact patch when ``th + angle = 0``
(mod 2 pi), so a harmonic peaks there, as the ``R1H_phase``/``T1H_phase`` of ``Tire``.

Speed scaling of the played-back harmonics: they were measured at ``reference_speed`` and scale as
``s(v) = (speed / reference_speed) ** speed_exponent``. ``speed_exponent = 0`` (default) keeps the
amplitude constant, as the force variation of geometry and stiffness nonuniformity does on a
uniformity machine; ``2`` makes it grow like a mass imbalance's ``m R Omega^2``; a value fitted to
road-wheel runs at several speeds is allowed (0 to 4).

The contract's nonuniformity parameters map onto the same hub forces for a rigid tire:

* ``imbalance_mass`` m at ``imbalance_angle`` a on the tread at radius ``R``: the reaction of the
  mass to its centripetal acceleration, ``Fx_mass = -m R Omega^2 sin(th + a)``,
  ``Fz_mass = -m R Omega^2 cos(th + a)`` with ``Omega = speed / R`` (at the bottom, a = 0, it pulls
  the spindle down); the ``Tire`` unit's tread ring additionally filters it through its sidewalls;
* ``counterbalance_mass`` at ``counterbalance_angle`` on the hub at ``RH``: the same with ``RH``;
* ``runout_amplitude`` A at ``runout_phase``: the radial spring between hub and road, compressed by
  the run-out, gives ``radial_stiffness A cos(th + runout_phase)`` (the quasi-static relation of
  radial force variation to radial run-out). With ``radial_stiffness = 0`` run-out makes no force.

Hub impedance. A measured harmonic is a blocked force (hub fixed on the machine). Replayed on a
moving hub it must keep the tire's reaction to hub motion, or the corner loses the tire's mass and
vertical spring: ``radial_stiffness``/``radial_damping`` (hub to road, vertical; default the static
rate of the ``Tire`` unit, kz kT / (kz + kT) of Table 3.2) and ``moving_mass_x``/``moving_mass_z``
(inertial reaction of the tire mass moving with the hub, beyond the hub's own translating mass
which the suspension carries; defaults for a rigid wheel of Table 3.2 rolling without slip:
vertical the tread ring mT, fore-aft mT + mT R^2/R^2 + mH RH^2/R^2 = 17.2 kg). The ``Tire`` unit's
fore-aft hub impedance at the 14 Hz wheel order, measured by driving its hub sinusoidally, is an
18.7 kg mass and a 214 N.s/m damper (its tread ring, on compliant sidewalls whose modes lie above the
wheel order, follows the hub with some amplification). The suspension carries the wheel's own
translating mass (M_T - M_ring), not the tread ring nor the spin inertia. Nothing
acts on ``x_hub`` itself: a rolling tire has no static fore-aft spring to ground. All of them zero
make the unit a pure force source (the hub force is then exactly the played-back force).

``Fy_contact = C_alpha * toe`` (the thesis's steady slip, as ``Tire`` with ``relaxation_length = 0``
and ``toe_only_slip_angle`` on) and ``Mz_contact = 0`` (no contact-patch model; its ``vy_contact``
input is not used). Left out: tread-ring dynamics and the tangential
force of run-out (effective rolling radius variation), both of which ``Tire`` models.

The equations are stated once in sympy (``derive.py``) and evaluated here through the code it
generates (``generated.py``), the same code as the native build's C.

The glue around them (the initial state, the exact spin-angle advance, the input vector: ~30
lines) is written here and again in ``native/playback_tire_unit.c`` (81 lines). It is control flow
and data layout, not equations; generating it from a description would take a second printer per
language for less than it replaces, and the native equality tests hold the two builds together.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..common import tables
from ..common.roles import TIRE
from ..common.unit import Inputs, UnitModel
from ..common.variables import Param, Signal, non_negative
from . import generated as gen

#: Static radial rate of the ``Tire`` unit: sidewall kz and contact patch kT in series (Table 3.2).
_KZ, _KT = 346079.9999, 108593.1966
TIRE_STATIC_RADIAL_RATE = _KZ * _KT / (_KZ + _KT)
#: Tread-ring mass, radius and hub (wheel) mass, radius of the ``Tire`` unit (Table 3.2).
TREAD_MASS, _R, _MH, _RH = 6.96, 0.38195, 9.07, 0.2286
#: Fore-aft apparent mass of a rigid wheel rolling without slip on the hub, beyond the hub's own
#: translating mass (which the suspension carries): tread translation mT, tread rotation mT R^2 / R^2
#: and hub rotation mH RH^2 / R^2 (17.2 kg).
RIGID_ROLLING_MASS_X = 2.0 * TREAD_MASS + _MH * _RH**2 / _R**2
#: Order, force direction of each played-back harmonic.
HARMONICS = ((1, "x"), (1, "z"), (2, "x"), (2, "z"))
#: [N] the largest harmonic amplitude (half peak-to-peak) taken: half of Tire's 5 kN peak-to-peak
#: R1H/T1H limit, tens of times the force variations tires are graded by.
HARMONIC_AMPLITUDE_LIMIT = 2500.0


def _harmonic_parameters() -> list[Param]:
    params = []
    for order, axis in HARMONICS:
        name = f"F{axis}{order}"
        what = f"{'first' if order == 1 else 'second'}-order {'fore-aft' if axis == 'x' else 'vertical'}"
        params += [
            non_negative(
                name,
                0.0,
                "N",
                f"{what} hub-force harmonic amplitude at reference_speed (half p-p);"
                f" at most {HARMONIC_AMPLITUDE_LIMIT / 1000:g} kN",
                maximum=HARMONIC_AMPLITUDE_LIMIT,
            ),
            Param(f"{name}_phase", 0.0, "rad", f"tire angle at which the {what} harmonic peaks"),
        ]
    return params


def _parameters() -> tuple[Param, ...]:
    """The declarations table (``declarations.md``) with the harmonics after the two radii."""
    declared = tables.parameters(Path(__file__).with_name("declarations.md"))
    return (*declared[:2], *_harmonic_parameters(), *declared[2:])


class PlaybackTireModel(UnitModel):
    """Hub forces replayed from measured harmonics at the wheel order (no tire dynamics)."""

    MODEL_NAME = "PlaybackTire"
    DESCRIPTION = (
        "Playback tire: first- and second-order hub-force harmonics from uniformity-machine or "
        "road-wheel measurements, speed-scaled, plus rigid-tire imbalance, run-out and radial rate."
    )
    PARAMETERS = _parameters()
    INPUTS = TIRE.all_inputs
    OUTPUTS = (*TIRE.all_outputs, Signal("spin_rate", "rad/s", "wheel spin rate speed / R", 33.528 / 0.38195))
    STATES = (Signal("wheel_angle", "rad", "wheel spin angle, integral of speed / R"),)
    DEFAULT_STEP = 1e-3
    DEFAULT_STOP = 1.0

    def check_parameters(self) -> None:
        """The parameter vector of the generated equations (every one is an FMU parameter)."""
        self._p = [float(getattr(self.p, n)) for n in gen.PARAMETER_NAMES]

    def initial_state(self, t0: float, u: Inputs) -> np.ndarray:
        """The wheel angle starts at 0: every feature at angle 0 is in the contact patch at t0."""
        self.check_inputs(u)
        return np.zeros(1)

    def derivatives(self, t: float, x: np.ndarray, u: Inputs) -> np.ndarray:
        return np.array(gen.derivatives([float(x[0])], _inputs(u), self._p))

    def step(self, t: float, x: np.ndarray, u: Inputs, dt: float) -> np.ndarray:
        """Exact for the held speed: the angle advances by speed / R * dt."""
        self.check_inputs(u)
        return np.array(gen.step([float(x[0])], _inputs(u), self._p, dt))

    def outputs(self, t: float, x: np.ndarray, u: Inputs) -> dict[str, float]:
        self.check_inputs(u)
        values = gen.outputs([float(x[0])], _inputs(u), self._p)
        return {name: float(v) for name, v in zip(gen.OUTPUT_NAMES, values, strict=True)}


_OPTIONAL = {s.name for s in TIRE.optional_inputs}


def _inputs(u: Inputs) -> list[float]:
    """The inputs in the generated equations' order (an optional one, vy_contact, may be absent)."""
    return [float(u.get(n, 0.0) if n in _OPTIONAL else u[n]) for n in gen.INPUT_NAMES]
