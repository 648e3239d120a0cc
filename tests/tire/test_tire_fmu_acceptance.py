"""Tire unit acceptance through FMPy on dist/Tire.fmu (fixed hub unless stated)."""

import math

import numpy as np
import pytest
from fmpy.fmi1 import FMICallException

from master.execution import open_fmu
from nibble.fmu_run import simulate_fmu
from nibble.studies import tire as study
from nibble.studies import tire_estimates
from nibble.studies.tire import SPEED_20MPH, SPEED_70MPH, UNIFORM, first_harmonic, spectral_peak, uniform_tire

P = uniform_tire().p
OUTPUTS = ["Fx_hub", "Fz_hub", "wheel_angle", "Fz_road", "Fy_contact"]
IMBALANCE = {"imbalance_mass": 0.03}
BALANCED = {"imbalance_mass": 0.03, "counterbalance_mass": 0.03 * P.R / P.RH, "counterbalance_angle": math.pi}


def run(fmu, parameters, speed, duration=3.0, step=1e-3, hub=None):
    inputs = (lambda t: {"speed": speed, **hub(t)}) if hub else (lambda t: {"speed": speed})
    parameters = {**UNIFORM, **parameters}
    return simulate_fmu(fmu, duration, step, parameters=parameters, inputs=inputs, outputs=OUTPUTS)


def harmonics(result, revolutions=6):
    angle = result["wheel_angle"]
    mask = angle >= angle[-1] - 2 * math.pi * revolutions
    return {k: first_harmonic(angle[mask], result[k][mask]) for k in ("Fx_hub", "Fz_hub")}


@pytest.fixture(scope="module")
def tire(fmu_path):
    return fmu_path("Tire")


@pytest.fixture(scope="module")
def imbalance_70(tire):
    return run(tire, IMBALANCE, SPEED_70MPH)


def test_imbalance_at_70mph_forces_at_wheel_order_and_of_the_size_m_r_omega2(imbalance_70):
    """Acceptance 1: 30 g at 70 mph. Thesis Fig. 3.18 (Model 5): about +-100 N."""
    r = imbalance_70
    order = SPEED_70MPH / (2 * math.pi * P.R)
    mask = r["time"] >= 1.0
    for name in ("Fx_hub", "Fz_hub"):
        assert spectral_peak(r["time"][mask], r[name][mask]) == pytest.approx(order, rel=0.01)
    h = harmonics(r)
    m_r_omega2 = 0.03 * P.R * (SPEED_70MPH / P.R) ** 2  # 76.9 N
    est_x, est_z = tire_estimates.imbalance_estimate(uniform_tire(IMBALANCE).p, SPEED_70MPH / P.R)
    for name, est in (("Fx_hub", est_x), ("Fz_hub", est_z)):
        amplitude = abs(h[name])
        assert m_r_omega2 / 2 < amplitude < 2 * m_r_omega2, name
        assert amplitude == pytest.approx(est, rel=0.02), name  # sidewall share of m R w^2
    # tangential exceeds radial for a fixed hub (thesis Ch. 3; Stutts et al.)
    assert abs(h["Fx_hub"]) > abs(h["Fz_hub"])
    # the static load stays the mean of Fz_hub; the force is in phase with the rotating mass:
    # mass at the bottom (wheel_angle = 0 mod 2 pi) pulls the spindle down
    assert np.mean(r["Fz_hub"][mask]) == pytest.approx(P.Fz_static, abs=1.0)
    assert abs(np.angle(-h["Fz_hub"])) < 0.3


def test_halving_the_communication_step_changes_first_harmonics_below_half_a_percent(tire, imbalance_70):
    fine = harmonics(run(tire, IMBALANCE, SPEED_70MPH, step=5e-4))
    coarse = harmonics(imbalance_70)
    for name in ("Fx_hub", "Fz_hub"):
        assert abs(fine[name]) == pytest.approx(abs(coarse[name]), rel=0.005)


def test_static_counterbalance_halves_but_cannot_cancel_the_hub_forces(tire):
    """Acceptance 2 at 20 mph: the residual is the share of the ring's imbalance force that goes to
    the road (contact patch; rolling inertia under the no-slip constraint), not to the hub."""
    unbalanced = harmonics(run(tire, IMBALANCE, SPEED_20MPH))
    balanced = harmonics(run(tire, BALANCED, SPEED_20MPH))
    est_x, est_z = tire_estimates.balanced_residual_estimate(uniform_tire(BALANCED).p, SPEED_20MPH / P.R)
    for name, est in (("Fx_hub", est_x), ("Fz_hub", est_z)):
        assert abs(balanced[name]) < 0.5 * abs(unbalanced[name]), name
        assert abs(balanced[name]) > 0.01 * abs(unbalanced[name]), name  # not cancelled
        assert abs(balanced[name]) == pytest.approx(est, rel=0.25), name


