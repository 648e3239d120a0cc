"""Lateral force and moment about the contact normal: the out-of-plane part of the tire's derivation.

``derive.py`` derives the planar rigid ring; the road's lateral force and its moment about the
contact-patch normal are added here as a first-order transient slip model with two states
(``slip_angle_lagged``, ``turn_slip_lagged``), and :func:`lateral_constants` turns the unit's FMU
parameters into the model constants they use, so that neither the Python nor the native glue
writes those formulas by hand.
"""

from __future__ import annotations

import sympy as sp

#: The lateral constants of PARAMETER_NAMES, from the FMU parameters LATERAL_PARAMETERS
#: (generated function ``lateral_constants``; the Booleans as 0/1).
LATERAL_NAMES = ("C_alpha", "inv_sigma_alpha", "lag_alpha", "slip_vy", "t_p", "C_Mphi", "inv_sigma_phi")
LATERAL_PARAMETERS = (
    "C_alpha", "relaxation_length", "toe_only_slip_angle", "no_contact_moment", "pneumatic_trail",
    "longitudinal_slip_stiffness", "contact_half_width", "turn_slip_relaxation_length",
)  # fmt: skip


def lateral_equations(g) -> tuple[list[sp.Expr], dict[str, sp.Expr]]:
    """Lateral force and moment about the contact normal: first-order transient slip (out of plane).

    The planar ring carries no lateral dynamics; the road's lateral force and its moment about the
    contact-patch normal follow from the wheel's toe (heading about +Z), toe rate and the lateral
    velocity of its contact point, with the single-contact-point transient model (Pacejka, "Tire
    and Vehicle Dynamics", 3rd ed. 2012, ch. 7, sec. 7.1-7.2; the string model behind it, ch. 5).

    * Kinematic slip angle (steered left positive, the direction of the force it makes):
      ``alpha = toe - vy_contact / V`` (``V = Omega0 R`` the speed, ``vy_contact`` the contact
      point's lateral velocity; ``slip_vy`` = 0 leaves it out, as the thesis does).
    * Relaxation (ch. 7, first-order form ``sigma_alpha d(alpha')/dt + V alpha' = V alpha``, multiplied
      out so that it stays regular at V = 0, where it is the standing tire's lateral spring
      ``C_alpha / sigma_alpha``): ``d(alpha')/dt = (V toe - vy_contact - V alpha') / sigma_alpha``.
      ``lag_alpha`` = 0 (``inv_sigma_alpha`` = 0) uses the kinematic slip without lag
      (``vy_contact / V`` then with ``V >= 1 m/s``).
    * ``Fy = C_alpha alpha'``: a wheel steered left is pushed left (docs/CONTRACT.md).
    * Aligning moment ``-t_p Fy`` (pneumatic trail ``t_p``; ch. 3, brush model: the lateral
      force acts behind the contact centre and turns the wheel back), with the same lagged slip
      ``alpha'`` as the force (the practical-slip form of the MF transient model, ch. 7).
    * Turn-slip (spin) moment. Turn slip ``phi_t = -psi_dot / V`` (ch. 4 sec. 4.3 and ch. 7; camber
      is left out here, ``psi_dot`` the yaw rate of the wheel = toe_rate). Across a contact patch of
      half width ``b`` the spin gives the tread a longitudinal slip ``-y psi_dot / V`` at lateral
      position ``y``; with longitudinal slip stiffness ``C_Fkappa`` spread uniformly over the width
      the moment is ``M = C_Fkappa b^2 / 3 * phi_t`` (brush model with tread width, ch. 3), i.e.
      ``C_Mphi = C_Fkappa b^2 / 3`` and the moment opposes the yaw rate:
      ``-C_Mphi psi_dot / V``, a yaw damper ``C_Mphi / V``. It relaxes over
      ``sigma_phi``: ``sigma_phi d(phi')/dt + V phi' = V phi_t = -psi_dot``, regular at V = 0
      where it is the standing tire's yaw spring ``C_Mphi / sigma_phi``.
    """
    V = g("Omega0") * g("R")
    toe, toe_rate, vy = g("toe"), g("toe_rate"), g("vy_contact")
    alpha_lag, phi_lag = g("slip_angle_lagged"), g("turn_slip_lagged")
    slip_vy = g("slip_vy")
    rhs = [
        g("inv_sigma_alpha") * (V * toe - slip_vy * vy - V * alpha_lag),
        g("inv_sigma_phi") * (-toe_rate - V * phi_lag),
    ]
    alpha_now = toe - slip_vy * vy / sp.Max(V, 1)
    alpha = g("lag_alpha") * alpha_lag + (1 - g("lag_alpha")) * alpha_now
    fy = g("C_alpha") * alpha
    mz = -g("t_p") * fy + g("C_Mphi") * phi_lag
    return rhs, {"Fy_contact": fy, "Mz_contact": mz}


def lateral_constants() -> list[sp.Expr]:
    """LATERAL_NAMES from LATERAL_PARAMETERS: no lag without a relaxation length, the slip velocity
    term unless ``toe_only_slip_angle`` and the contact moment (pneumatic trail, turn-slip stiffness
    C_Mphi = C_Fkappa b^2 / 3 of the brush model with tread width, see _lateral) unless
    ``no_contact_moment`` (the thesis's switches, off by default)."""
    q = {n: sp.Symbol(n, real=True) for n in LATERAL_PARAMETERS}
    lag = q["relaxation_length"] > 0
    moment = sp.Eq(q["no_contact_moment"], 0)
    values = {
        "C_alpha": q["C_alpha"],
        "inv_sigma_alpha": sp.Piecewise((1 / q["relaxation_length"], lag), (0, True)),
        "lag_alpha": sp.Piecewise((1, lag), (0, True)),
        "slip_vy": sp.Piecewise((0, sp.Eq(q["toe_only_slip_angle"], 1)), (1, True)),
        "t_p": sp.Piecewise((q["pneumatic_trail"], moment), (0, True)),
        "C_Mphi": sp.Piecewise(
            (q["longitudinal_slip_stiffness"] * q["contact_half_width"] ** 2 / 3, moment), (0, True)
        ),
        "inv_sigma_phi": 1 / q["turn_slip_relaxation_length"],
    }
    return [values[n] for n in LATERAL_NAMES]
