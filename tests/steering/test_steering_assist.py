"""The hydraulic assist against hand results: the pinion's 1/(1+N) share of a quasi-static rack
force, the first-order lag's response to a sinusoidal windup, the valve curve's linear range and
saturation, and the self-excitation that a high valve gain with a lag gives the rack."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.constants import lbf

from fmus.common.errors import InvalidValueError
from fmus.steering import generated as gen
from fmus.steering.equations import N_STATES, SteeringModel
from nibble.studies.steering import table_model

#: The lag's state in the state vector.
I_ASSIST = gen.STATE_NAMES.index("assist_force_lagged")


def boost_gain(model: SteeringModel, ratio: float) -> float:
    """The on-centre gain B [N/rad] of a boost ratio N: N times the torsion bar's rack force per
    radian of windup, Ktbar / r_p."""
    return ratio * model.p.Ktbar / model.p.r_p


def hold(model: SteeringModel, force: float, ramp: float = 0.3, stop: float = 1.5) -> dict[str, float]:
    """Outputs after ``force`` is ramped in over ``ramp`` s and held until ``stop`` s (1 ms steps)."""
    x = model.initial_state(0.0, {"F_rack": 0.0})
    dt = 1e-3
    for i in range(round(stop / dt)):
        x = model.step(i * dt, x, {"F_rack": force * min(i * dt / ramp, 1.0)}, dt)
    return model.outputs(stop, x, {"F_rack": force})


@pytest.mark.parametrize(
    ("ratio", "tau", "force_lbf", "stop"),
    [
        *((ratio, 0.0, 10.0, 1.5) for ratio in (0.0, 1.0, 2.0, 3.0)),
        *((ratio, 0.01, 10.0, 1.5) for ratio in (1.0, 2.0, 3.0)),
        (0.0, 0.0, 40.0, 6.0),  # the column slips: its creep settles in seconds
        (2.0, 0.01, 40.0, 3.0),
    ],
)
def test_the_pinion_carries_one_over_one_plus_n_of_a_quasi_static_rack_force(ratio, tau, force_lbf, stop):
    """Statics of the rack: F_rack - f_rh + F_a + T_tb / r_p = 0 with F_a = B windup =
    N (Ktbar / r_p) windup and T_tb / r_p = (Ktbar / r_p) windup, so the pinion carries
    -(F_rack - f_rh) / (1 + N) and the assist N times that; the lag changes no static force. At
    10 lbf nothing slips and the rack-housing friction f_rh takes a few per cent; at 40 lbf the
    column slips without an assist and f_rh reaches its break-away force."""
    model = SteeringModel()  # the F-150 defaults: stick-slip friction, the K&C column
    # a column break-away of 0.5 N.m: 10 lbf (0.35 N.m on the pinion) sticks even without an assist
    model = SteeringModel({"B": boost_gain(model, ratio), "assist_time_constant": tau, "fsc": 0.5})
    force = force_lbf * lbf
    out = hold(model, force, stop=stop)
    carried = force - out["f_rack_housing"]
    assert out["pinion_force"] == pytest.approx(-carried / (1.0 + ratio), rel=1e-4)
    assert out["assist_force"] == pytest.approx(ratio * out["pinion_force"], rel=1e-4, abs=1e-9)
    assert abs(out["torsion_bar_windup"]) < model.p.assist_linear_windup  # on the linear curve
    if force_lbf == 10.0:
        assert abs(out["f_rack_housing"]) < 0.05 * force


@pytest.mark.parametrize("ratio", (0.0, 2.0))
def test_stuck_statics_with_the_assist_is_the_hand_compliance(ratio):
    """Both frictions stuck (10 N): torsion bar in series with the grounded column springs,
    ks = Ktbar Kg / (Ktbar + Kg), Kg = Kb2 + Kmesh2, stiffens the rack's path to the wheel to
    (1 + N) ks / r_p^2 with the assist; the rack-housing spring Kmesh reaches the housing mount
    Kh, which also takes the assist's reaction N ks y_rack / r_p^2. Rack:
    F = Kh y_housing + ks y_rack / r_p^2, housing: Kh y_h = Kmesh (y_r - y_h) + N ks y_r / r_p^2."""
    model = SteeringModel()
    model = SteeringModel({"B": boost_gain(model, ratio)})
    p, force = model.p, 10.0
    out = hold(model, force, ramp=0.2, stop=2.5)
    kg = p.Kb2 + p.Kmesh2
    ks = p.Ktbar * kg / (p.Ktbar + kg)
    column = ks / p.r_p**2
    housing_per_rack = (p.Kmesh + ratio * column) / (p.Kmesh + p.Kh)
    y_rack = force / (p.Kh * housing_per_rack + column)
    assert out["y_rack"] == pytest.approx(y_rack, rel=2e-3)
    assert out["y_housing"] == pytest.approx(housing_per_rack * y_rack, rel=2e-3)
    assert -out["pinion_force"] == pytest.approx(column * y_rack, rel=2e-3)


@pytest.mark.parametrize("frequency", (5.0, 14.0, 50.0))
def test_the_lag_follows_a_sinusoidal_windup_as_a_first_order_filter(frequency):
    """tau dF/dt = B w - F under w = w0 sin(omega t): in steady state F = B w0 / sqrt(1 + (omega
    tau)^2) sin(omega t - atan(omega tau)). The windup is prescribed through sw_angle (y_rack = 0)
    and the lag's rate taken from the unit's equations; RK4, 400 steps a period."""
    tau, w0 = 0.01, 0.2 * math.pi / 180.0  # well inside the linear range
    model = SteeringModel()
    model = SteeringModel({"B": boost_gain(model, 2.0), "assist_time_constant": tau})
    omega = 2.0 * math.pi * frequency
    x = np.zeros(N_STATES)

    def rate(t: float, f: float) -> float:
        x[gen.STATE_NAMES.index("sw_angle")], x[I_ASSIST] = w0 * math.sin(omega * t), f
        return float(model.derivatives(t, x, {"F_rack": 0.0})[I_ASSIST])

    steps, settle = 400, max(12, math.ceil(20.0 * tau * frequency))  # 20 tau of transient
    dt = 1.0 / frequency / steps
    f, t, sine, cosine = 0.0, 0.0, 0.0, 0.0
    for i in range((settle + 1) * steps):
        k1 = rate(t, f)
        k2 = rate(t + dt / 2, f + dt / 2 * k1)
        k3 = rate(t + dt / 2, f + dt / 2 * k2)
        k4 = rate(t + dt, f + dt * k3)
        f, t = f + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4), (i + 1) * dt
        if i >= settle * steps:  # project the last period on sin and cos (rectangle rule, exact)
            sine += 2.0 / steps * f * math.sin(omega * t)
            cosine += 2.0 / steps * f * math.cos(omega * t)
    amplitude, phase = math.hypot(sine, cosine), math.atan2(cosine, sine)
    gain = boost_gain(model, 2.0)
    assert amplitude == pytest.approx(gain * w0 / math.sqrt(1.0 + (omega * tau) ** 2), rel=1e-6)
    assert phase == pytest.approx(-math.atan(omega * tau), abs=1e-6)


def _static_curve(model: SteeringModel, windups: np.ndarray) -> np.ndarray:
    """The assist force without lag at each windup (through sw_angle, the rack at rest)."""
    x = np.zeros(N_STATES)
    i_sw = gen.STATE_NAMES.index("sw_angle")
    forces = []
    for w in windups:
        x[i_sw] = w
        forces.append(model.outputs(0.0, x, {"F_rack": 0.0})["assist_force"])
    return np.array(forces)


def test_the_valve_curve_is_linear_to_its_knee_and_saturates_smoothly_above():
    """Exactly B windup up to assist_linear_windup; above it continuous in value and slope (C1),
    rising, below assist_force_max and approaching it; odd in the windup."""
    model = SteeringModel()
    gain = boost_gain(model, 2.0)
    model = SteeringModel({"B": gain, "assist_force_max": 1000.0, "assist_time_constant": 0.0})
    knee, f_max = model.p.assist_linear_windup, model.p.assist_force_max
    assert knee == pytest.approx(math.radians(1.0), rel=1e-15)  # the thesis's "about one degree"
    inside = np.linspace(-knee, knee, 41)
    np.testing.assert_allclose(_static_curve(model, inside), gain * inside, rtol=1e-14, atol=0.0)
    above = knee * np.array([1.0 + 1e-9, 1.5, 2.0, 4.0, 10.0, 50.0])
    forces = _static_curve(model, above)
    assert np.all(np.diff(forces[:-1]) > 0.0) and np.all(forces[:-1] < f_max)
    assert forces[-1] <= f_max and forces[-1] == pytest.approx(f_max, rel=1e-6)  # tanh rounds to 1
    h = 1e-8
    at, right, left = _static_curve(model, [knee, knee + h, knee - h])
    assert at == pytest.approx(gain * knee, rel=1e-15) and forces[0] == pytest.approx(at, rel=1e-8)
    assert (right - at) / h == pytest.approx(gain, rel=1e-5)
    assert (at - left) / h == pytest.approx(gain, rel=1e-5)
    np.testing.assert_allclose(_static_curve(model, -above), -forces, rtol=1e-15)


def test_without_lag_the_state_rests_and_the_static_curve_acts():
    model = SteeringModel()
    model = SteeringModel({"B": boost_gain(model, 2.0), "assist_time_constant": 0.0})
    x = np.zeros(N_STATES)
    x[gen.STATE_NAMES.index("sw_angle")], x[I_ASSIST] = 1e-3, 123.0
    u = {"F_rack": 0.0}
    assert model.derivatives(0.0, x, u)[I_ASSIST] == 0.0
    assert model.outputs(0.0, x, u)["assist_force"] == pytest.approx(model.p.B * 1e-3, rel=1e-15)
    assert np.all(model.jacobian(0.0, x, u)[I_ASSIST] == 0.0)


@pytest.mark.parametrize(("ratio", "stable"), ((2.0, True), (10.0, False)))
def test_a_high_valve_gain_with_a_lag_makes_the_rack_self_excite(ratio, stable):
    """SAE 2003-01-0580: a high steering valve gain makes a hydraulic rack vibrate by itself. With
    a 10 ms lag the assist, a force that follows the windup late, feeds the rack-pinion mode on the
    torsion bar (~100 Hz): stable at a boost ratio of 2, unstable at 10 (Table 5.1's column)."""
    model = table_model({"friction_model": 1})
    model = table_model({"friction_model": 1, "B": boost_gain(model, ratio), "assist_time_constant": 0.01})
    eigenvalues = np.linalg.eigvals(model.jacobian(0.0, np.zeros(N_STATES), {"F_rack": 0.0}))
    oscillating = eigenvalues[eigenvalues.imag > 2.0 * math.pi * 50.0]
    rack_mode = oscillating[np.argmin(abs(oscillating.imag - 2.0 * math.pi * 120.0))]
    assert (rack_mode.real < 0.0) == stable
    assert (max(eigenvalues.real) <= 1e-9) == stable


def test_the_linear_range_must_end_below_the_maximum_force():
    with pytest.raises(InvalidValueError) as caught:
        SteeringModel({"B": 30000.0, "assist_force_max": 500.0})  # 1 degree gives 524 N
    assert caught.value.name == "assist_force_max"
    assert "> B * assist_linear_windup = 523.599 N" in str(caught.value)
    with pytest.raises(InvalidValueError, match="assist_time_constant"):
        SteeringModel({"assist_time_constant": -0.001})
