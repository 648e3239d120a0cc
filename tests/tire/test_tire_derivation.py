"""The generated equations are the symbolic derivation, and the derivation is mechanically sound."""

import ast
import math
import pathlib
import types

import numpy as np
import pytest
import sympy as sp
from derivations import derivation as derivation_of
from derivations import python_source, same_derivation

from fmus.tire import derive
from fmus.tire import generated as gen
from fmus.tire.equations import TireModel

pytestmark = [pytest.mark.slow, same_derivation("fmus.tire")]  # the sympy derivation

GENERATED = pathlib.Path(gen.__file__)


@pytest.fixture(scope="module")
def derivation() -> derive.Derivation:
    return derivation_of("fmus.tire")


@pytest.fixture(scope="module")
def fresh_source(derivation) -> str:
    return python_source("fmus.tire")


def _random_arguments(rng: np.random.Generator) -> tuple[list[float], list[float], list[float]]:
    model = TireModel(
        {
            "imbalance_mass": 0.03,
            "imbalance_angle": 0.7,
            "counterbalance_mass": 0.05,
            "counterbalance_angle": 2.0,
            "runout_amplitude": 5e-4,
            "runout_phase": -1.0,
            "radial_stiffness_variation": 0.03,
            "radial_stiffness_phase": 0.4,
            "R1H": 80.0,
            "T1H": 60.0,
        }
    )
    x = rng.normal(size=len(gen.STATE_NAMES)) * np.array(
        [3.0, 1e-3, 1e-3, 1e-3, 0.1, 0.1, 0.05, 20, 20, 20, 20, 2, 2, 1e-3, 1e-3]
    )
    hub = [*(rng.normal(size=6) * [1e-3, 1e-3, 0.05, 0.05, 5.0, 5.0]), 80.0, *(rng.normal(size=3) * 1e-2)]
    return x.tolist(), hub, list(model._par)


def test_generated_file_is_the_fresh_derivation(fresh_source):
    assert GENERATED.read_text() == fresh_source, "run `python -m fmus.tire.derive` to regenerate"


def test_fresh_derivation_evaluates_like_the_generated_module(fresh_source):
    fresh = types.ModuleType("fresh_generated")
    exec(compile(fresh_source, "<fresh>", "exec"), fresh.__dict__)
    rng = np.random.default_rng(1)
    for _ in range(5):
        x, hub, par = _random_arguments(rng)
        np.testing.assert_allclose(fresh.rhs(x, hub, par), gen.rhs(x, hub, par), rtol=1e-13, atol=0)
        np.testing.assert_allclose(
            fresh.jacobian_entries(x, hub, par), gen.jacobian_entries(x, hub, par), rtol=1e-13, atol=0
        )


def test_generated_module_needs_only_math():
    tree = ast.parse(GENERATED.read_text())
    imported = {
        alias.name.split(".")[0] if isinstance(node, ast.Import) else node.module
        for node in ast.walk(tree)
        if isinstance(node, ast.Import | ast.ImportFrom)
        for alias in node.names
    }
    assert imported == {"math"}


def test_generated_rhs_solves_lagrange_equations(derivation):
    """M q'' = f evaluated symbolically at a random point equals the generated accelerations."""
    rng = np.random.default_rng(2)
    x, hub, par = _random_arguments(rng)
    values = dict(zip(derivation.x + derivation.hub + derivation.par, x + hub + par, strict=True))
    m = np.array(derivation.mass_matrix.subs(values).evalf(), dtype=float)
    f = np.array(derivation.forcing.subs(values).evalf(), dtype=float).ravel()
    np.testing.assert_allclose(np.linalg.solve(m, f), gen.rhs(x, hub, par)[4:7], rtol=1e-10)


def test_mass_matrix_matches_the_thesis_form(derivation):
    """Eq. (6.10) in our angle convention: diag((mH + mw) RH^2, [[2 R^2 (mT + m - m cos), m R sin],
    [m R sin, mT + m]]) -- ring translation plus rotation under no slip gives 2 mT R^2."""
    s = {
        n: sp.Symbol(n, real=True)
        for n in ("R", "RH", "mT", "mH", "m", "mw", "phi_T", "spin_angle", "theta_m")
    }
    alpha = s["spin_angle"] + s["phi_T"] + s["theta_m"]
    expected = sp.Matrix(
        [
            [s["RH"] ** 2 * (s["mH"] + s["mw"]), 0, 0],
            [
                0,
                2 * s["R"] ** 2 * (s["mT"] + s["m"] - s["m"] * sp.cos(alpha)),
                s["m"] * s["R"] * sp.sin(alpha),
            ],
            [0, s["m"] * s["R"] * sp.sin(alpha), s["mT"] + s["m"]],
        ]
    )
    assert sp.simplify(derivation.mass_matrix - expected) == sp.zeros(3, 3)


def test_power_balance_energy_rate_is_minus_dissipation():
    """Uniform tire, fixed hub: d(energy)/dt along the generated rhs equals minus the power of the
    viscous dampers and Maxwell dashpots, at random states. Catches sign or factor errors in any
    force, since the energy is built from T and V independently of the equations of motion."""
    model = TireModel({"imbalance_mass": 0.0})
    p = model.p
    u = model.default_inputs()
    rng = np.random.default_rng(3)
    for _ in range(5):
        # the two lateral states (slip_angle_lagged, turn_slip_lagged) store no mechanical energy
        x = rng.normal(size=16) * np.array(
            [1.0, 1e-4, 1e-4, 1e-4, 0.02, 0.03, 0.01, 10, 10, 10, 10, 1, 1, 1e-3, 1e-3, 0]
        )
        xdot = model.derivatives(0.0, x, u)
        h = 1e-6
        e_rate = (model.energy(x + h * xdot, u) - model.energy(x - h * xdot, u)) / (2 * h)
        _, phi_H, phi_T, u_z, wH, wT, wz, f1x, f2x, f1z, f2z, m1, m2, _, _, _ = x
        ux_rate = p.R * wT
        viscous = p.cvx * ux_rate**2 + (p.cvz + p.cT) * wz**2 + p.cvtheta * (wT - wH) ** 2
        maxwell = f1x**2 / p.c1x + f2x**2 / p.c2x + f1z**2 / p.c1z + f2z**2 / p.c2z
        maxwell += m1**2 / p.c1theta + m2**2 / p.c2theta
        assert e_rate == pytest.approx(-(viscous + maxwell), rel=1e-6)


def test_imbalance_force_is_centrifugal_on_the_ring():
    """Ring held (all coordinates and rates zero): the generalized forces of the imbalance are the
    centrifugal force m R Omega^2 pointing at the mass, times the no-slip lever R tangentially."""
    model = TireModel({"imbalance_mass": 0.03, "imbalance_angle": 0.0})
    p = model.p
    omega = 80.0
    for angle in (0.0, math.pi / 2, 2.0):
        x = [angle, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0]
        hub = (0, 0, 0, 0, 0, 0, omega, 0, 0, 0)
        acc = np.array(gen.rhs(x, hub, model._par)[5:7])
        # position of the mass relative to the ring centre: R (-sin a, -cos a)
        force = 0.03 * p.R * omega**2 * np.array([-math.sin(angle), -math.cos(angle)])
        m_tt = 2 * p.R**2 * (p.mT + 0.03 - 0.03 * math.cos(angle))
        m_tz = 0.03 * p.R * math.sin(angle)
        mass = np.array([[m_tt, m_tz], [m_tz, p.mT + 0.03]])
        np.testing.assert_allclose(mass @ acc, [p.R * force[0], force[1]], rtol=1e-10, atol=1e-10)
