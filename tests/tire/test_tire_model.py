"""The tire model class: validation, initialization, integration, energy, the force-variation source."""

import math

import numpy as np
import pytest

from fmus.common.errors import InvalidValueError
from nibble.studies import tire as study
from nibble.studies import tire_estimates
from nibble.studies.tire import SPEED_70MPH, first_harmonic, simulate, steady, uniform_tire


@pytest.mark.parametrize(
    ("name", "value"),
    [
        ("mT", 0.0),
        ("mH", -1.0),
        ("R", 0.0),
        ("RH", -0.2),
        ("kx", -1.0),
        ("cvtheta", -1.0),
        ("c2z", -5.0),
        ("kz", 0.0),  # the radial sidewall carries the static load
        ("kT", 0.0),
        ("cT", -1.0),
        ("imbalance_mass", -0.01),
        ("counterbalance_mass", -0.01),
        ("runout_amplitude", -1e-4),
        ("R1H", -1.0),
        ("uniformity_speed", 0.0),
        ("Fz_static", math.nan),
        ("imbalance_angle", math.inf),
    ],
)
def test_invalid_parameter_is_refused_naming_it(name, value):
    with pytest.raises(InvalidValueError, match=name):
        uniform_tire({name: value})


@pytest.mark.parametrize("name", ["speed", "x_hub", "vz_hub", "ax_hub", "toe", "toe_rate"])
@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf])
def test_non_finite_input_is_refused_naming_it(name, value):
    model = uniform_tire()
    u = model.default_inputs()
    x = model.initial_state(0.0, u)
    u[name] = value
    for call in (lambda: model.step(0.0, x, u, 1e-3), lambda: model.outputs(0.0, x, u)):
        with pytest.raises(InvalidValueError, match=name):
            call()


def test_negative_speed_is_refused_naming_speed():
    model = uniform_tire()
    u = model.default_inputs()
    u["speed"] = -1.0
    with pytest.raises(InvalidValueError, match="speed"):
        model.initial_state(0.0, u)
    with pytest.raises(InvalidValueError, match="speed"):
        model.step(0.0, np.zeros(14), u, 1e-3)


def test_uniform_tire_outputs_are_constant_from_t0_and_carry_the_static_load():
    result = simulate({"Fz_static": 6300.0}, SPEED_70MPH, 0.3)
    for name in ("Fx_hub", "Fz_hub", "Fy_contact", "Fz_road", "u_x", "phi_T", "u_z", "F1z"):
        assert np.ptp(result[name]) < 1e-9 * (1 + abs(result[name][0])), name
    assert result["Fz_hub"][0] == pytest.approx(6300.0)  # wheel pushes the spindle up by the load
    assert result["Fz_road"][0] == pytest.approx(6300.0)
    assert result["Fx_hub"][0] == 0.0


def test_static_hub_offset_starts_in_equilibrium():
    model = uniform_tire()
    u = model.default_inputs()
    u.update(x_hub=2e-3, z_hub=-1e-3)
    x = model.initial_state(0.0, u)
    assert np.max(np.abs(model.derivatives(0.0, x, u)[1:])) < 1e-9
    out = model.outputs(0.0, x, u)
    # hub 1 mm down compresses sidewall and contact patch in series: Fz rises by kz kT/(kz+kT) * 1 mm
    p = model.p
    assert out["Fz_hub"] - p.Fz_static == pytest.approx(p.kz * p.kT / (p.kz + p.kT) * 1e-3, rel=1e-9)
    assert out["Fx_hub"] == pytest.approx(0.0, abs=1e-9)  # the free-rolling wheel just rolled forward


def test_lateral_force_follows_toe_with_the_contract_sign():
    model = uniform_tire({"C_alpha": 12000.0})
    u = model.default_inputs()
    u["toe"] = 0.01  # steered left
    assert model.outputs(0.0, model.initial_state(0.0, u), u)["Fy_contact"] == pytest.approx(120.0)


def test_wheel_angle_is_the_integral_of_the_spin_rate_in_a_run_up():
    """speed = 10 + 20 t m/s: the angle is (10 t + 10 t^2) / R, not speed * t / R."""
    result = simulate({}, lambda t: 10.0 + 20.0 * t, 1.0)
    R = uniform_tire().p.R
    # speed is held over each 1 ms step: the exact integral of the staircase
    t = result["time"]
    expected = (10.0 * t + 20.0 * (t**2 / 2 - 1e-3 * t / 2)) / R
    np.testing.assert_allclose(result["wheel_angle"], expected, rtol=1e-6, atol=1e-6)
    assert result["wheel_angle"][-1] < 0.7 * 30.0 * 1.0 / R  # far from speed(t) * t / R


