"""Lateral force and moment about the contact normal against hand results (derive._lateral).

Transient slip after Pacejka, "Tire and Vehicle Dynamics" (3rd ed.), ch. 7: sigma d(alpha')/dt +
V alpha' = V (toe - vy_contact / V), Fy = C_alpha alpha', Mz = -t_p Fy + C_Mphi phi' with
sigma_phi d(phi')/dt + V phi' = -toe_rate and C_Mphi = C_Fkappa b^2 / 3.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from fmus.tire.equations import TireModel

V = 31.2928  # 70 mph


def _run(model: TireModel, inputs_at, duration: float, dt: float = 1e-3):
    """Step the tire with inputs from ``inputs_at(t)``; return times and Fy, Mz at the step ends."""
    u = model.default_inputs()
    u.update(inputs_at(0.0))
    x = model.initial_state(0.0, u)
    n = int(round(duration / dt))
    t = dt * np.arange(1, n + 1)
    fy, mz = np.empty(n), np.empty(n)
    for i in range(n):
        u.update(inputs_at(i * dt))
        x = model.resample(x)
        x = model.step(i * dt, x, u, dt)
        out = model.outputs((i + 1) * dt, x, u)
        fy[i], mz[i] = out["Fy_contact"], out["Mz_contact"]
    return t, fy, mz


def _harmonic(t: np.ndarray, y: np.ndarray, omega: float) -> complex:
    basis = np.column_stack([np.cos(omega * t), np.sin(omega * t), np.ones_like(t)])
    (a, b, _), *_ = np.linalg.lstsq(basis, y, rcond=None)
    return complex(a, -b)  # y = Re(c e^{i omega t})


def test_positive_toe_rate_gives_a_negative_turn_slip_moment_of_c_mphi_over_v():
    """Steady yaw rate r (toe held at 0 by the input, toe_rate = r): Mz = -C_Fkappa b^2 / 3 * r / V."""
    model = TireModel({"no_contact_moment": False, "pneumatic_trail": 0.0})
    rate = 0.05
    _, _, mz = _run(model, lambda t: {"speed": V, "toe": 0.0, "toe_rate": rate}, 0.3)
    p = model.p
    expected = -p.longitudinal_slip_stiffness * p.contact_half_width**2 / 3.0 * rate / V
    assert expected < 0.0
    assert mz[-1] == pytest.approx(expected, rel=1e-6)


def test_steady_toe_gives_c_alpha_toe_and_the_aligning_moment_of_the_pneumatic_trail():
    model = TireModel({"C_alpha": 75000.0, "pneumatic_trail": 0.04})
    toe = 2e-3
    _, fy, mz = _run(model, lambda t: {"speed": V, "toe": toe, "toe_rate": 0.0}, 0.5)
    assert fy[-1] == pytest.approx(75000.0 * toe, rel=1e-9)
    assert mz[-1] == pytest.approx(-0.04 * 75000.0 * toe, rel=1e-9)  # restoring: turns the wheel back


def test_lateral_contact_velocity_is_a_slip_angle_against_the_force():
    """A contact point sliding left at vy has slip -vy / V: the road pushes it right."""
    model = TireModel({"C_alpha": 60000.0, "no_contact_moment": True})
    vy = 0.01
    _, fy, _ = _run(model, lambda t: {"speed": V, "toe": 0.0, "toe_rate": 0.0, "vy_contact": vy}, 0.5)
    assert fy[-1] == pytest.approx(-60000.0 * vy / V, rel=1e-9)
    off = TireModel({"C_alpha": 60000.0, "toe_only_slip_angle": True})
    _, fy_off, _ = _run(off, lambda t: {"speed": V, "toe": 0.0, "toe_rate": 0.0, "vy_contact": vy}, 0.1)
    assert fy_off[-1] == 0.0


@pytest.mark.parametrize("frequency", (4.0, 13.0))
def test_relaxation_lag_at_a_known_frequency(frequency):
    """toe = A sin(w t): Fy lags by atan(w sigma / V) with gain 1 / sqrt(1 + (w sigma / V)^2)."""
    sigma, c_alpha, amplitude = 0.45, 75000.0, 1e-3
    model = TireModel({"C_alpha": c_alpha, "relaxation_length": sigma, "no_contact_moment": True})
    w = 2.0 * math.pi * frequency

    def inputs(t: float) -> dict[str, float]:
        return {"speed": V, "toe": amplitude * math.sin(w * t), "toe_rate": amplitude * w * math.cos(w * t)}

    t, fy, _ = _run(model, inputs, 1.0, dt=2.5e-4)
    settled = t > 0.2  # five time constants sigma / V = 14 ms
    response = _harmonic(t[settled], fy[settled], w)
    toe_phasor = -1j * amplitude  # sin(w t) = Re(-i e^{i w t})
    transfer = response / (c_alpha * toe_phasor)
    expected = 1.0 / (1.0 + 1j * w * sigma / V)
    assert abs(transfer) == pytest.approx(abs(expected), rel=2e-3)
    assert np.angle(transfer) == pytest.approx(np.angle(expected), abs=2e-3)


def test_steady_state_slip_without_relaxation_is_the_thesis_force():
    model = TireModel({"relaxation_length": 0.0, "toe_only_slip_angle": True, "no_contact_moment": True})
    u = model.default_inputs()
    u.update(toe=3e-3, toe_rate=0.5, vy_contact=0.2)
    x = model.initial_state(0.0, u)
    out = model.outputs(0.0, x, u)
    assert out["Fy_contact"] == pytest.approx(model.p.C_alpha * 3e-3, rel=1e-12)
    assert out["Mz_contact"] == 0.0


def test_standing_tire_is_a_yaw_spring_c_mphi_over_sigma_phi():
    """At V = 0 the relaxation equation integrates the yaw: Mz -> -(C_Mphi / sigma_phi) toe."""
    model = TireModel({"pneumatic_trail": 0.0, "relaxation_length": 0.45})
    toe_step = 1e-3
    ramp = 0.05  # s

    def inputs(t: float) -> dict[str, float]:
        rate = toe_step / ramp if t < ramp else 0.0
        return {"speed": 0.0, "toe": min(t / ramp, 1.0) * toe_step, "toe_rate": rate}

    _, _, mz = _run(model, inputs, 0.2, dt=1e-4)
    p = model.p
    stiffness = model.turn_slip_moment_stiffness / p.turn_slip_relaxation_length
    assert mz[-1] == pytest.approx(-stiffness * toe_step, rel=1e-3)
