"""Steering unit dynamics: resonance vs tie-rod force (eq. 5.6), linear mode, step independence."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.constants import lbf

from nibble.signals import parabolic_peak
from nibble.studies.steering import MODEL1_TUNED, sine_response, table_model
from nibble.studies.steering_estimates import measured_resonance

RAD2DEG = 180.0 / math.pi


def peak(
    params: dict, amplitude: float, frequencies: np.ndarray, settle: float = 1.2
) -> tuple[float, list[float]]:
    angles = [float(sine_response(params, amplitude, f, settle=settle)["sw_angle"]) for f in frequencies]
    return parabolic_peak(frequencies, angles), angles


@pytest.mark.slow
@pytest.mark.parametrize("force_lbf", (5.0, 10.0, 15.0, 20.0, 25.0, 30.0))
def test_empirical_model_resonance_follows_eq_5_6(force_lbf):
    """friction_model = 0: the sw_angle peak lies within 0.3 Hz of f_n = 21.286 exp(-0.0281 TRF)."""
    target = measured_resonance(force_lbf)
    frequencies = target + np.array([-0.6, -0.3, 0.0, 0.3, 0.6])
    # The estimator starts at zero (not preset) and must find the amplitude itself: settle 2.5 s (5 tau).
    params = {"friction_model": 0, "F_rack_amplitude_start": 0.0}
    f_peak, angles = peak(params, force_lbf * lbf, frequencies, settle=2.5)
    assert 0 < int(np.argmax(angles)) < len(angles) - 1, "peak outside the searched band"
    assert abs(f_peak - target) < 0.3


def linearised_frequencies(params: dict, column_stiffness: float) -> np.ndarray:
    """Natural frequencies [Hz] of eqs. 5.8-5.12 with both frictions replaced by their springs.

    Written out here from the free-body diagrams, independently of the model's Jacobian.
    q = (rack, housing, wheel); the pinion inertia rides on the rack through theta_p = x / r_p.
    """
    p = table_model(params).p
    r = p.r_p
    m = np.diag([p.Mr + p.Ip / r**2, p.Mh, p.Isw])
    k = np.array(
        [
            [p.Ktbar / r**2 + p.Kmesh + p.B / r, -p.Kmesh, -p.Ktbar / r - p.B],
            [-p.Kmesh - p.B / r, p.Kmesh + p.Kh, p.B],
            [-p.Ktbar / r, 0.0, p.Ktbar + p.Kb2 + column_stiffness],
        ]
    )
    eigenvalues = np.linalg.eigvals(np.linalg.solve(m, k))
    return np.sort(np.sqrt(eigenvalues.real)) / (2.0 * math.pi)


def test_linearised_steering_wheel_mode_is_the_wheel_on_its_column_springs():
    """Kmesh2 = Isw (2 pi 13.8 Hz)^2, eq. 5.7 at the 13.8 Hz resonance of the thesis's simulation
    (p. 104): the steering-wheel mode is then the wheel on its column springs alone,
    sqrt((Kmesh2 + Kb2) / Isw) / 2 pi, to 0.01 Hz. The torsion bar adds next to nothing: its far
    end is the light rack held by Kmesh, whose dynamic stiffness at the pinion,
    (Kmesh - (Mr + Ip / r_p^2) w^2) r_p^2, is below 1 % of Kmesh2 there, so the bar's end is free."""
    p = table_model({}).p
    column = p.Isw * (2.0 * math.pi * 13.8) ** 2  # eq. 5.7
    modes = linearised_frequencies({}, column)
    assert modes[0] == pytest.approx(math.sqrt((column + p.Kb2) / p.Isw) / (2.0 * math.pi), abs=0.01)
    w = 2.0 * math.pi * modes[0]
    assert abs((p.Kmesh - (p.Mr + p.Ip / p.r_p**2) * w**2) * p.r_p**2) < 0.01 * column
    assert 400.0 < modes[2] < 550.0  # the stiff housing mode (~470 Hz)