def test_zero_speed_is_allowed_and_nothing_spins():
    result = simulate({"imbalance_mass": 0.03}, 0.0, 0.1)
    assert np.all(result["wheel_angle"] == 0.0)
    assert np.ptp(result["Fx_hub"]) < 1e-12


def test_analytic_jacobian_matches_finite_differences():
    model = uniform_tire(
        {"imbalance_mass": 0.03, "counterbalance_mass": 0.05, "runout_amplitude": 5e-4, "R1H": 50.0}
    )
    u = model.default_inputs()
    u.update(x_hub=1e-3, vz_hub=0.01, ax_hub=2.0, toe=1e-3, toe_rate=0.02, vy_contact=0.003)
    rng = np.random.default_rng(4)
    scale = [2.0, 1e-4, 1e-4, 1e-4, 0.02, 0.03, 0.01, 10, 10, 10, 10, 1, 1, 1e-3, 1e-3, 0]
    x = rng.normal(size=16) * np.array(scale)
    jac = model.jacobian(0.0, x, u)
    numeric = np.empty((16, 16))
    for j in range(16):
        h = 1e-6 * max(1.0, abs(x[j]))
        xp, xm = x.copy(), x.copy()
        xp[j] += h
        xm[j] -= h
        numeric[:, j] = (model.derivatives(0.0, xp, u) - model.derivatives(0.0, xm, u)) / (2 * h)
    np.testing.assert_allclose(jac, numeric, rtol=1e-5, atol=1e-6 * np.abs(numeric).max())


def test_energy_is_conserved_without_dissipation():
    """Acceptance 4: no dampers, no Maxwell elements, no nonuniformity, initial displacement."""
    drift = study.energy_drift(2.5e-4)
    assert drift < 0.1
    # The remaining loss is the integrator's (TR-BDF2, O(h^3)): it falls ~8x per halved substep.
    assert study.energy_drift(5e-4) / drift == pytest.approx(8.0, rel=0.2)


def test_dampers_dissipate_energy():
    model = uniform_tire()
    u = model.default_inputs()
    x = model.initial_state(0.0, u)
    x[2], x[3] = 2e-4, 1e-4
    energies = [model.energy(x, u)]
    for i in range(50):
        x = model.step(i * 1e-3, x, u, 1e-3)
        energies.append(model.energy(x, u))
    assert np.all(np.diff(energies) < 0)
    assert energies[-1] < 0.6 * energies[0]  # the rest sits in the slowly relaxing Maxwell springs


def test_force_variation_source_reproduces_r1h_t1h_at_the_uniformity_speed():
    """R1H = 120 N, T1H = 60 N peak-to-peak at 6 m/s with given phases: the fixed-hub simulation
    at that speed shows them, peaking when the stated tire angle is in the contact patch."""
    spec = {"R1H": 120.0, "R1H_phase": 0.8, "T1H": 60.0, "T1H_phase": -2.0, "uniformity_speed": 6.0}
    result = simulate(spec, 6.0, 6.0, dt=2e-3)
    mask = steady(result, 4)
    angle = result["spin_angle"][mask] + result["phi_T"][mask]
    cz = first_harmonic(angle, result["Fz_hub"][mask])
    cx = first_harmonic(angle, result["Fx_hub"][mask])
    assert 2 * abs(cz) == pytest.approx(120.0, rel=0.01)
    assert 2 * abs(cx) == pytest.approx(60.0, rel=0.01)
    # Fz ~ cos(psi + R1H_phase): complex amplitude phase = R1H_phase
    assert np.angle(cz) == pytest.approx(0.8, abs=0.02)
    assert np.angle(cx) == pytest.approx(-2.0, abs=0.02)


def test_force_variation_source_keeps_its_amplitude_and_the_hub_sees_the_tire_transfer():
    """At another speed the hub force is source x fixed-hub transfer at the new wheel order."""
    model = uniform_tire({"R1H": 100.0, "T1H": 100.0, "uniformity_speed": 2.4})
    R = model.p.R
    result = simulate({"R1H": 100.0, "T1H": 100.0, "uniformity_speed": 2.4}, SPEED_70MPH, 3.0)
    mask = steady(result)
    angle = result["spin_angle"][mask]
    h_x, h_z = model.uniformity_transfer(SPEED_70MPH / R)
    h_x0, h_z0 = model.uniformity_transfer(2.4 / R)
    assert 2 * abs(first_harmonic(angle, result["Fz_hub"][mask])) == pytest.approx(
        100.0 * abs(h_z / h_z0), rel=0.01
    )
    assert 2 * abs(first_harmonic(angle, result["Fx_hub"][mask])) == pytest.approx(
        100.0 * abs(h_x / h_x0), rel=0.01
    )
    # quasi-static limit: the rolling moment reaches the hub whole, the road force by kz/(kz + kT)
    h_x_low, h_z_low = model.uniformity_transfer(1e-3)
    p = model.p
    assert abs(h_x_low) == pytest.approx(1.0, rel=1e-3)
    k_z_static = p.kz  # Maxwell elements relaxed
    assert abs(h_z_low) == pytest.approx(k_z_static / (k_z_static + p.kT), rel=1e-3)


