"""The steering equations against hand results that do not come from the equations themselves:
the elasto-plastic slider's closed form on both interfaces and in each friction variant, the
eq. 5.6/5.7 column stiffness with its clamp, and the linearised steering-wheel mode (13.83 Hz
with Table 5.1's values) from a hand two-degree-of-freedom formula, with and without the hands."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.constants import lbf

from fmus.steering import generated as gen
from fmus.steering.equations import I_F_VAR, I_W_SW, I_Z_RH, I_Z_RP, N_STATES
from nibble.studies.steering import table_model

HANDS = {"hand_inertia": 0.03, "hand_damping": 1.2, "hand_stiffness": 4.0}
#: The column variants: the parameters that select each and the slider's break-away torque's
#: stiffness (Kmesh2 for the stick-slip model, eq. 5.7 at the clamped amplitude for the thesis's).
COLUMN_VARIANTS = {
    "stick_slip": {"friction_model": 1},
    "empirical_slip": {"friction_model": 0, "empirical_column_slip": True},
}


def smoothstep_rate(v: float, ratio: float, z_over_zss: float) -> float:
    """Dupont et al. (2002) elasto-plastic slider, loading: dz/dt = v (1 - alpha r), r = |z|/z_ss,
    alpha 0 below the elastic limit ``ratio``, 1 from break-away on, C1 smoothstep between."""
    if z_over_zss <= ratio:
        return v
    s = min((z_over_zss - ratio) / (1.0 - ratio), 1.0)
    return v * (1.0 - s * s * (3.0 - 2.0 * s) * z_over_zss)


def _state(**values: float) -> np.ndarray:
    x = np.zeros(N_STATES)
    for name, value in values.items():
        x[gen.STATE_NAMES.index(name)] = value
    return x


def _eq_5_7(isw: float, force_lbf: float) -> float:
    return (2.0 * math.pi * 21.286 * math.exp(-0.0281 * force_lbf)) ** 2 * isw


@pytest.mark.parametrize("ratio", (0.0, 0.5, 0.9))
@pytest.mark.parametrize("r", (0.3, 0.5, 0.7, 0.95, 1.0, 1.2))
@pytest.mark.parametrize("sign", (1.0, -1.0))
def test_rack_housing_slider_is_the_elasto_plastic_closed_form(ratio, r, sign):
    """Elastic below the elastic limit, sliding at the break-away deflection z_ss = fr / Kmesh
    (dz/dt = 0, force fr; beyond it the spring relaxes back), loading in either direction;
    unloading is elastic."""
    model = table_model({"friction_model": 1, "friction_breakaway_ratio": ratio})
    p = model.p
    z_ss, v_rel = p.fr / p.Kmesh, sign * 0.01
    x = _state(z_rack_housing=sign * r * z_ss, vy_rack=v_rel)
    rates = model.derivatives(0.0, x, {"F_rack": 0.0})
    assert rates[I_Z_RH] == pytest.approx(smoothstep_rate(v_rel, ratio, r), rel=1e-12, abs=1e-18)
    if r == 1.0:  # sliding at the break-away force
        assert rates[I_Z_RH] == 0.0
        assert model.outputs(0.0, x, {"F_rack": 0.0})["f_rack_housing"] == pytest.approx(sign * r * p.fr)
    unloading = model.derivatives(
        0.0, _state(z_rack_housing=sign * r * z_ss, vy_rack=-v_rel), {"F_rack": 0.0}
    )
    assert unloading[I_Z_RH] == -v_rel
    housing = model.derivatives(
        0.0, _state(z_rack_housing=sign * r * z_ss, vy_housing=-v_rel), {"F_rack": 0.0}
    )
    assert housing[I_Z_RH] == rates[I_Z_RH]  # the relative velocity is what loads it


@pytest.mark.parametrize("variant", COLUMN_VARIANTS, ids=COLUMN_VARIANTS.keys())
@pytest.mark.parametrize("r", (0.2, 0.5, 0.8, 1.0, 1.5))
@pytest.mark.parametrize("amplitude_lbf", (2.0, 15.0, 45.0))
def test_column_slider_breaks_away_at_fsc_on_its_stiffness(variant, r, amplitude_lbf):
    """The column slider of both models slides at the torque fsc: at z_ss = fsc / K with K the
    stick-slip model's Kmesh2 or eq. 5.7 at the tie-rod amplitude clamped to 5-30 lbf."""
    model = table_model({**COLUMN_VARIANTS[variant], "friction_breakaway_ratio": 0.5})
    p = model.p
    variance = 0.5 * (amplitude_lbf * lbf) ** 2
    clamped = min(max(amplitude_lbf, 5.0), 30.0)
    k = p.Kmesh2 if variant == "stick_slip" else _eq_5_7(p.Isw, clamped)
    x = _state(z_column=r * p.fsc / k, sw_rate=0.2, F_rack_variance=variance)
    u = {"F_rack": 0.0}
    assert model.outputs(0.0, x, u)["Kmesh2_active"] == pytest.approx(k, rel=1e-12)
    rate = model.derivatives(0.0, x, u)[I_Z_RP]
    assert rate == pytest.approx(smoothstep_rate(0.2, 0.5, r), rel=1e-9, abs=1e-15)
    if r == 1.0:
        torque = model.outputs(0.0, x, u)["f_column"]  # spring torque plus Csc dz/dt = 0
        assert torque == pytest.approx(p.fsc, rel=1e-9)