@pytest.mark.parametrize(
    ("params", "column_stiffness"),
    [
        ({"friction_model": 1, "Kmesh2": 451.0}, 451.0),
        ({"friction_model": 1}, 790.0),
        # eq. 5.7 with eq. 5.6 at the 0.5 N (0.11 lbf) amplitude, clamped to the 5 lbf end of its fit
        ({"friction_model": 0}, (2.0 * math.pi * 21.286 * math.exp(-0.0281 * 5.0)) ** 2 * 0.06),
    ],
)
@pytest.mark.slow
def test_small_input_resonance_matches_linearised_eigenfrequency(params, column_stiffness):
    """0.5 N keeps both frictions stuck: the response peak is the linear mode (within 0.2 Hz)."""
    f_linear = linearised_frequencies(params, column_stiffness)[0]
    frequencies = f_linear + np.array([-0.5, -0.25, 0.0, 0.25, 0.5])
    amplitude = 0.5
    f_peak, angles = peak({**params, "F_rack_amplitude_start": 0.0}, amplitude, frequencies)
    assert 0 < int(np.argmax(angles)) < len(angles) - 1
    assert abs(f_peak - f_linear) < 0.2
    # Linear regime: doubling the force doubles the response exactly (friction never slips).
    response = sine_response({**params, "F_rack_amplitude_start": 0.0}, 2 * amplitude, f_peak)
    assert float(response["sw_angle"]) == pytest.approx(2 * max(angles), rel=5e-3)
    assert float(response["f_column"]) < 0.5 * table_model(params).p.fsc


@pytest.mark.slow
def test_stick_slip_model_softens_with_force():
    """friction_model = 1: the resonance falls from ~18 Hz at 5 lbf to ~9 Hz at 30 lbf by slipping."""
    low, low_angles = peak(MODEL1_TUNED, 5 * lbf, np.array([16.0, 17.0, 18.0, 19.0, 20.0]))
    high, high_angles = peak(MODEL1_TUNED, 30 * lbf, np.array([6.5, 7.5, 8.5, 9.5, 10.5]))
    for angles in (low_angles, high_angles):
        assert 0 < int(np.argmax(angles)) < len(angles) - 1
    assert low - high > 6.0
    # The tuned model is within 1.5 Hz of eq. 5.6 at both ends of its range (5 and 30 lbf;
    # nibble/studies/steering.py reports all six forces).
    assert abs(low - measured_resonance(5)) < 1.5
    assert abs(high - measured_resonance(30)) < 1.5


@pytest.mark.parametrize("params", ({"friction_model": 0}, MODEL1_TUNED))
def test_halving_the_communication_step_changes_sw_acc_by_less_than_1_percent(params):
    amplitude, frequency = 15 * lbf, 13.8
    coarse = sine_response(params, amplitude, frequency, dt=1e-3)
    fine = sine_response(params, amplitude, frequency, dt=5e-4)
    assert float(fine["sw_acc"]) == pytest.approx(float(coarse["sw_acc"]), rel=1e-2)
    assert float(fine["sw_angle"]) == pytest.approx(float(coarse["sw_angle"]), rel=1e-2)


def test_fig_5_11_case_magnitudes():
    """15 lbf at 13.8 Hz, friction_model = 0: thesis Fig. 5.11 shows ~1500 deg/s2 and ~8e-5 m.

    Our SW acceleration and rack travel lie within a factor of 2 of the thesis's; the angle is
    ~0.38 deg against the thesis's ~0.15 deg (the steering study's summary explains the difference).
    """
    response = sine_response({"friction_model": 0}, 15 * lbf, 13.8, settle=1.5)
    sw_acc_deg = float(response["sw_acc"]) * RAD2DEG
    sw_angle_deg = float(response["sw_angle"]) * RAD2DEG
    assert 1500.0 / 2 < sw_acc_deg < 1500.0 * 2
    assert 8e-5 / 2 < float(response["y_rack"]) < 8e-5 * 2
    # Steady sinusoid: acceleration amplitude = omega^2 x angle amplitude.
    assert sw_acc_deg == pytest.approx((2 * math.pi * 13.8) ** 2 * sw_angle_deg, rel=1e-2)
