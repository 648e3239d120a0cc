"""Column element: the thesis's slip threshold, and the energy the stick-slip column friction
dissipates per cycle against the describing function of a Jenkins element."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.constants import lbf

from fmus.steering.equations import I_W_SW, I_Z_RP, N_STATES
from nibble.studies.steering import sine_response, table_model


def test_thesis_slip_threshold_limits_the_column_spring_to_fsc():
    """friction_model 0 with empirical_column_slip: the spring torque never exceeds fsc."""
    params = {"friction_model": 0, "empirical_column_slip": True, "Csc": 0.0}
    response = sine_response(params, 15 * lbf, 13.8, settle=1.0, keep=True)
    model = table_model(params)
    torque = np.abs(response["series"]["f_column"])
    assert torque.max() <= model.p.fsc * (1.0 + 1e-6)
    assert torque.max() > 0.9 * model.p.fsc  # and it does reach the threshold: it slips
    stuck = sine_response({"friction_model": 0, "Csc": 0.0}, 15 * lbf, 13.8, settle=1.0)
    assert stuck["f_column"] > 2.0 * model.p.fsc


def _cycle_energy(ratio: float, amplitude: float, omega: float, n: int = 4000) -> float:
    """Energy dissipated in the last of three cycles of theta = A sin(w t) by the stick-slip
    model's column element (spring Kmesh2 in series with the elasto-plastic slider of break-away
    fsc), RK4 on its deflection z with the rate of the unit's equations at sw_rate = theta'."""
    model = table_model({"friction_model": 1, "friction_breakaway_ratio": ratio})
    stiffness = model.p.Kmesh2
    dt = 2.0 * math.pi / omega / n
    x = np.zeros(N_STATES)
    z, energy = 0.0, 0.0

    def rate(t: float, z_: float) -> float:
        x[I_W_SW], x[I_Z_RP] = amplitude * omega * math.cos(omega * t), z_
        return float(model.derivatives(t, x, {"F_rack": 0.0})[I_Z_RP])

    for cycle in range(3):
        for i in range(n):
            t = (cycle * n + i) * dt
            k1 = rate(t, z)
            k2 = rate(t + dt / 2, z + dt / 2 * k1)
            k3 = rate(t + dt / 2, z + dt / 2 * k2)
            k4 = rate(t + dt, z + dt * k3)
            z_new = z + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
            if cycle == 2:  # torque K z times the increment of theta (trapezoid)
                d_theta = amplitude * (math.sin(omega * (t + dt)) - math.sin(omega * t))
                energy += 0.5 * stiffness * (z + z_new) * d_theta
            z = z_new
    return energy


@pytest.mark.parametrize("amplitude_factor", (2.0, 5.0))
def test_column_friction_dissipates_the_jenkins_describing_function_energy(amplitude_factor):
    """A spring K in series with a Coulomb slider F under theta = A sin(w t), A > F / K, dissipates
    4 F (A - F / K) per cycle (equivalent viscous damping E / (pi w A^2)). The elasto-plastic slider
    with its elastic limit near the break-away deflection (ratio 0.98) is that element."""
    model = table_model({"friction_model": 1})
    k, f = model.p.Kmesh2, model.p.fsc
    amplitude = amplitude_factor * f / k
    energy = _cycle_energy(0.98, amplitude, 2.0 * math.pi * 13.0)
    assert energy == pytest.approx(4.0 * f * (amplitude - f / k), rel=0.03)


def test_column_friction_below_its_elastic_limit_is_a_lossless_spring():
    model = table_model({"friction_model": 1})
    k, f, ratio = model.p.Kmesh2, model.p.fsc, model.p.friction_breakaway_ratio
    energy = _cycle_energy(ratio, 0.9 * ratio * f / k, 2.0 * math.pi * 13.0)
    assert abs(energy) < 1e-9 * f * f / k
