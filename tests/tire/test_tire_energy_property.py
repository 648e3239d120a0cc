"""Energy balance of the tire over random tires within the declared ranges (hypothesis).

Uniform tire, hub fixed, spinning at a random speed, released from a random deflection: no input
does work (the hub does not move; the mean spin is prescribed, and a uniform ring's energy
relative to steady rolling does not depend on it), so the mechanical energy (``TireModel.energy``:
perturbation kinetic energy, sidewall and contact springs, Maxwell springs) falls by exactly what
the dampers and the Maxwell dashpots dissipate, written out here from the element laws:
``cvx (R phi_T')^2 + (cvz + cT) u_z'^2 + cvtheta (phi_T' - phi_H')^2 + sum F_i^2 / c_i``.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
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
STEP, STEPS = 5e-5, 200  # 10 ms; the radial damping decays at (cvz + cT) / mT = 1500 1/s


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
@given(
    parameters=scaled_parameters(TireModel, SAMPLED),
    speed=st.floats(0.0, 40.0),
    deflection=st.tuples(*(st.floats(-1.0, 1.0) for _ in range(5))),
)
def test_energy_falls_by_what_the_dampers_dissipate(parameters, speed, deflection):
    """Released with ring and hub spinning together: the torsional damper (cvtheta 10 kN.m.s/rad on
    the hub's 0.5 kg.m2) relaxes their relative spin in ~40 us, faster than any step samples the
    power, so that motion starts from zero; it still follows from the displaced ring."""
    model = TireModel({**parameters, **UNIFORM, "max_substep": STEP})
    inputs = model.default_inputs() | {"speed": speed}
    x = model.initial_state(0.0, inputs)
    phi_h, phi_t, u_z, spin_rate, u_z_rate = deflection
    x[I["phi_H"]], x[I["phi_T"]], x[I["u_z"]] = 1e-3 * phi_h, 1e-3 * phi_t, 1e-3 * u_z  # rad, rad, m
    x[I["phi_H_rate"]] = x[I["phi_T_rate"]] = 0.5 * spin_rate  # rad/s
    x[I["u_z_rate"]] = 0.2 * u_z_rate  # m/s
    start = model.energy(x, inputs)
    dissipated, power = 0.0, dissipated_power(model, x)
    for n in range(STEPS):
        x = model.step(n * STEP, x, inputs, STEP)
        after = dissipated_power(model, x)
        dissipated += 0.5 * STEP * (power + after)  # trapezoid over the step
        power = after
    end = model.energy(x, inputs)
    # to the integrator's tolerance: 0.5 % of the energy released, TR-BDF2 and the trapezoid at 50 us
    assert start - end == pytest.approx(dissipated, rel=5e-3, abs=1e-9 * start)
