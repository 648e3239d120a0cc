"""The steering's friction, assist and right-hand-corner force elements, in sympy for derive.py:
the compliant-friction slider (elasto-plastic; the rack in the housing and the empirical column),
the hydraulic assist with its valve curve and lag, and the right-hand corner's tie rod, toe and
transient slip. ``c`` maps the constants of the equations (derive.CONSTANT_NAMES) to symbols."""

from __future__ import annotations

import sympy as sp


def is_on(flag: sp.Expr) -> sp.Expr:
    """The condition of a 0/1 constant."""
    return sp.Eq(flag, 1)


def slip_fraction(abs_z: sp.Expr, z_ba: sp.Expr, z_ss: sp.Expr) -> sp.Expr:
    """alpha(|z|): 0 up to the elastic limit z_ba, smoothstep (C1) to 1 at break-away z_ss."""
    s = (abs_z - z_ba) / (z_ss - z_ba)
    return sp.Piecewise((0, abs_z <= z_ba), (1, s >= 1), (s**2 * (3 - 2 * s), True))


def elasto_plastic_rate(v: sp.Expr, z: sp.Expr, z_ba: sp.Expr, z_ss: sp.Expr) -> sp.Expr:
    """dz/dt of a compliant-friction element: elastic (= v) while unloading (z v <= 0), else the
    slider slips with the fraction alpha(|z|) |z| / z_ss of the relative velocity."""
    abs_z = sp.Abs(z)
    loading = v * (1 - slip_fraction(abs_z, z_ba, z_ss) * abs_z / z_ss)
    return sp.Piecewise((v, z * v <= 0), (loading, True))


def opposite_corner_terms(c: dict[str, sp.Symbol], y_rack: sp.Expr, x: list[sp.Symbol]) -> tuple:
    """Force of the right tie rod on the rack, the rates of the corner's states and its toe
    (opposite_corner.py); force and rates zero when the corner is off."""
    psi, w_psi, alpha, phi = x
    on = is_on(c["opposite"])
    k, arm, e = c["opposite_Ktr"], c["opposite_arm"], c["opposite_tie_rod_direction"]
    ratio, lever, speed = c["opposite_toe_ratio"], c["opposite_contact_lever"], c["opposite_speed"]
    stretch = k * (arm * psi - e * y_rack)
    fy = c["opposite_C_alpha"] * alpha
    mz = -c["opposite_pneumatic_trail"] * fy + c["opposite_C_Mphi"] * phi
    acc = (-arm * stretch + lever * fy + ratio * mz - c["opposite_toe_damping"] * w_psi) / c[
        "opposite_inertia"
    ]
    d_alpha = (speed * ratio * psi - lever * w_psi - speed * alpha) * c["opposite_inv_sigma"]
    d_phi = (-ratio * w_psi - speed * phi) * c["opposite_inv_sigma_phi"]
    rates = [sp.Piecewise((r, on), (0, True)) for r in (w_psi, acc, d_alpha, d_phi)]
    return sp.Piecewise((e * stretch, on), (0, True)), rates, ratio * psi


def hydraulic_assist(c: dict[str, sp.Symbol], windup: sp.Expr, lagged: sp.Symbol) -> tuple[sp.Expr, sp.Expr]:
    """The hydraulic assist: its force on the rack (the reaction is on the housing) and the rate
    of its lagged state. The static valve curve is ``B windup`` up to ``assist_windup``, then
    ``F_k + S tanh(B (|windup| - assist_windup) / S)`` (odd in the windup) with ``F_k`` the
    force at the end of the linear range and ``S = assist_force_max - F_k``: slope B and zero
    curvature at the knee, bounded by ``assist_force_max``. With a lag the force is the state,
    ``tau dF/dt = F_static - F``; without (``tau = 0``) the static force acts and the state rests."""
    b, knee, knee_force, span = c["B"], c["assist_windup"], c["assist_knee_force"], c["assist_span"]
    static = sp.Piecewise(
        (knee_force + span * sp.tanh(b * (windup - knee) / span), windup > knee),
        (-knee_force - span * sp.tanh(b * (-windup - knee) / span), windup < -knee),
        (b * windup, True),
    )
    acting = sp.Piecewise((lagged, is_on(c["assist_lag"])), (static, True))
    return acting, (static - lagged) * c["inv_tau_assist"]
