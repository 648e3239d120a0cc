"""generated.py against an independent derivation with sympy.physics.mechanics (derive_mechanics.py).

LagrangesMethod (with the holonomic constraints) and KanesMethod (seven independent speeds) must
give the generated mass matrix M(q), velocity products h(q, qd), gravity force Qg(q), constraint
Jacobian A(q) and gamma(q, qd); KanesMethod with dependent speeds (no multipliers) must give the
accelerations of the generated index-1 (KKT) system. Both settings of appendix_c_kinetic_energy
(with and without the wheel assembly on the knuckle), at the model's parameters and at randomly
perturbed ones. The last test shows that the tolerance would catch a 0.1 % error in any single
inertia parameter (or g).
"""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

from fmus.suspension import derive, derive_mechanics
from fmus.suspension import generated as gen
from fmus.suspension.equations import SuspensionModel

pytestmark = pytest.mark.slow  # sympy.physics.mechanics derivations

TOL = 1e-9  # max |difference| / max |generated| of each matrix
INERTIA = ("M_UA", "M_LA", "M_SP", "M_wheel", "Ixx_ua", "Ixx_la", "Ib_xx", "Ib_yy", "Ib_zz")
INERTIA += ("Ib_xy", "Ib_xz", "Ib_yz", "g")
SETTINGS = {"wheel on the knuckle": {}, "App. C kinetic energy": {"appendix_c_kinetic_energy": True}}


def _lambdify(*expressions: sp.Matrix):
    arguments = [
        list(derive_mechanics.Q_SYMBOLS),
        list(derive_mechanics.QD_SYMBOLS),
        list(derive_mechanics.P_SYMBOLS),
    ]
    f = sp.lambdify(arguments, list(expressions), "numpy", cse=True)
    return lambda q, qd, P: [np.array(v, dtype=float) for v in f(q, qd, P)]


@pytest.fixture(scope="module")
def lagrange():
    m = derive_mechanics.lagrange()
    return _lambdify(*(m[k] for k in ("M", "h", "Qg", "c", "A", "gamma")))


@pytest.fixture(scope="module")
def kane():
    m = derive_mechanics.kane()
    return _lambdify(m["M"], m["h"], m["Qg"])


@pytest.fixture(scope="module")
def kane_dependent():
    m = derive_mechanics.kane_dependent()
    return _lambdify(m["mass_matrix"], m["forcing"])


@pytest.fixture(scope="module", params=list(SETTINGS), ids=list(SETTINGS))
def model(request) -> SuspensionModel:
    return SuspensionModel(SETTINGS[request.param])


def _error(value: np.ndarray, reference: np.ndarray) -> float:
    value = np.reshape(value, np.shape(reference))
    return float(np.max(np.abs(value - reference)) / np.max(np.abs(reference)))


def _states(model: SuspensionModel, seed: int, perturb_parameters: bool):
    """(q, qd, P) near the design configuration; P optionally perturbed by ~10 % entry by entry."""
    rng = np.random.default_rng(seed)
    for _ in range(4):
        q = model.q_design + rng.normal(0.0, 0.05, 7)
        qd = rng.normal(0.0, 1.0, 7)
        P = model._P * (1.0 + 0.1 * rng.normal(size=model._P.size)) if perturb_parameters else model._P
        yield q, qd, P


def _generated(q, qd, P) -> dict[str, np.ndarray]:
    M, h, Qg = gen.dynamics_terms(q, qd, P)
    c, A, gamma = gen.constraint_terms(q, qd, P)
    return {"M": M, "h": h, "Qg": Qg, "c": c, "A": A, "gamma": gamma}


@pytest.mark.parametrize("perturb", [False, True], ids=["model parameters", "perturbed parameters"])
def test_lagranges_method_gives_the_generated_inertia_and_constraint_terms(model, lagrange, perturb):
    for q, qd, P in _states(model, 1, perturb):
        expected = _generated(q, qd, P)
        for name, value in zip(("M", "h", "Qg", "c", "A", "gamma"), lagrange(q, qd, P), strict=True):
            assert _error(value, expected[name]) < TOL, name


@pytest.mark.parametrize("perturb", [False, True], ids=["model parameters", "perturbed parameters"])
def test_kanes_method_gives_the_generated_inertia_terms(model, kane, perturb):
    for q, qd, P in _states(model, 2, perturb):
        expected = _generated(q, qd, P)
        for name, value in zip(("M", "h", "Qg"), kane(q, qd, P), strict=True):
            assert _error(value, expected[name]) < TOL, name


def _consistent_state(model: SuspensionModel, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Independent coordinates perturbed, the dependent ones solved (c = 0), qd in the null space of A."""
    dep = list(derive_mechanics.DEPENDENT)
    q = model.q_design.copy()
    q[list(derive_mechanics.INDEPENDENT)] += rng.normal(0.0, [0.002, 0.05, 0.002, 0.05])
    for _ in range(30):
        c, A = gen.constraint_position(q, model._P)
        q[dep] -= np.linalg.solve(A[:, dep], c)
    c, A = gen.constraint_position(q, model._P)
    assert np.max(np.abs(c)) < 1e-14
    qd = np.linalg.svd(A)[2][3:].T @ rng.normal(0.0, 1.0, 4)
    return q, qd


def test_kanes_method_with_dependent_speeds_gives_the_kkt_accelerations(model, kane_dependent):
    """No multipliers: Kane's reduced equations and the generated KKT system give the same qdd."""
    rng = np.random.default_rng(3)
    order = list(derive_mechanics.INDEPENDENT + derive_mechanics.DEPENDENT)
    for _ in range(4):
        q, qd = _consistent_state(model, rng)
        g = _generated(q, qd, model._P)
        kkt = np.block([[g["M"], -g["A"].T], [g["A"], np.zeros((3, 3))]])
        qdd = np.linalg.solve(kkt, np.concatenate([g["Qg"] - g["h"], g["gamma"]]))[:7]
        mass_matrix, forcing = kane_dependent(q, qd, model._P)
        udot = np.linalg.solve(mass_matrix, forcing.ravel())
        assert _error(udot, qdd[order]) < TOL


def test_the_comparison_catches_a_wrong_inertia_term(lagrange, kane):
    """A 0.1 % error in any one inertia parameter (or g) puts M, h or Qg far outside the tolerance."""
    model = SuspensionModel()  # the wheel assembly present: every inertia parameter is in use
    q, qd, P = next(_states(model, 4, False))
    expected = _generated(q, qd, P)
    for name in INERTIA:
        wrong = P.copy()
        wrong[derive.P_NAMES.index(name)] *= 1.001
        for formulation in (lagrange, kane):
            M, h, Qg = formulation(q, qd, wrong)[:3]
            worst = max(_error(M, expected["M"]), _error(h, expected["h"]), _error(Qg, expected["Qg"]))
            assert worst > 100 * TOL, name
