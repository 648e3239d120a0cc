"""The right-hand corner on the rack (opposite_corner.py) and the driver's hands (driver.py) against
hand results: its parameters against the left suspension's design configuration, its rack-held toe
frequency and damping against the closed form and the left corner's, the mirror signs, and the
hand-arm terms of the steering wheel's equation."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fmus.steering import opposite_corner as oc
from fmus.steering.equations import I_SW, I_W_SW, I_Y_RACK, N_STATES, SteeringModel
from fmus.steering.generated import STATE_NAMES
from fmus.suspension import generated as gen
from fmus.suspension.equations import PSI, SuspensionModel

TIRE_OFF = {"opposite_C_alpha": 0.0, "opposite_C_Mphi": 0.0}


def _left_geometry(ktr: float = 650000.0) -> dict[str, float]:
    """Inertia about the kingpin, tie-rod lever and direction, contact lever, toe ratio of the left corner."""
    s = SuspensionModel({"Ktr": ktr})
    q, qd = s._q_rest, np.zeros(7)
    mass, _, _ = gen.dynamics_terms(q, qd, s._P)
    _, _, _, j_cp, r_tr, j_tr, *_ = gen.points(q, qd, s._P)
    e = (r_tr - s._TR) / np.linalg.norm(r_tr - s._TR)
    toe_grad = gen.output_terms(q, qd, (0.0, 6500.0, 0.0, 0.0, 0.0, 0.0), s._P)[6]
    return {
        "opposite_inertia": float(mass[PSI, PSI]),
        "opposite_arm": float(e @ j_tr[:, PSI]),
        "opposite_tie_rod_direction": float(e[1]),
        "opposite_contact_lever": float(j_cp[1, PSI]),
        "opposite_toe_ratio": float(np.ravel(toe_grad)[PSI]),
    }


def _left_rack_held_toe_mode(ktr: float) -> tuple[float, float]:
    """Frequency [Hz] and damping ratio of the left suspension's toe mode, rack held, tire forces held."""
    lam, vec = np.linalg.eig(SuspensionModel({"Ktr": ktr})._W_rest)
    toe_modes = [
        (abs(lam[k].imag) / (2 * math.pi), -lam[k].real / abs(lam[k]))
        for k in range(lam.size)
        if lam[k].imag > 1.0 and abs(vec[7 + PSI, k]) >= 0.99 * np.abs(vec[7:, k]).max()
    ]
    return max(toe_modes)


#: The corner's four states in the unit's state vector.
CORNER = [STATE_NAMES.index(s.name) for s in oc.STATES]


def _corner_eigenvalues(params: dict) -> np.ndarray:
    """Eigenvalues of the corner's own four states with the rack held (y_rack = 0)."""
    model = SteeringModel({"opposite_corner": True, **params})
    block = model.jacobian(0.0, np.zeros(N_STATES), {"F_rack": 0.0})[np.ix_(CORNER, CORNER)]
    return np.linalg.eigvals(block)


def test_defaults_are_the_left_corner_of_the_unit_defaults():
    defaults = {p.name: p.default for p in oc.PARAMETERS}
    for name, value in _left_geometry().items():
        assert defaults[name] == pytest.approx(value, rel=1e-4), name


@pytest.mark.parametrize("ktr", (650000.0, 1.54e6))
def test_rack_held_toe_frequency_closed_form_and_left_corner(ktr):
    params = {"opposite_Ktr": ktr, "opposite_toe_damping": 0.0, **TIRE_OFF}
    lam = _corner_eigenvalues(params)
    f_model = max(abs(lam.imag)) / (2 * math.pi)
    model = SteeringModel({"opposite_corner": True, **params})
    closed = math.sqrt(ktr * model.p.opposite_arm**2 / model.p.opposite_inertia) / (2 * math.pi)
    assert f_model == pytest.approx(closed, rel=1e-9)
    f_left, _ = _left_rack_held_toe_mode(ktr)
    assert closed == pytest.approx(f_left, rel=0.02)  # rigid arms: the bushings lower the left's by ~1 %


def test_default_toe_damping_gives_the_left_corners_damping_ratio():
    model = SteeringModel({"opposite_corner": True})
    p = model.p
    zeta = p.opposite_toe_damping / (2.0 * math.sqrt(p.opposite_Ktr * p.opposite_arm**2 * p.opposite_inertia))
    _, zeta_left = _left_rack_held_toe_mode(p.opposite_Ktr)
    assert zeta == pytest.approx(zeta_left, rel=0.03)
    lam = _corner_eigenvalues(TIRE_OFF)
    mode = lam[np.argmax(lam.imag)]
    assert -mode.real / abs(mode) == pytest.approx(zeta, rel=1e-6)


def test_mirror_signs_rack_left_steers_the_right_wheel_left_and_is_resisted():
    """A steady push to the left (+Y) on the rack: the right wheel toes left, its tie rod pulls back."""
    model = SteeringModel({"opposite_corner": True, "opposite_speed": 20.0, "friction_model": 1})
    u = {"F_rack": 200.0}
    x = model.initial_state(0.0, u)
    for i in range(6000):  # 6 s: with the assist the column's stick-slip creeps for ~4 s
        x = model.step(i * 1e-3, x, u, 1e-3)
    out = model.outputs(6.0, x, u)
    assert out["y_rack"] > 0.0 and out["toe_opposite"] > 0.0
    assert out["F_rack_opposite"] < 0.0
    assert abs(model.derivatives(6.0, x, u)[I_Y_RACK]) < 1e-6  # at rest


def test_switched_off_it_leaves_the_rack_alone():
    u = {"F_rack": 50.0}
    off, on = SteeringModel({}), SteeringModel({"opposite_corner": True})
    x = off.initial_state(0.0, u)
    for i in range(200):
        x = off.step(i * 1e-3, x, u, 1e-3)
    assert np.all(x[CORNER] == 0.0)
    assert off.outputs(0.2, x, u)["F_rack_opposite"] == 0.0
    x_pushed = x.copy()
    x_pushed[I_Y_RACK] += 1e-4
    assert on.outputs(0.2, x_pushed, u)["F_rack_opposite"] < 0.0


def test_hand_arm_terms_join_the_steering_wheel_equation():
    hands = {"hand_inertia": 0.035, "hand_damping": 1.25, "hand_stiffness": 3.0}
    model = SteeringModel({"friction_model": 1, "Csc": 0.0, **hands})
    p = model.p
    j = model.jacobian(0.0, np.zeros(N_STATES), {"F_rack": 0.0})
    isw = p.Isw + p.hand_inertia
    assert j[I_W_SW, I_SW] == pytest.approx((-p.Ktbar - p.Kb2 - p.hand_stiffness) / isw, rel=1e-12)
    assert j[I_W_SW, I_W_SW] == pytest.approx((-p.Ctbar - p.Cb2 - p.hand_damping) / isw, rel=1e-12)