def test_radial_runout_force_is_runout_times_series_dynamic_stiffness(tire):
    """Acceptance 3: 0.5 mm at 20 mph."""
    params = {"runout_amplitude": 5e-4, "runout_phase": 1.0}
    h = harmonics(run(tire, params, SPEED_20MPH))
    expected = tire_estimates.runout_estimate(uniform_tire(params).p, SPEED_20MPH / P.R)  # ~49 N
    assert abs(h["Fz_hub"]) == pytest.approx(expected, rel=0.2)
    # the high point in the contact patch (wheel_angle + runout_phase = 0) pushes the spindle up
    assert abs(np.angle(h["Fz_hub"]) - 1.0) < 0.3


def test_fore_aft_hub_motion_in_phase_with_the_force_raises_it(tire, imbalance_70):
    """Acceptance 5 (cf. Fig. 6.9): the free-rolling wheel has no static fore-aft stiffness at the
    hub, so its reaction to hub motion is inertial, (2 mT + I_H / R^2) w^2 x in phase with x:
    motion in phase with Fx adds to it, motion in antiphase takes from it."""
    w = SPEED_70MPH / P.R
    fixed = harmonics(imbalance_70)["Fx_hub"]
    amplitude = 1e-4
    results = {}
    for label, shift in (("in_phase", 0.0), ("antiphase", math.pi)):
        hub = study.hub_oscillation(amplitude, w, float(np.angle(fixed)) + shift)
        results[label] = harmonics(run(tire, IMBALANCE, SPEED_70MPH, hub=hub))["Fx_hub"]
    assert abs(results["in_phase"]) > abs(fixed) * 1.05
    assert abs(results["antiphase"]) < abs(fixed) * 0.95
    per_metre = tire_estimates.hub_motion_force(P, w)
    assert per_metre.real > 0  # inertia-dominated: force on the spindle in phase with x_hub
    predicted = abs(fixed + per_metre * amplitude * fixed / abs(fixed))
    assert abs(results["in_phase"]) == pytest.approx(predicted, rel=0.02)


def test_fmu_outputs_constant_without_nonuniformity(tire):
    r = simulate_fmu(tire, 0.2, 1e-3, parameters=UNIFORM, inputs=lambda t: {"toe": 0.002}, outputs=OUTPUTS)
    assert np.ptp(r["Fx_hub"]) < 1e-9 and np.ptp(r["Fz_hub"]) < 1e-9
    assert r["Fz_hub"][0] == pytest.approx(P.Fz_static)
    assert r["Fy_contact"][-1] == pytest.approx(P.C_alpha * 0.002)


@pytest.mark.parametrize(
    ("parameter", "value", "limit"),
    [("mT", 0.0, ">= 6.96e-06"), ("k2x", -1.0, ">= 0"), ("counterbalance_mass", -1e-3, ">= 0")],
)
def test_fmu_refuses_invalid_parameters_naming_them(tire, parameter, value, limit):
    """Initialization logs the error and every step is refused (fmi2Discard), see fmus/common/slave.py."""
    with open_fmu(tire) as fmu:
        fmu.initialize(0.0, 1.0, {parameter: value}, check=False)
        with pytest.raises(FMICallException, match="discard"):
            fmu.fmu.doStep(0.0, 1e-3)
        assert any(parameter in m and limit in m for m in list(fmu.log)), list(fmu.log)


@pytest.mark.parametrize(("name", "value", "limit"), [("speed", -0.5, ">= 0"), ("x_hub", math.nan, "finite")])
def test_fmu_refuses_invalid_inputs_during_a_run_naming_them(tire, name, value, limit):
    with open_fmu(tire) as fmu:
        fmu.initialize(0.0, 1.0)
        fmu.fmu.doStep(0.0, 1e-3)
        before = fmu.get(["Fx_hub", "Fz_hub", "wheel_angle"])
        fmu.set({name: value}, check=False)
        with pytest.raises(FMICallException, match="discard"):
            fmu.fmu.doStep(1e-3, 1e-3)
        assert any(name in m and limit in m for m in list(fmu.log)), list(fmu.log)
        assert fmu.get(["Fx_hub", "Fz_hub", "wheel_angle"]) == before
