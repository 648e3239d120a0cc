"""Energy balance of the tire over random tires within the declared ranges (hypothesis).

Uniform tire, hub fixed, spinning at a random speed, released from a random deflection: no input
does work (the hub does not move; the mean spin is prescribed, and a uniform ring's energy
relative to steady rolling does not depend on it), so the mechanical energy (``TireModel.energy``:
perturbation kinetic energy, sidewall and contact springs, Maxwell springs) falls by exactly what
the dampers and the Maxwell dashpots dissipate, written out here from the element laws:
``cvx (R phi_T')^2 + (cvz + cT) u_z'^2 + cvtheta (phi_T' - phi_H')^2 + sum F_i^2 / c_i``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st
from property_support import scaled_parameters

from fmus.tire import generated as gen
from fmus.tire.equations import TireModel

I = {name: i for i, name in enumerate(gen.STATE_NAMES)}
ELEMENTS = [
    f"{kind}{i}{direction}" for direction in ("x", "z", "theta") for i in (1, 2) for kind in ("k", "c")
]
SAMPLED = [
    "mT", "R", "mH", "RH", "kx", "cvx", "kz", "cvz", "ktheta", "cvtheta", "kT", "cT", *ELEMENTS,
]  # fmt: skip
UNIFORM = {"imbalance_mass": 0.0, "counterbalance_mass": 0.0}
DURATION, MAX_STEP = 0.01, 5e-5  # s
#: (h lambda)^2 / 12 is the trapezoid's relative error on a power decaying as exp(-lambda t): 0.1
#: keeps it at 0.08 %, well inside the 0.5 % the comparison allows.
QUADRATURE_H_LAMBDA = 0.1
#: [J] the rounding of an energy relative to steady rolling (terms of tens of joules cancel):
#: -7.1e-15 J at rest at any speed, far below what a 1 mm or 0.2 m/s release gives (~0.1 J).
ENERGY_ROUNDING = 1e-12


def sampling_step(model: TireModel) -> float:
    """The step [s] at which the trapezoid integrates the fastest decaying dissipated power: the
    radial damping decays the power at 2 (cvz + cT) / mT (3000 1/s at the defaults, up to 4x that
    for parameters scaled by 2 either way), the tread's at 2 cvx / mT."""
    p = model.p
    rate = 2.0 * max((p.cvz + p.cT) / p.mT, p.cvx / p.mT)
    return min(MAX_STEP, QUADRATURE_H_LAMBDA / rate)


def dissipated_power(model: TireModel, x: np.ndarray) -> float:
    p = model.p
    w_h, w_t, w_z = x[I["phi_H_rate"]], x[I["phi_T_rate"]], x[I["u_z_rate"]]
    power = p.cvx * (p.R * w_t) ** 2 + (p.cvz + p.cT) * w_z**2 + p.cvtheta * (w_t - w_h) ** 2
    for name, state in (("x", "F"), ("z", "F"), ("theta", "M")):
        for i in (1, 2):
            k, c = getattr(p, f"k{i}{name}"), getattr(p, f"c{i}{name}")
            if k > 0.0 and c > 0.0:  # an element without spring or damper carries no force
                power += x[I[f"{state}{i}{name}"]] ** 2 / c
    return power


@settings(max_examples=12)
@example(  # once failed at a fixed 50 us: the trapezoid's 0.74 % on the doubled radial damping
    parameters={
        "mT": 6.96, "R": 0.38195, "mH": 9.07, "RH": 0.2286, "kx": 264964.3334, "cvx": 6670.7504,
        "kz": 346079.9999, "cvz": 19990.133, "ktheta": 4045.7399, "cvtheta": 10000.0,
        "kT": 108593.1966, "cT": 624.8562, "k1x": 91588.8701, "c1x": 24375.5594,
        "k2x": 286308.7431, "c2x": 7749.2858, "k1z": 288399.9994, "c1z": 59044.2743,
        "k2z": 288399.9989, "c2z": 57455.4296, "k1theta": 3174.4106, "c1theta": 547.1429,
        "k2theta": 2199.8953, "c2theta": 693.4091,
    },
    speed=0.0,
    deflection=(0.0, 0.0, 0.0, 0.0, 1.0),
)  # fmt: skip
@example(parameters={}, speed=0.0, deflection=(0.0, 0.0, 0.0, 0.0, 0.0))  # at rest: only rounding
@given(
    parameters=scaled_parameters(TireModel, SAMPLED),
    speed=st.floats(0.0, 40.0),
    deflection=st.tuples(*(st.floats(-1.0, 1.0) for _ in range(5))),
)
def test_energy_falls_by_what_the_dampers_dissipate(parameters, speed, deflection):
    """Released with ring and hub spinning together: the torsional damper (cvtheta 10 kN.m.s/rad on
    the hub's 0.5 kg.m2) relaxes their relative spin in ~40 us, faster than any step samples the
    power, so that motion starts from zero; it still follows from the displaced ring."""
    model = TireModel({**parameters, **UNIFORM, "max_substep": MAX_STEP})
    step = sampling_step(model)
    inputs = model.default_inputs() | {"speed": speed}
    x = model.initial_state(0.0, inputs)
    phi_h, phi_t, u_z, spin_rate, u_z_rate = deflection
    x[I["phi_H"]], x[I["phi_T"]], x[I["u_z"]] = 1e-3 * phi_h, 1e-3 * phi_t, 1e-3 * u_z  # rad, rad, m
    x[I["phi_H_rate"]] = x[I["phi_T_rate"]] = 0.5 * spin_rate  # rad/s
    x[I["u_z_rate"]] = 0.2 * u_z_rate  # m/s
    start = model.energy(x, inputs)
    dissipated, power = 0.0, dissipated_power(model, x)
    for n in range(math.ceil(DURATION / step)):
        x = model.step(n * step, x, inputs, step)
        after = dissipated_power(model, x)
        dissipated += 0.5 * step * (power + after)  # trapezoid over the step
        power = after
    end = model.energy(x, inputs)
    # to the integrator's tolerance: 0.5 % of the energy released, TR-BDF2 and the trapezoid; a
    # release from (next to) rest has only rounding to show: ENERGY_ROUNDING below any release
    assert start - end == pytest.approx(dissipated, rel=5e-3, abs=1e-9 * abs(start) + ENERGY_ROUNDING)
