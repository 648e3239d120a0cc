"""The integration tire's planar ring model as functions of time, for derive.py: the kinematics of
hub and tread ring (no slip at the road), the kinetic energy T, stored energy V, Rayleigh
dissipation D and generalized forces Q of the coordinates (phi_H, phi_T, u_z), and the element
forces on the spindle and the road that the outputs read. derive.py's docstring describes the
model; derive.py turns it into Lagrange's equations in the symbols of STATE_NAMES."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import sympy as sp


@dataclass
class RingModel:
    """T, V, D, Q and the element forces, in the time functions of t below."""

    t: sp.Symbol
    q: list[sp.Expr]  # phi_H, phi_T, u_z
    x_H: sp.Expr  # prescribed hub motion
    z_H: sp.Expr
    spin: sp.Expr  # mean spin angle
    kinetic: sp.Expr
    potential: sp.Expr
    dissipation: sp.Expr
    forces: list[sp.Expr]  # Q, one per coordinate
    u_x: sp.Expr  # fore-aft sidewall deflection
    deltas: tuple[sp.Expr, ...]  # sidewall deflections x, z, theta
    maxwell: tuple[sp.Expr, ...]  # Maxwell element forces along them
    sidewall: tuple[sp.Expr, sp.Expr]  # spring and damper forces on the hub, x and z (no Maxwell)
    counterbalance: sp.Matrix  # reaction of the counterbalance mass on the hub
    road_load: sp.Expr  # contact-patch force


def ring_model(g: Callable[[str], sp.Symbol]) -> RingModel:
    """The model, with ``g`` the symbol of each name of STATE_NAMES, HUB_NAMES and PARAMETER_NAMES."""
    t = sp.Symbol("t")
    R, RH, mT, mH, m, mw = g("R"), g("RH"), g("mT"), g("mH"), g("m"), g("mw")

    # Time functions: generalized coordinates, prescribed hub motion, mean spin angle.
    phi_H, phi_T, u_z = (sp.Function(n)(t) for n in ("phi_H", "phi_T", "u_z"))
    x_H, z_H = sp.Function("x_H")(t), sp.Function("z_H")(t)
    spin = sp.Function("spin_angle")(t)
    q = [phi_H, phi_T, u_z]

    psi_H = spin + phi_H
    psi_T = spin + phi_T
    # No slip at the road: the ring's contact point moves with the road.
    u_x = R * phi_T - x_H
    ring_centre = sp.Matrix([x_H + u_x, z_H + u_z])
    hub_centre = sp.Matrix([x_H, z_H])

    def on_circle(radius: sp.Expr, angle: sp.Expr) -> sp.Matrix:
        return sp.Matrix([-radius * sp.sin(angle), -radius * sp.cos(angle)])

    def speed_sq(pos: sp.Matrix) -> sp.Expr:
        v = pos.diff(t)
        return (v.T * v)[0, 0]

    theta = sp.Symbol("theta", real=True)
    # Uniform rings by integrating over the ring, as the thesis's Maple code (T1, T3), with
    # rho = m / (2 pi R).
    ring_point = ring_centre + on_circle(R, psi_T + theta)
    hub_point = hub_centre + on_circle(RH, psi_H + theta)
    T_ring = mT / (4 * sp.pi) * sp.integrate(sp.expand(speed_sq(ring_point)), (theta, 0, 2 * sp.pi))
    T_hub = mH / (4 * sp.pi) * sp.integrate(sp.expand(speed_sq(hub_point)), (theta, 0, 2 * sp.pi))
    T_imb = m / 2 * speed_sq(ring_centre + on_circle(R, psi_T + g("theta_m")))
    T_cb = mw / 2 * speed_sq(hub_centre + on_circle(RH, psi_H + g("theta_mw")))
    T = T_ring + T_hub + T_imb + T_cb

    # Stored energy: sidewall springs (the radial one with a first-harmonic stiffness variation,
    # preloaded by the static wheel load) and the contact patch with radial run-out.
    Fz = g("Fz_static")
    kz, kT = g("kz"), g("kT")
    z_RO = g("A_RO") * sp.cos(psi_T + g("alpha_RO"))
    kz_local = kz * (1 + g("eps_kz") * sp.cos(psi_T + g("theta_kz")))
    contact_compression = Fz / kT - (z_H + u_z - z_RO)
    V = (
        g("kx") * u_x**2 / 2
        + g("ktheta") * (phi_T - phi_H) ** 2 / 2
        + kz_local * (Fz / kz + u_z) ** 2 / 2
        + kT * contact_compression**2 / 2
    )
    D = (
        g("cvx") * u_x.diff(t) ** 2 / 2
        + g("cvz") * u_z.diff(t) ** 2 / 2
        + g("cvtheta") * (phi_T - phi_H).diff(t) ** 2 / 2
        + g("cT") * contact_compression.diff(t) ** 2 / 2
    )
    # Generalized forces of the Maxwell elements (acting on the hub along +delta, on the ring
    # along -delta) and of the contact-patch force-variation sources.
    Fmx = g("F1x") + g("F2x")
    Fmz = g("F1z") + g("F2z")
    Mm = g("M1theta") + g("M2theta")
    Sx = g("Sx") * sp.cos(psi_T + g("phase_Sx"))
    Sz = g("Sz") * sp.cos(psi_T + g("phase_Sz"))
    deltas = (u_x, u_z, phi_T - phi_H)
    maxwell = (Fmx, Fmz, Mm)
    Q = [
        -sum(F * d.diff(qi) for F, d in zip(maxwell, deltas, strict=True))
        + (R * Sx if qi is phi_T else 0)
        + (Sz if qi is u_z else 0)
        for qi in q
    ]

    # Force of the wheel on the spindle (derive.py adds the Maxwell forces): sidewall springs and
    # dampers, the radial one with the static wheel load, and the reaction of the counterbalance
    # mass to its acceleration relative to the hub centre (thesis p. 23); the road's load.
    r_cb = on_circle(RH, psi_H + g("theta_mw"))
    return RingModel(
        t=t,
        q=q,
        x_H=x_H,
        z_H=z_H,
        spin=spin,
        road_load=kT * contact_compression + g("cT") * contact_compression.diff(t),
        kinetic=T,
        potential=V,
        dissipation=D,
        forces=Q,
        counterbalance=-mw * r_cb.diff(t, 2),
        u_x=u_x,
        deltas=deltas,
        maxwell=maxwell,
        sidewall=(
            g("kx") * u_x + g("cvx") * u_x.diff(t),
            kz_local * (Fz / kz + u_z) + g("cvz") * u_z.diff(t),
        ),
    )
