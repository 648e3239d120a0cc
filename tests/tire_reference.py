"""First-order hub forces of the tire with the hub fixed, derived by hand from the thesis's energies.

A reference that shares no code with the unit (not ``fmus/tire/derive.py``, not its generated
equations): the rigid ring of thesis Ch. 6 linearised about steady rolling, written out here.
With the hub fixed the ring has three coordinates (the unit's ``q``):

* ``u_z`` (ring centre above the hub): ``(mT + m) u_z'' + (Kz + KT) u_z = F_z``, the radial sidewall
  ``Kz`` and the contact patch ``KT`` in parallel (the road carries the rest of the load);
* ``phi_T`` (ring rotation; no slip: ``u_x = R phi_T``): translation and rotation of the ring give
  ``2 (mT + m) R^2 phi_T''``, the tangential sidewall ``Kx R^2`` and the torsional one ``Ktheta``
  to the hub, and the imbalance's generalised force ``R F_x`` (its centrifugal force is radial: no
  moment about the ring centre);
* ``phi_H`` (hub rotation): ``mH RH^2 phi_H'' + Ktheta (phi_H - phi_T) = 0``.

``K`` are complex dynamic stiffnesses at the wheel order ``Omega = speed / R``: spring, damper and
two Maxwell elements ``k c s / (k + c s)`` (thesis eq. 3.52-3.66, ``s = i Omega``). The imbalance
``m`` on the ring at tire angle ``theta_m`` (a feature at angle ``a`` sits at ``psi + a`` from the
downward vertical, at ``R (-sin, -cos)`` from the centre) pulls the ring outward with
``m R Omega^2``: ``F_x = -m R Omega^2 sin(psi + theta_m)``, ``F_z = -m R Omega^2 cos(psi + theta_m)``.
The force of the wheel on the spindle is the sidewall force, ``Kx u_x`` and ``Kz u_z``, plus the
counterbalance's centrifugal force ``mw RH Omega^2`` at its own angle (a rim weight pulls the
spindle directly). The imbalance's own inertia is kept only as added mass (m / mT = 0.4 % at 28 g);
its time-varying inertia terms are second order.
"""

from __future__ import annotations

import cmath
import math
from collections.abc import Mapping

import numpy as np


def _maxwell(k: float, c: float, s: complex) -> complex:
    return 0.0 if k <= 0.0 or c <= 0.0 else k * c * s / (k + c * s)


def _sidewall(p: Mapping[str, float], direction: str, s: complex) -> complex:
    spring, damper = ("ktheta", "cvtheta") if direction == "theta" else (f"k{direction}", f"cv{direction}")
    maxwell = sum(_maxwell(p[f"k{i}{direction}"], p[f"c{i}{direction}"], s) for i in (1, 2))
    return p[spring] + p[damper] * s + maxwell


def fixed_hub_forces(p: Mapping[str, float], speed: float) -> dict[str, complex]:
    """Complex first-order amplitudes ``A`` of ``Fx_hub`` and ``Fz_hub``: the force is
    ``|A| cos(wheel_angle + arg A)``. ``p``: the tire's parameters by their declared names."""
    omega = speed / p["R"]
    s = 1j * omega
    m, theta_m = p["imbalance_mass"], p["imbalance_angle"]
    pull = m * p["R"] * omega**2 * cmath.exp(1j * theta_m)  # e^{i psi} carries the rotation
    force_x, force_z = pull * 1j, -pull  # -sin(psi + a) = Re(i e^{i(psi + a)}), -cos = Re(-e^{...})
    kx, kz, ktheta = (_sidewall(p, d, s) for d in ("x", "z", "theta"))
    ring = p["mT"] + m
    u_z = force_z / (ring * s**2 + kz + p["kT"] + p["cT"] * s)
    inertia_ring, inertia_hub = 2.0 * ring * p["R"] ** 2, p["mH"] * p["RH"] ** 2
    tangential = np.array(
        [[inertia_ring * s**2 + kx * p["R"] ** 2 + ktheta, -ktheta], [-ktheta, inertia_hub * s**2 + ktheta]]
    )
    phi_t, _phi_h = np.linalg.solve(tangential, np.array([p["R"] * force_x, 0.0]))
    rim = p["counterbalance_mass"] * p["RH"] * omega**2 * cmath.exp(1j * p["counterbalance_angle"])
    return {"Fx_hub": complex(kx * p["R"] * phi_t) + rim * 1j, "Fz_hub": complex(kz * u_z) - rim}


def first_harmonic(angle: np.ndarray, signal: np.ndarray) -> complex:
    """Least-squares ``A`` of ``signal = |A| cos(angle + arg A) + mean``."""
    basis = np.column_stack([np.cos(angle), np.sin(angle), np.ones_like(angle)])
    (a, b, _), *_ = np.linalg.lstsq(basis, signal, rcond=None)
    return complex(a, -b)


def phase_difference(a: complex, b: complex) -> float:
    """arg a - arg b wrapped to (-pi, pi]."""
    return math.remainder(cmath.phase(a) - cmath.phase(b), 2.0 * math.pi)