def test_stiffness_variation_gives_a_radial_first_harmonic_from_the_static_load():
    """kz (1 + e cos) under the static load: a force e Fz_static in the sidewall, of which the hub
    keeps the contact patch's share K_c / (K_sz + K_c - mT w^2) (the ring moves against the
    sidewall), each element at its dynamic stiffness at the wheel order."""
    e, speed = 0.02, 5.0
    result = simulate({"radial_stiffness_variation": e}, speed, 3.0, dt=2e-3)
    mask = steady(result, 2)
    p = uniform_tire().p
    w = speed / p.R
    k_sz, k_c = tire_estimates.element_stiffness(p, "z", w), tire_estimates.contact_stiffness(p, w)
    expected = e * p.Fz_static * abs(k_c / (k_sz + k_c - p.mT * w**2))
    c = first_harmonic(result["spin_angle"][mask], result["Fz_hub"][mask])
    assert abs(c) == pytest.approx(expected, rel=0.03)
    # quasi-static (Maxwell relaxed) this would be e Fz kT / (kz + kT): the dynamic share is smaller
    assert abs(c) < e * p.Fz_static * p.kT / (p.kz + p.kT)


def test_hub_motion_response_holds_up_at_coarse_communication_steps():
    """Within a step the hub moves on the quadratic its held x, v, a define and the outputs are
    taken where it ends: the force caused by fore-aft hub motion barely depends on the step."""
    p = uniform_tire().p
    w = SPEED_70MPH / p.R
    amplitudes = {}
    for dt in (5e-3, 2e-3, 1e-3):
        result = simulate(
            {"imbalance_mass": 0.03}, SPEED_70MPH, 2.5, dt=dt, hub=study.hub_oscillation(1e-4, w, 0.3)
        )
        mask = steady(result)
        amplitudes[dt] = abs(first_harmonic(result["spin_angle"][mask], result["Fx_hub"][mask]))
    # hub motion alone changes Fx by ~5 N here; a hub frozen over the step would be off by
    # ~kx vx dt ~ 5 N per ms of step
    assert amplitudes[2e-3] == pytest.approx(amplitudes[1e-3], rel=0.01)
    assert amplitudes[5e-3] == pytest.approx(amplitudes[1e-3], rel=0.04)


def test_outputs_after_a_step_use_the_hub_where_the_step_left_it():
    model = uniform_tire()
    u = model.default_inputs()
    u.update(vx_hub=0.01, ax_hub=2.0)  # hub at x = 0 now, moving forward and accelerating
    x = model.step(0.0, model.initial_state(0.0, u), u, 1e-3)
    assert x[-1] == 1e-3
    out = model.outputs(1e-3, x, u)
    x_end = 0.01 * 1e-3 + 0.5 * 2.0 * 1e-6
    assert out["u_x"] == pytest.approx(model.p.R * x[2] - x_end, rel=1e-12)


def test_hub_inputs_read_at_the_step_end_replay_the_same_path_backward():
    """The hub on x(s) = v0 s + a s^2 / 2 over a step: sampled at its start (the default) or at its
    end (``hub_inputs_at_step_end``), the tire sees the same path, so it ends in the same state
    with the same outputs; read at the end, the outputs use the held inputs as they are."""
    dt, v0, a = 2e-3, 0.02, 3.0
    start = uniform_tire({"imbalance_mass": 0.03})
    end = uniform_tire({"imbalance_mass": 0.03, "hub_inputs_at_step_end": True})
    u_start = start.default_inputs()
    u_start.update(speed=SPEED_70MPH, vx_hub=v0, ax_hub=a)
    u_end = dict(u_start, x_hub=v0 * dt + 0.5 * a * dt**2, vx_hub=v0 + a * dt)
    x0 = start.initial_state(0.0, u_start)
    x_start, x_end = start.step(0.0, x0, u_start, dt), end.step(0.0, x0, u_end, dt)
    assert x_end[-1] == 0.0 and x_start[-1] == dt  # the age of the hub sample when the step ends
    np.testing.assert_allclose(x_end[:-1], x_start[:-1], rtol=1e-9, atol=1e-15)
    out_start, out_end = start.outputs(dt, x_start, u_start), end.outputs(dt, x_end, u_end)
    for name in ("Fx_hub", "Fz_hub", "u_x"):
        assert out_end[name] == pytest.approx(out_start[name], rel=1e-9, abs=1e-12)
    # the path matters: the same inputs read as the start give another state
    assert not np.allclose(start.step(0.0, x0, u_end, dt)[:-1], x_end[:-1], rtol=1e-6, atol=0.0)
