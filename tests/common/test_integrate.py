"""TR-BDF2 stepping: second order, L-stable, exact for constants, independent of the split."""

import math

import numpy as np

from fmus.common.integrate import advance


def _oscillator(omega: float, zeta: float):
    jac = np.array([[0.0, 1.0], [-(omega**2), -2.0 * zeta * omega]])
    return (lambda t, x: jac @ x), (lambda t, x: jac)


def test_second_order_convergence_on_damped_oscillator():
    omega, zeta = 2.0 * math.pi * 14.0, 0.05
    f, jac = _oscillator(omega, zeta)
    x0 = np.array([1.0, 0.0])
    wd = omega * math.sqrt(1 - zeta**2)
    t_end = 0.1
    exact = math.exp(-zeta * omega * t_end) * (
        math.cos(wd * t_end) + zeta * omega / wd * math.sin(wd * t_end)
    )
    errors = [abs(advance(f, jac, 0.0, x0, t_end, h)[0] - exact) for h in (1e-3, 5e-4, 2.5e-4)]
    orders = [math.log2(errors[i] / errors[i + 1]) for i in range(2)]
    assert all(1.8 < p < 2.2 for p in orders), orders


def test_l_stable_on_very_stiff_decay():
    # lambda h = -1e6: a trapezoidal rule would flip sign each step; TR-BDF2 damps it.
    f = lambda t, x: -1e7 * x  # noqa: E731
    x = advance(f, lambda t, x: np.array([[-1e7]]), 0.0, np.array([1.0]), 0.1, 0.1)
    assert abs(x[0]) < 1e-3


def test_finite_difference_jacobian_gives_same_result_as_analytic():
    f, jac = _oscillator(50.0, 0.1)
    x0 = np.array([0.3, -2.0])
    a = advance(f, jac, 0.0, x0, 0.05, 1e-3)
    b = advance(f, None, 0.0, x0, 0.05, 1e-3)
    assert np.allclose(a, b, rtol=1e-7, atol=1e-10)


def test_communication_step_split_changes_little():
    f, jac = _oscillator(2.0 * math.pi * 14.0, 0.02)
    x0 = np.array([1.0, 0.0])
    one = advance(f, jac, 0.0, x0, 0.5, 2.5e-4)
    x = x0
    for i in range(1000):  # 0.5 ms communication steps, each split into substeps
        x = advance(f, jac, i * 5e-4, x, 5e-4, 2.5e-4)
    assert np.allclose(one, x, atol=1e-12)
