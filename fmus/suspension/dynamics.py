"""The terms of the suspension's equations of motion in Kane form, ``M(q) qdd + h(q, qd) = Q + Qg``,
for derive.py: the inertia and gravity of the arms, the spindle and the wheel assembly, the
generalized forces of the tire, the spring and damper, the arm bushings and the tie rod, and the
direct kinetic energy the tests check M against; all from the points of the bodies in ``q``
(derive.py) and the runtime parameters ``P`` (derive.P_NAMES)."""

from __future__ import annotations

import sympy as sp


def bias(J: sp.Matrix, q: sp.Matrix, qd: sp.Matrix) -> sp.Matrix:
    """(dJ/dt) qd: the velocity-product part of the acceleration J qdd + (dJ/dt) qd."""
    v = J * qd
    return v.jacobian(q) * qd


def spindle_inertia(P: dict) -> sp.Matrix:
    """The spindle plus wheel-assembly inertia tensor in the spindle frame."""
    return sp.Matrix(
        [
            [P["Ib_xx"], P["Ib_xy"], P["Ib_xz"]],
            [P["Ib_xy"], P["Ib_yy"], P["Ib_yz"]],
            [P["Ib_xz"], P["Ib_yz"], P["Ib_zz"]],
        ]
    )


def inertia_terms(
    bodies: list, q: sp.Matrix, qd: sp.Matrix, P: dict, W_sp: sp.Matrix
) -> tuple[sp.Matrix, sp.Matrix, sp.Matrix]:
    """M, h and the gravity force Qg of the point masses ``bodies`` (mass, position), the arms'
    rotations and the spindle's, whose body-frame angular velocity is ``W_sp qd``."""
    M = sp.zeros(7, 7)
    h = sp.zeros(7, 1)
    Qg = sp.zeros(7, 1)
    for m, r in bodies:
        J = r.jacobian(q)
        M += m * J.T * J
        h += m * J.T * bias(J, q, qd)
        Qg += -m * P["g"] * J[2, :].T
    # arm rotations about X (Ixx about the CG axis parallel to X, as in App. C)
    M[2, 2] += P["Ixx_la"]
    M[0, 0] += P["Ixx_ua"]
    # spindle rotation
    Ib = spindle_inertia(P)
    M += W_sp.T * Ib * W_sp
    w = W_sp * qd
    h += W_sp.T * (Ib * bias(W_sp, q, qd) + w.cross(Ib * w))
    return M, h, Qg


def generalized_forces(
    P: dict,
    u: dict,
    q: sp.Matrix,
    qd: sp.Matrix,
    wheel_centre: sp.Matrix,
    fy_point: sp.Matrix,
    spring_mount: sp.Matrix,
    tie_rod_outer: sp.Matrix,
    W_sp_global: sp.Matrix,
) -> tuple[sp.Matrix, sp.Expr, sp.Expr, sp.Matrix]:
    """Q (virtual work of each force) of the tire, the spring and damper, the bushings and the tie
    rod (inputs ``u``: derive.U_NAMES); the spring's and the tie rod's tension and the tie rod's
    unit vector from its inner to its outer joint."""

    def point(name: str) -> sp.Matrix:
        return sp.Matrix([P[name + "_x"], P[name + "_y"], P[name + "_z"]])

    J_wc = wheel_centre.jacobian(q)
    J_fy = fy_point.jacobian(q)
    # Tire forces at the wheel centre, the lateral force at its point of application (the contact
    # patch, or App. C's wheel centre), and the road's moment about the contact normal (global +Z
    # on a flat road) on the spindle: its virtual work is Mz * omega_Z, so Q = Mz * dOmega_Z/dqd.
    Q = J_wc.T * sp.Matrix([u["Fx_hub"], 0, u["Fz_hub"]]) + J_fy.T * sp.Matrix([0, u["Fy_contact"], 0])
    Q += u["Mz_contact"] * W_sp_global[2, :].T
    d_sp = spring_mount - point("CHM")
    l_sp = sp.sqrt((d_sp.T * d_sp)[0])
    J_sm = spring_mount.jacobian(q)
    grad_sp = (d_sp.T / l_sp) * J_sm  # dl/dq (1x7)
    spring_tension = P["Ksp"] * (l_sp - P["spring_free"]) + P["Csp"] * (grad_sp * qd)[0]
    Q += -spring_tension * grad_sp.T
    # App. C's damper: -Csp times the whole velocity vector of the mount, through the mount's
    # Jacobian (Dashpot_force . d(LA_SM_inst_XYZ)/dq); it also resists transverse mount motion.
    Q += -P["Csp_vector"] * J_sm.T * (J_sm * qd)
    Q[1] += P["F_uca0"] - P["Kuca"] * q[1] - P["Cuca"] * qd[1]
    Q[3] += P["F_lca0"] - P["Klca"] * q[3] - P["Clca"] * qd[3]
    inner = point("TR") + sp.Matrix([0, u["y_rack"], 0])
    d_tr = tie_rod_outer - inner
    l_tr = sp.sqrt((d_tr.T * d_tr)[0])
    grad_tr = (d_tr.T / l_tr) * tie_rod_outer.jacobian(q)
    tr_rate = (grad_tr * qd)[0] - d_tr[1] / l_tr * u["vy_rack"]
    tr_tension = P["Ktr"] * (l_tr - P["tr_free"]) + P["Ctr"] * tr_rate
    Q += -tr_tension * grad_tr.T
    return Q, spring_tension, tr_tension, d_tr / l_tr


def kinetic_energy(bodies: list, q: sp.Matrix, qd: sp.Matrix, P: dict, W_sp: sp.Matrix) -> sp.Expr:
    """Direct kinetic energy, as App. C writes it (used by the tests, not generated)."""
    T = 0
    for m, r in bodies:
        v = r.jacobian(q) * qd
        T += m * (v.T * v)[0] / 2
    T += P["Ixx_la"] * qd[2] ** 2 / 2 + P["Ixx_ua"] * qd[0] ** 2 / 2
    w = W_sp * qd
    T += (w.T * spindle_inertia(P) * w)[0] / 2
    return T