def test_thesis_column_is_stuck_without_its_slip_threshold():
    """friction_model 0 keeps the column element stuck (dz/dt = sw_rate) at any deflection."""
    model = table_model({"friction_model": 0})
    x = _state(z_column=10.0 * model.p.fsc / model.p.Kmesh2, sw_rate=0.3, F_rack_variance=200.0)
    assert model.derivatives(0.0, x, {"F_rack": 0.0})[I_Z_RP] == 0.3


@pytest.mark.parametrize(("amplitude_lbf", "used_lbf"), ((0.0, 5.0), (1.0, 5.0), (15.0, 15.0), (60.0, 30.0)))
def test_eq_5_6_is_evaluated_inside_its_fitted_5_to_30_lbf(amplitude_lbf, used_lbf):
    model = table_model({"friction_model": 0})
    x = _state(F_rack_variance=0.5 * (amplitude_lbf * lbf) ** 2)
    out = model.outputs(0.0, x, {"F_rack": 0.0})
    assert out["Kmesh2_active"] == pytest.approx(_eq_5_7(model.p.Isw, used_lbf), rel=1e-9)
    assert out["F_rack_amplitude"] == pytest.approx(amplitude_lbf * lbf, rel=1e-12)


def test_column_stiffness_derivative_in_the_newton_matrix():
    """Inside the clamp d(Kmesh2)/d(variance) = -2 softening K / A (eq. 5.6 in A = sqrt(2 var)),
    outside it zero: the entry of the column torque on the wheel is -z dK/dvar / Isw."""
    model = table_model({"friction_model": 0})
    p, z = model.p, 1e-3
    for amplitude_lbf, inside in ((15.0, True), (45.0, False)):
        a = amplitude_lbf * lbf
        x = _state(z_column=z, F_rack_variance=0.5 * a * a)
        k = _eq_5_7(p.Isw, min(amplitude_lbf, 30.0))
        dk = -2.0 * p.fn_softening * k / a if inside else 0.0
        entry = model.jacobian(0.0, x, {"F_rack": 0.0})[I_W_SW, I_F_VAR]
        assert entry == pytest.approx(-z * dk / p.Isw, rel=1e-9, abs=1e-15)


def two_dof_frequency(p, column_stiffness: float, hands: dict[str, float]) -> float:
    """Lower natural frequency [Hz] of rack and steering wheel with the housing held, frictions
    stuck, no damping: mass diag(Mr + Ip/r_p^2, Isw + hands) and stiffness
    [[Kmesh + (Ktbar/r_p + B)/r_p, -(Ktbar/r_p + B)], [-Ktbar/r_p, Ktbar + Kb2 + hands + Kc]]
    (the boost B windup acts on the rack only); omega^2 from the 2x2 characteristic equation."""
    r = p.r_p
    m1, m2 = p.Mr + p.Ip / r**2, p.Isw + hands.get("hand_inertia", 0.0)
    k11, k12 = p.Kmesh + (p.Ktbar / r + p.B) / r, -(p.Ktbar / r + p.B)
    k21, k22 = -p.Ktbar / r, p.Ktbar + p.Kb2 + hands.get("hand_stiffness", 0.0) + column_stiffness
    trace = k11 / m1 + k22 / m2
    det = (k11 * k22 - k12 * k21) / (m1 * m2)
    omega2 = 0.5 * (trace - math.sqrt(trace * trace - 4.0 * det))
    return math.sqrt(omega2) / (2.0 * math.pi)


UNDAMPED = {"Cd": 0.0, "Ch": 0.0, "Cb2": 0.0, "Ctbar": 0.0, "Csc": 0.0}


@pytest.mark.parametrize("hands", ({}, HANDS), ids=("hands_off", "hands_on"))
def test_linearised_steering_wheel_mode_is_the_hand_two_dof_mode(hands):
    """Table 5.1's values with Kmesh2 = (2 pi 13.8)^2 Isw: the steering-wheel mode of the model's
    Newton matrix at rest (frictions stuck, damping off) is the hand 2-DOF formula's, 13.83 Hz
    with the hands off (the housing's 470 Hz mount moves it by < 0.01 %)."""
    column = (2.0 * math.pi * 13.8) ** 2 * 0.06
    params = {
        "friction_model": 1,
        "Kmesh2": column,
        **UNDAMPED,
        **{k: v for k, v in hands.items() if k != "hand_damping"},
    }
    model = table_model(params)
    eigenvalues = np.linalg.eigvals(model.jacobian(0.0, np.zeros(N_STATES), {"F_rack": 0.0}))
    frequencies = sorted(abs(e.imag) / (2.0 * math.pi) for e in eigenvalues if abs(e.imag) > 1.0)
    expected = two_dof_frequency(model.p, column, hands)
    assert frequencies[0] == pytest.approx(expected, rel=1e-4)
    if not hands:
        assert expected == pytest.approx(13.83, abs=0.01)
    else:  # the hands' inertia and stiffness lower the mode
        assert frequencies[0] < 13.0
