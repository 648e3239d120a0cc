"""The generated suspension code is the sympy derivation, and the derivation conserves energy."""

import numpy as np
import pytest
import sympy as sp
from derivations import derivation, python_source, same_derivation

from fmus.suspension import derive
from fmus.suspension import generated as gen
from fmus.suspension.equations import SuspensionModel

pytestmark = same_derivation("fmus.suspension")


@pytest.fixture(scope="module")
def model():
    return derivation("fmus.suspension")


@pytest.fixture(scope="module")
def suspension():
    return SuspensionModel()


def _lambdify(model, expr, with_u=False):
    args = [list(model["q"]), list(model["qd"]), [model["P"][n] for n in derive.P_NAMES]]
    if with_u:
        args.insert(2, [model["u"][n] for n in derive.U_NAMES])
    return sp.lambdify(args, expr, "numpy")


@pytest.mark.slow
def test_generated_file_matches_a_fresh_derivation(model, suspension):
    """Evaluate fresh sympy expressions and the generated code at random states and parameters."""
    rng = np.random.default_rng(7)
    checks = [
        ("rhs_terms", ("M", "rhs", "A", "gamma"), True),
        ("dynamics_terms", ("M", "h", "Qg"), False),
        ("constraint_terms", ("c", "A", "gamma"), False),
    ]
    fresh = {
        name: _lambdify(model, model[name], with_u=name == "rhs")
        for name in ("M", "h", "Qg", "c", "A", "gamma")
    }
    fresh["rhs"] = _lambdify(model, model["rhs"], with_u=True)
    fresh_points = _lambdify(model, [model["wheel_centre"], model["J_wc"], model["a_wc_bias"], model["toe"]])
    for _ in range(5):
        q = suspension.q_design + rng.normal(0.0, 0.05, 7)
        qd = rng.normal(0.0, 1.0, 7)
        u = tuple(rng.normal(0.0, 500.0, len(derive.U_NAMES)))
        P = suspension._P * (1.0 + 0.1 * rng.normal(size=suspension._P.size))
        for func, names, with_u in checks:
            generated = getattr(gen, func)(q, qd, u, P) if with_u else getattr(gen, func)(q, qd, P)
            for name, value in zip(names, generated, strict=True):
                args = (q, qd, u, P) if (name == "rhs") else (q, qd, P)
                expected = np.array(fresh[name](*args), dtype=float).reshape(np.shape(value))
                np.testing.assert_allclose(value, expected, rtol=1e-9, atol=1e-9, err_msg=f"{func}.{name}")
        r_wc, J_wc, a_bias, *_rest, toe, _ = gen.points(q, qd, P)
        exp = fresh_points(q, qd, P)
        np.testing.assert_allclose(r_wc, np.ravel(exp[0]), rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(J_wc, np.array(exp[1], dtype=float), rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(a_bias, np.ravel(exp[2]), rtol=1e-10, atol=1e-10)
        np.testing.assert_allclose(toe, np.ravel(exp[3]), rtol=1e-12, atol=1e-12)


@pytest.mark.slow
def test_generated_source_is_what_derive_writes_now(model):
    """The file on disk is byte-identical to a regeneration (no hand edits, no stale file)."""
    from pathlib import Path

    on_disk = Path(gen.__file__).read_text()
    assert python_source("fmus.suspension") == on_disk


def test_mass_matrix_reproduces_the_direct_kinetic_energy(model, suspension):
    """1/2 qd' M qd equals App. C's T = sum 1/2 m v.v + 1/2 w.I.w, evaluated independently."""
    T = _lambdify(model, model["kinetic_energy"])
    rng = np.random.default_rng(3)
    for _ in range(5):
        q = suspension.q_design + rng.normal(0.0, 0.1, 7)
        qd = rng.normal(0.0, 2.0, 7)
        M, _, _ = gen.dynamics_terms(q, qd, suspension._P)
        assert 0.5 * qd @ M @ qd == pytest.approx(float(T(q, qd, suspension._P)), rel=1e-12)
        assert np.all(np.linalg.eigvalsh(M) > 0.0)


def test_constraint_jacobian_is_the_derivative_of_the_constraints(suspension):
    rng = np.random.default_rng(5)
    q = suspension.q_design + rng.normal(0.0, 0.05, 7)
    c, A = gen.constraint_position(q, suspension._P)
    for i in range(7):
        dq = np.zeros(7)
        dq[i] = 1e-6
        cp, _ = gen.constraint_position(q + dq, suspension._P)
        cm, _ = gen.constraint_position(q - dq, suspension._P)
        np.testing.assert_allclose((cp - cm) / 2e-6, A[:, i], atol=1e-8)


def _energy(m: SuspensionModel, model_T, potential, x: np.ndarray) -> float:
    """Kinetic + gravity + elastic energy minus the work potential of the constant static wheel load."""
    q, qd = x[:7], x[7:]
    p = m.p
    r_wc, _, _, _, r_tr, _, r_sm, _, _, _ = gen.points(q, qd, m._P)
    l_sp = np.linalg.norm(r_sm - m._CHM)
    l_tr = np.linalg.norm(r_tr - m._TR)
    elastic = (
        0.5 * p.Ksp * (l_sp - m.spring_free) ** 2
        + 0.5 * p.Kuca * q[1] ** 2
        - m.bushing_preload[0] * q[1]
        + 0.5 * p.Klca * q[3] ** 2
        - m.bushing_preload[1] * q[3]
        + 0.5 * p.Ktr * (l_tr - m.tr_free) ** 2
    )
    return float(model_T(q, qd, m._P)) + float(potential(q, qd, m._P)) + elastic - p.Fz_static * r_wc[2]


def test_undamped_motion_conserves_energy(model):
    """Without dampers the integrated motion keeps T + V constant: M, h, Q and the constraints agree."""
    m = SuspensionModel({"Csp": 0.0, "Cuca": 0.0, "Clca": 0.0, "max_substep": 1e-4})
    T = _lambdify(model, model["kinetic_energy"])
    V = _lambdify(model, model["potential_gravity"])
    u = m.default_inputs()
    x = m.initial_state(0.0, u)
    # consistent initial velocity: a kick along the constraint null space
    _, A = gen.constraint_position(x[:7], m._P)
    null = np.linalg.svd(A)[2][3:].T
    x[7:] = null @ np.array([0.3, -0.2, 0.5, 0.1])
    e0 = _energy(m, T, V, x)
    kinetic0 = float(T(x[:7], x[7:], m._P))
    energies = []
    for i in range(200):
        x = m.step(i * 1e-3, x, u, 1e-3)
        energies.append(_energy(m, T, V, x))
    drift = np.max(np.abs(np.array(energies) - e0))
    assert kinetic0 > 0.05
    assert drift < 1e-4 * kinetic0  # dropping the velocity-product terms h gives ~1e-2


def test_kkt_system_is_assembled_from_the_index_1_terms(suspension):
    rng = np.random.default_rng(11)
    q = suspension.q_design + rng.normal(0.0, 0.05, 7)
    qd = rng.normal(0.0, 1.0, 7)
    u = tuple(rng.normal(0.0, 500.0, len(derive.U_NAMES)))
    M, rhs, A, gamma = gen.rhs_terms(q, qd, u, suspension._P)
    K, b = gen.kkt_system(q, qd, u, suspension._P)
    np.testing.assert_array_equal(K[:7, :7], M)
    np.testing.assert_array_equal(K[:7, 7:], -A.T)
    np.testing.assert_array_equal(K[7:, :7], A)
    np.testing.assert_array_equal(K[7:, 7:], 0.0)
    np.testing.assert_allclose(b, np.concatenate([rhs, gamma]), rtol=1e-14, atol=1e-12)
