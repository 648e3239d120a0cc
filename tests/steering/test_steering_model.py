"""Steering unit equations: rest, statics, energy, Jacobian, signs and parameter checks."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fmus.common.errors import InvalidValueError
from fmus.steering.equations import (
    I_F_VAR,
    I_SW,
    I_V_HOUSING,
    I_V_RACK,
    I_W_SW,
    I_Y_HOUSING,
    I_Y_RACK,
    I_Z_RH,
    I_Z_RP,
    N_STATES,
    SteeringModel,
)
from nibble.studies.steering import MODEL1_TUNED, table_model

MODELS = ({"friction_model": 0}, {"friction_model": 1}, MODEL1_TUNED)


def simulate(model: SteeringModel, force, stop: float, dt: float = 1e-3):
    """States and outputs at every communication point for F_rack = force(t) held over each step."""
    x = model.initial_state(0.0, {"F_rack": force(0.0)})
    states = [x]
    outputs = [model.outputs(0.0, x, {"F_rack": force(0.0)})]
    for i in range(int(round(stop / dt))):
        t = i * dt
        x = model.step(t, x, {"F_rack": force(t)}, dt)
        states.append(x)
        outputs.append(model.outputs(t + dt, x, {"F_rack": force(t + dt)}))
    return np.array(states), outputs


@pytest.mark.parametrize("params", MODELS)
def test_zero_input_keeps_every_output_exactly_at_rest(params):
    model = table_model(params)
    _, outputs = simulate(model, lambda t: 0.0, 0.5)
    first = outputs[0]
    for name in first:
        values = [o[name] for o in outputs]
        assert all(v == first[name] for v in values), name
        if name not in ("Kmesh2_active",):
            assert first[name] == 0.0, name


def static_solution(model: SteeringModel, force: float, k_col: float) -> dict[str, float]:
    """Hand-derived static deflection with both frictions stuck.

    Column path: torsion bar Ktbar in series with the grounded column springs Kg = Kb2 + Kmesh2,
    ``Ks = Ktbar Kg / (Ktbar + Kg)``, acting at the rack as ``Ks / r_p^2``; the torsion-bar torque is
    ``T = -Ks y_rack / r_p`` and the windup ``T / Ktbar``. Rack-housing spring Kmesh carries the
    rest of the force into the housing bushing Kh (the boost B windup is a rack-housing pair).
    """
    p = model.p
    kg = p.Kb2 + k_col
    ks = p.Ktbar * kg / (p.Ktbar + kg)
    # Housing: Kh y_h = Kmesh (x - y_h) + B Ks x / (r_p Ktbar); rack+housing: F = Kh y_h + Ks x / r_p^2.
    housing_per_rack = (p.Kmesh + p.B * ks / (p.r_p * p.Ktbar)) / (p.Kmesh + p.Kh)
    y_rack = force / (p.Kh * housing_per_rack + ks / p.r_p**2)
    torque = -ks * y_rack / p.r_p
    sw_angle = -torque / kg
    return {"y_rack": y_rack, "y_housing": housing_per_rack * y_rack, "sw_angle": sw_angle}


@pytest.mark.parametrize("params", MODELS)
def test_static_deflection_matches_hand_computed_compliance(params):
    model = table_model(params)
    force = 10.0
    # Ramp in over 0.2 s so nothing slips, then hold until the ~14-21 Hz modes have decayed.
    states, outputs = simulate(model, lambda t: force * min(t / 0.2, 1.0), 2.5)
    final = outputs[-1]
    # Column stiffness in use (model 0: eq. 5.7 at the decayed amplitude estimate of the ramp).
    expected = static_solution(model, force, final["Kmesh2_active"])
    for name, value in expected.items():
        assert final[name] == pytest.approx(value, rel=2e-3), name
    # Rack +Y turns the steering wheel CCW (positive), as the pinion: documented sign convention.
    assert final["y_rack"] > 0.0 and final["sw_angle"] > 0.0 and final["pinion_angle"] > final["sw_angle"]
    assert abs(final["f_column"]) < 0.5 * model.p.fsc and abs(final["f_rack_housing"]) < 0.5 * model.p.fr


def test_column_friction_slips_at_its_break_away_torque():
    """A steady rack force beyond the column break-away: the friction torque saturates at fsc (model 1)."""
    model = table_model({"friction_model": 1})
    p = model.p
    force = 400.0
    _, outputs = simulate(model, lambda t: force * min(t / 0.3, 1.0), 3.0)
    column = np.array([o["f_column"] for o in outputs])
    # While slipping the spring sits at its break-away deflection: torque exactly fsc, never more.
    assert column.max() == pytest.approx(p.fsc, rel=1e-9)
    final = outputs[-1]
    # The wheel settles with a slight elastic unload of the spring (path-dependent stick position).
    assert final["f_column"] == pytest.approx(p.fsc, rel=1e-2)
    # Statics: the torsion-bar torque is carried by the soft bushing Kb2 plus the friction torque.
    torque_pinion = -p.Ktbar * final["torsion_bar_windup"]
    assert torque_pinion == pytest.approx(p.Kb2 * final["sw_angle"] + final["f_column"], rel=1e-4)
    # Far larger steering-wheel angle than the stuck column spring would allow.
    assert final["sw_angle"] > 20.0 * p.fsc / p.Kmesh2


def power_terms(model: SteeringModel, x: np.ndarray, force: float) -> dict[str, float]:
    """Input power, stored energy and dissipated power at one state (written out from the physics)."""
    p = model.p
    y_r, y_h, th, v_r, v_h, w, z_rh, z_rp = x[:8]
    rates = model.derivatives(0.0, x, {"F_rack": force})
    dz_rh, dz_rp = rates[I_Z_RH], rates[I_Z_RP]
    k_col = model.outputs(0.0, x, {"F_rack": force})["Kmesh2_active"]
    windup = th - y_r / p.r_p
    windup_rate = w - v_r / p.r_p
    v_rel = v_r - v_h
    kinetic = 0.5 * (p.Mr + p.Ip / p.r_p**2) * v_r**2 + 0.5 * p.Mh * v_h**2 + 0.5 * p.Isw * w**2
    potential = 0.5 * (p.Ktbar * windup**2 + p.Kb2 * th**2 + p.Kh * y_h**2)
    potential += 0.5 * (p.Kmesh * z_rh**2 + k_col * z_rp**2)
    f_rh = p.Kmesh * z_rh
    f_rp = k_col * z_rp + p.Csc * dz_rp
    viscous = p.Cd * v_rel**2 + p.Ch * v_h**2 + p.Ctbar * windup_rate**2 + p.Cb2 * w**2 + p.Csc * dz_rp**2
    column_slider = f_rp * (w - dz_rp)
    rack_slider = f_rh * (v_rel - dz_rh)
    # Input: tie-rod force and the assist pair (an external hydraulic power source).
    supplied = force * v_r + model.outputs(0.0, x, {"F_rack": force})["assist_force"] * v_rel
    return {
        "supplied": supplied,
        "stored": kinetic + potential,
        "dissipated": viscous + column_slider + rack_slider,
        "column_slider": column_slider,
        "k_col": k_col,
        "z_rp": z_rp,
    }


@pytest.mark.parametrize(
    "params", ({"friction_model": 1}, {"friction_model": 0, "F_rack_amplitude_start": 133.0})
)
def test_energy_balance_with_stick_slip(params):
    """Work of F_rack (+ boost) = change of stored energy + viscous and friction dissipation."""
    amplitude, frequency, dt = 133.0, 12.0, 2.5e-4
    model = table_model({**params, "max_substep": dt})

    def force(t: float) -> float:
        return amplitude * math.sin(2.0 * math.pi * frequency * t)

    states, _ = simulate(model, force, 0.6, dt)
    supplied = dissipated = column = parametric = 0.0
    for i in range(len(states) - 1):
        held = force(i * dt)  # F_rack is held over each step
        a = power_terms(model, states[i], held)
        b = power_terms(model, states[i + 1], held)
        supplied += 0.5 * dt * (a["supplied"] + b["supplied"])
        dissipated += 0.5 * dt * (a["dissipated"] + b["dissipated"])
        column += 0.5 * dt * (a["column_slider"] + b["column_slider"])
        # A changing stiffness (model 0) changes the spring energy by 1/2 dK z^2 without doing work.
        parametric += 0.5 * (b["k_col"] - a["k_col"]) * (0.5 * (a["z_rp"] + b["z_rp"])) ** 2
    stored_change = (
        power_terms(model, states[-1], 0.0)["stored"] - power_terms(model, states[0], 0.0)["stored"]
    )
    residual = supplied - (stored_change - parametric) - dissipated
    assert supplied > 0.0
    assert abs(residual) < 5e-3 * supplied
    if params["friction_model"] == 1:
        # The column slider takes a real share of the dissipation (so a wrong sign would show).
        assert column > 0.2 * dissipated
    else:
        assert column == pytest.approx(0.0, abs=1e-12)


def test_sw_acc_is_the_equation_acceleration():
    """sw_acc comes from the equations: it matches the derivative of sw_rate, also while slipping."""
    dt = 2.5e-4
    model = table_model({"friction_model": 1, "max_substep": dt})
    _, outputs = simulate(model, lambda t: 100.0 * math.sin(2.0 * math.pi * 12.0 * t), 0.3, dt)
    rate = np.array([o["sw_rate"] for o in outputs])
    acc = np.array([o["sw_acc"] for o in outputs])
    differenced = (rate[2:] - rate[:-2]) / (2 * dt)
    scale = np.abs(acc).max()
    assert scale > 1.0
    assert np.abs(differenced - acc[1:-1]).max() < 0.03 * scale


def state_samples(model: SteeringModel) -> list[np.ndarray]:
    """States with the sliders stuck, inside the break-away band while loading, and unloading."""
    zr, zp = model.p.fr / model.p.Kmesh, model.p.fsc / model.p.Kmesh2  # break-away deflections
    band = 0.5 * (1.0 + model.p.friction_breakaway_ratio)  # halfway between z_ba and z_ss
    # psi, its rate, lagged slip and turn slip of the right corner; the lagged assist force
    rest = [2e-4, 1e-2, 1e-4, 1e-3, 4.0]
    return [
        np.array([1e-5, 1e-7, 2e-3, 1e-3, 1e-5, 0.1, 0.1 * zr, 0.1 * zp, 2.0, 300.0, *rest]),
        np.array([1e-4, 1e-7, 3e-3, 2e-3, 1e-5, 0.05, band * zr, band * zp, -3.0, 2000.0, *rest]),
        np.array([-1e-4, 2e-7, -3e-3, 2e-3, -1e-5, 0.05, -band * zr, -band * zp, 1.0, 50.0, *rest]),
        np.array([1e-4, 1e-7, 3e-3, 2e-3, 1e-5, 0.05, 1.01 * zr, 1.01 * zp, -3.0, 2000.0, *rest]),
    ]


#: The hydraulic assist: off (Table 5.1's B), a boost ratio of 2 with a 10 ms lag, and one without
#: lag whose linear range ends below the samples' windups (0.6 and 11 mrad) and saturates at 50 N.
ASSISTS = {
    "table_5_1": {},
    "lagged": {"B": 2 * 108.28 / 7.23e-3, "assist_time_constant": 0.01},
    "saturating": {"B": 2 * 108.28 / 7.23e-3, "assist_linear_windup": 1e-4, "assist_force_max": 50.0},
}


@pytest.mark.parametrize("assist", ASSISTS.values(), ids=ASSISTS.keys())
@pytest.mark.parametrize("opposite_corner", (False, True))
@pytest.mark.parametrize("friction_model", (0, 1))
@pytest.mark.parametrize("sample", range(4))
def test_analytic_jacobian_matches_finite_differences(friction_model, sample, opposite_corner, assist):
    model = table_model({"friction_model": friction_model, "opposite_corner": opposite_corner, **assist})
    x = state_samples(model)[sample]
    u = {"F_rack": 40.0}
    analytic = model.jacobian(0.0, x, u)
    numeric = np.empty_like(analytic)
    for i in range(x.size):  # central differences, step relative to each state's own size
        h = 1e-5 * abs(x[i])
        up, down = x.copy(), x.copy()
        up[i] += h
        down[i] -= h
        numeric[:, i] = (model.derivatives(0.0, up, u) - model.derivatives(0.0, down, u)) / (2.0 * h)
    scale = np.abs(numeric).max(axis=1, keepdims=True) + 1e-12
    assert (np.abs(analytic - numeric) / scale).max() < 1e-5


def test_state_layout_names():
    names = [s.name for s in SteeringModel.STATES]
    assert names[I_Y_RACK] == "y_rack" and names[I_Y_HOUSING] == "y_housing" and names[I_SW] == "sw_angle"
    assert names[I_V_RACK] == "vy_rack" and names[I_V_HOUSING] == "vy_housing" and names[I_W_SW] == "sw_rate"
    assert names[I_F_VAR] == "F_rack_variance"
    assert set(table_model().outputs(0.0, np.zeros(N_STATES), {"F_rack": 0.0})) == {
        s.name for s in SteeringModel.OUTPUTS
    }


@pytest.mark.parametrize(
    ("name", "value", "limit"),
    [
        ("Mr", 0.0, ">= 5.38e-06 kg"),
        ("Mh", -1.0, ">= 7.67e-06 kg"),
        ("Isw", 0.0, ">= 6e-08 kg.m2"),
        ("Ip", -1e-5, ">= 1e-11 kg.m2"),
        ("r_p", 0.0, ">= 7.856e-09 m"),
        ("Kh", -1.0, ">= 0 N/m"),
        ("Ktbar", -5.0, ">= 0 N.m/rad"),
        ("Kmesh", 0.0, ">= 0.040671 N/m"),
        ("Cd", -30.0, ">= 0 N.s/m"),
        ("Cb2", -0.1, ">= 0 N.m.s/rad"),
        ("Csc", -0.2, ">= 0 N.m.s/rad"),
        ("fsc", 0.0, ">= 2.938e-07 N.m"),  # 1e-6 of the default, as the others
        ("friction_model", 2, "one of [0, 1]"),
        ("friction_model", 0.5, "an integer"),
        ("Isw", math.nan, "a finite number"),
    ],
)
def test_invalid_parameters_raise_naming_variable_and_limit(name, value, limit):
    with pytest.raises(InvalidValueError) as caught:
        table_model({name: value})
    assert caught.value.name == name
    assert limit in str(caught.value)
    assert name in str(caught.value)


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf])
def test_non_finite_input_raises(value):
    model = table_model()
    with pytest.raises(InvalidValueError) as caught:
        model.check_inputs({"F_rack": value})
    assert caught.value.name == "F_rack"
    assert "finite" in str(caught.value)
