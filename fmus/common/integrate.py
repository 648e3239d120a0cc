"""Fixed-substep implicit integration for stiff unit models.

TR-BDF2 (Bank et al. 1985; Hosea & Shampine 1996): a trapezoidal stage to ``t + gamma h``
followed by a BDF2 stage to ``t + h``, with ``gamma = 2 - sqrt(2)`` so both stages share one
Newton matrix ``I - d h J``. It is second order, L-stable (the ~470 Hz steering-housing mode
and the 1e-4 s tire torsional damping are damped, not rung) and one-step: the state at a
communication point is the whole integrator state, which keeps fmi2GetFMUstate exact.

Substeps have a fixed maximum size and split each communication step evenly, so halving the
communication step changes the result only by the integrator's own (small) error.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from scipy.linalg.lapack import dgetrf, dgetrs

from .errors import StepFailedError

Rhs = Callable[[float, np.ndarray], np.ndarray]
Jacobian = Callable[[float, np.ndarray], np.ndarray]

GAMMA = 2.0 - math.sqrt(2.0)
D = GAMMA / 2.0  # diagonal coefficient shared by both stages


def finite_difference_jacobian(f: Rhs, t: float, x: np.ndarray, fx: np.ndarray | None = None) -> np.ndarray:
    """Forward-difference Jacobian of ``f`` at ``(t, x)``."""
    fx = f(t, x) if fx is None else fx
    n = x.size
    jac = np.empty((n, n))
    for i in range(n):
        h = 1e-7 * max(1.0, abs(x[i]))
        xp = x.copy()
        xp[i] += h
        jac[:, i] = (f(t, xp) - fx) / h
    return jac


def _newton(
    f: Rhs,
    t: float,
    guess: np.ndarray,
    rhs_const: np.ndarray,
    dh: float,
    lu: tuple,
    tol: float,
    max_iter: int,
) -> np.ndarray:
    """Solve y = rhs_const + dh f(t, y) by simplified Newton with a factorised matrix."""
    y = guess.copy()
    for _ in range(max_iter):
        residual = y - rhs_const - dh * f(t, y)
        delta, _ = dgetrs(*lu, residual)
        y -= delta
        scale = tol * (1.0 + np.abs(y))
        if np.all(np.abs(delta) <= scale):
            return y
    raise StepFailedError(f"Newton iteration did not converge at t = {t:.6g} s")


def trbdf2_step(
    f: Rhs, jac: Jacobian | None, t: float, x: np.ndarray, h: float, tol: float = 1e-10, max_iter: int = 25
) -> np.ndarray:
    """One TR-BDF2 step of size ``h`` from ``(t, x)``."""
    fx = f(t, x)
    j = finite_difference_jacobian(f, t, x, fx) if jac is None else jac(t, x)
    # LAPACK directly: scipy.linalg.lu_factor/lu_solve add input checks that cost more than the
    # factorisation of these small matrices.
    lu_matrix, pivots, info = dgetrf(np.eye(x.size) - D * h * j)
    if info != 0:
        raise StepFailedError(f"singular Newton matrix at t = {t:.6g} s")
    lu = (lu_matrix, pivots)
    # Stage 1: trapezoid to t + gamma h.
    x_g = _newton(f, t + GAMMA * h, x + h * fx * GAMMA, x + D * h * fx, D * h, lu, tol, max_iter)
    # Stage 2: BDF2 through x, x_g to t + h.
    c = 1.0 / (GAMMA * (2.0 - GAMMA))
    const = c * x_g - c * (1.0 - GAMMA) ** 2 * x
    x_new = _newton(f, t + h, 2.0 * x_g - x, const, D * h, lu, tol, max_iter)
    if not np.all(np.isfinite(x_new)):
        raise StepFailedError(f"state became non-finite at t = {t + h:.6g} s")
    return x_new


def advance(
    f: Rhs, jac: Jacobian | None, t: float, x: np.ndarray, dt: float, max_substep: float, tol: float = 1e-10
) -> np.ndarray:
    """Integrate from ``t`` to ``t + dt`` in equal TR-BDF2 substeps no longer than ``max_substep``."""
    if dt <= 0.0:
        return x.copy()
    n = max(1, math.ceil(dt / max_substep - 1e-9))
    h = dt / n
    for i in range(n):
        x = trbdf2_step(f, jac, t + i * h, x, h, tol)
    return x
