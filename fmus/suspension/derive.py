"""Symbolic derivation of the double-wishbone suspension equations (thesis App. C), generating code.

Run ``python -m fmus.suspension.derive`` to regenerate ``fmus/suspension/generated.py`` (plain
numpy/math code, no sympy at run time) and the native C ``native/suspension_equations.c/.h``
(the same :mod:`fmus.common.codegen` functions). The definitions follow the Maple code of
Appendix C:

* Frames. The chassis reference (origin) lies midway between the LCA bushings. The Maple frame is
  right-handed with X forward, Y outboard and Z up, i.e. exactly ISO 8855 for the front-left
  corner (+Y = left = outboard): the UCA ball joint lies behind the LCA ball joint (positive
  caster), the kingpin top leans inboard, the tie rod sits ahead of the axle (front steer).
* Arms rotate about X: a point p of an arm is ``origin + (DX, 0, 0) + Rx(alpha) p``. Maple writes
  ``Transpose([[1,0,0],[0,c,s],[0,-s,c]])`` which is the right-hand rotation ``Rx(alpha)``.
* Spindle: frame at the LCA outer ball joint, ``R = Rx(theta) Ry(phi) Rz(psi)`` (again the
  transposes of Maple's SP_rot1..3, all right-hand rotations). Its z axis runs through the upper
  ball joint (0, 0, SP_uj_z), so psi is the knuckle rotation about the kingpin axis, positive
  steering left; theta is the kingpin (camber-plane) inclination, phi the caster-plane angle.
* Kinetic energy: UCA and LCA with mass at the CG and Ixx about X; spindle with its full
  inertia tensor in the spindle frame (the runtime passes the spindle plus wheel-assembly tensor)
  and the wheel assembly's translational mass as a point mass at the wheel centre. With the
  runtime switch ``appendix_c_kinetic_energy`` the wheel mass and tensor are zero and T is App.
  C's ``T`` exactly (UCA, LCA, spindle only).
* Constraints: spindle upper joint = UCA outer ball joint (3 holonomic equations).
* Sign comments. App. C's comments ("camber is positive if theta is negative by RH rule", same
  for caster and steer) describe its SP_rot matrices; the positions use their transposes,
  i.e. right-hand rotations by +theta, +phi, +psi. We keep exactly those position formulas, so
  the design angles (theta = +14.76 deg, phi = -6.41 deg) are App. C's. phi < 0 tilts the
  kingpin top rearwards: positive caster in the SAE sense.
* Force elements (where we depart from the listing, and why; each departure has a runtime
  switch in equations.py that restores App. C):
  - shock damper: axial, -Csp * dl/dt along the spring line (``Csp``). App. C damps the whole
    relative velocity vector of the mounts (``Dashpot_force = -C_susp d/dt(Spring_Inst_len)``,
    dotted with the mount's Jacobian), which also resists transverse motion a strut cannot: the
    generated code carries both, ``Csp`` (axial) and ``Csp_vector`` (App. C form), and the
    runtime sets one of them to zero (switch ``appendix_c_damper``);
  - lateral road force: applied at the spindle-fixed point ``SP_fy``. Ours is the contact point
    (the wheel centre minus the loaded radius, global -Z, in the design configuration). App. C adds
    to the wheel centre the offset <R phi_T cos(psi), R phi_T sin(psi), u_z - R>; its q-derivative
    vanishes except for R phi_T cos(psi) in the psi equation, a product of two small
    perturbations (tread-ring fore-aft offset u_x ~ 0.3 mm times Fy) that the contract cannot
    carry (phi_T is a tire state), so App. C's Fy effectively acts at the wheel centre (switch
    ``appendix_c_lateral_force``: ``SP_fy = Wf``) and loses the caster-trail lever that makes it a
    restoring force;
  - moment of the road about the contact normal (``Mz_contact``, contract sec. 9; App. C has
    none): a pure moment about global +Z on the spindle, generalized force ``Mz dOmega_Z/dqd``
    with ``Omega_Z`` the spindle's global angular velocity about Z;
  - wheel assembly: point mass M_T - M_ring at the wheel centre (the tread ring's translation
    is in the tire unit and reaches the spindle via the sidewall forces) plus a diametral
    inertia about axes normal to the spin axis, sized so that the total inertia about the
    kingpin equals It (the spin inertia is in the tire unit). App. C's listing has none of it.
* Toe output: heading of the wheel spin axis about global +Z (steer left positive), not psi
  itself (psi turns about the inclined kingpin; toe ~ 0.96 psi).

Equations of motion (Lagrange with multipliers, in the equivalent Kane form):
``M(q) qdd + h(q, qd) = Q(q, qd, u) + A(q)^T lambda`` with ``A(q) qdd = gamma = -(dA/dt) qd``. Only
geometry and inertia terms are generated; force laws are assembled in equations.py.
"""

from __future__ import annotations

import pathlib

import sympy as sp

from ..common import codegen, codegen_c
from ..common.feedthrough import DerivedOutputs
from .dynamics import bias, generalized_forces, inertia_terms, kinetic_energy

Q_NAMES = ("alpha_uca", "DX_uca", "alpha_lca", "DX_lca", "theta", "phi", "psi")

# Runtime parameter vector of the generated functions, in order (all SI: m, kg, kg.m2, m/s2).
P_NAMES = (
    # LCA (LA frame at the chassis reference)
    "LCA_OBJ_x", "LCA_OBJ_y", "LCA_OBJ_z",
    "LCA_CG_x", "LCA_CG_y", "LCA_CG_z",
    "Susp_mnt_x", "Susp_mnt_y", "Susp_mnt_z",
    # UCA (UA frame origin relative to the chassis reference, points in the UA frame)
    "UA_ref_x", "UA_ref_y", "UA_ref_z",
    "UA_x", "UA_y", "UA_z",
    "UA_CG_x", "UA_CG_y", "UA_CG_z",
    # spindle points in the spindle frame
    "SP_uj_x", "SP_uj_y", "SP_uj_z",
    "SP_CG_x", "SP_CG_y", "SP_CG_z",
    "SP_tr_x", "SP_tr_y", "SP_tr_z",
    "Wf_x", "Wf_y", "Wf_z",
    "SP_cp_x", "SP_cp_y", "SP_cp_z",  # spindle-fixed point at the tire contact patch
    "SP_fy_x", "SP_fy_y", "SP_fy_z",  # spindle-fixed point where Fy_contact is applied
    "axle_x", "axle_y", "axle_z",  # wheel spin axis (unit vector) in the spindle frame
    # inertia
    "M_UA", "M_LA", "M_SP", "M_wheel",
    "Ixx_ua", "Ixx_la",
    "Ib_xx", "Ib_yy", "Ib_zz", "Ib_xy", "Ib_xz", "Ib_yz",  # spindle + wheel tensor, spindle frame
    "g",
    # force elements (free lengths and preloads come from the design equilibrium at run time)
    "CHM_x", "CHM_y", "CHM_z", "Ksp", "Csp", "Csp_vector", "spring_free",
    "Kuca", "Cuca", "F_uca0", "Klca", "Clca", "F_lca0",
    "TR_x", "TR_y", "TR_z", "Ktr", "Ctr", "tr_free",
)  # fmt: skip

#: Inputs of the generated right-hand side, in order.
U_NAMES = ("Fx_hub", "Fz_hub", "Fy_contact", "y_rack", "vy_rack", "Mz_contact")


# Right-hand (active) rotations about X, Y, Z, as App. C's transposed Maple matrices.
rot_x, rot_y, rot_z = sp.rot_ccw_axis1, sp.rot_ccw_axis2, sp.rot_ccw_axis3


def derive() -> dict:
    """Return the symbolic model: dict of named sympy matrices plus the symbols used."""
    q = sp.Matrix(sp.symbols("q0:7", real=True))
    qd = sp.Matrix(sp.symbols("qd0:7", real=True))
    P = {n: sp.Symbol(n, real=True) for n in P_NAMES}
    alpha_uca, DX_uca, alpha_lca, DX_lca, theta, phi, psi = q

    def vec(prefix: str) -> sp.Matrix:
        return sp.Matrix([P[prefix + "_x"], P[prefix + "_y"], P[prefix + "_z"]])

    # LCA
    R_la = rot_x(alpha_lca)
    la_origin = sp.Matrix([DX_lca, 0, 0])
    lca_cg = la_origin + R_la * vec("LCA_CG")
    lca_obj = la_origin + R_la * vec("LCA_OBJ")
    spring_mount = la_origin + R_la * vec("Susp_mnt")
    # UCA
    R_ua = rot_x(alpha_uca)
    ua_origin = vec("UA_ref") + sp.Matrix([DX_uca, 0, 0])
    uca_cg = ua_origin + R_ua * vec("UA_CG")
    uca_obj = ua_origin + R_ua * vec("UA")
    # spindle
    R_sp = rot_x(theta) * rot_y(phi) * rot_z(psi)
    sp_cg = lca_obj + R_sp * vec("SP_CG")
    sp_uj = lca_obj + R_sp * vec("SP_uj")
    sp_tr = lca_obj + R_sp * vec("SP_tr")
    wheel_centre = lca_obj + R_sp * vec("Wf")
    contact = lca_obj + R_sp * vec("SP_cp")
    fy_point = lca_obj + R_sp * vec("SP_fy")
    axle = R_sp * vec("axle")

    # angular velocities
    ex, ey, ez = sp.Matrix([1, 0, 0]), sp.Matrix([0, 1, 0]), sp.Matrix([0, 0, 1])
    thd, phd, psd = qd[4], qd[5], qd[6]
    w_sp_global = thd * ex + rot_x(theta) * (phd * ey + rot_y(phi) * (psd * ez))
    w_sp_body = sp.simplify(R_sp.T * w_sp_global)
    W_sp = w_sp_body.jacobian(qd)  # body-frame angular-velocity Jacobian (3x7)
    W_sp_global = w_sp_global.jacobian(qd)  # global-frame angular-velocity Jacobian (3x7)

    def jac(r: sp.Matrix) -> sp.Matrix:
        return r.jacobian(q)

    bodies = [(P["M_LA"], lca_cg), (P["M_UA"], uca_cg), (P["M_SP"], sp_cg), (P["M_wheel"], wheel_centre)]
    M, h, Qg = inertia_terms(bodies, q, qd, P, W_sp)

    c = sp_uj - uca_obj
    A = jac(c)
    gamma = -bias(A, q, qd)

    J_wc = jac(wheel_centre)
    toe = sp.atan2(-axle[0], axle[1])

    u = {n: sp.Symbol(n, real=True) for n in U_NAMES}
    J_cp = jac(contact)
    Q, spring_tension, tr_tension, tr_dir = generalized_forces(
        P, u, q, qd, wheel_centre, fy_point, spring_mount, sp_tr, W_sp_global
    )
    return {
        "q": q,
        "qd": qd,
        "P": P,
        "u": u,
        "rhs": Q + Qg - h,
        "tr_tension": sp.Matrix([tr_tension]),
        "tr_dir": tr_dir,
        "spring_tension": sp.Matrix([spring_tension]),
        "M": M,
        "h": h,
        "Qg": Qg,
        "c": c,
        "A": A,
        "gamma": gamma,
        "wheel_centre": wheel_centre,
        "J_wc": J_wc,
        "a_wc_bias": bias(J_wc, q, qd),
        "J_cp": J_cp,
        "v_cp": J_cp * qd,
        "W_sp_global": W_sp_global,
        "potential_gravity": sum(P["g"] * mb * r[2] for mb, r in bodies),
        "tr_outer": sp_tr,
        "J_tr": jac(sp_tr),
        "spring_mount": spring_mount,
        "J_sm": jac(spring_mount),
        "toe": sp.Matrix([toe]),
        "toe_grad": sp.Matrix([toe]).jacobian(q),
        "R_sp": R_sp,
        "kinetic_energy": kinetic_energy(bodies, q, qd, P, W_sp),
    }


def fmu_outputs(m: dict) -> DerivedOutputs:
    """Every FMU output (``SuspensionModel.outputs``) in the state, the parameters and the FMU
    inputs, for the declared direct feed-through (:mod:`fmus.common.feedthrough`).

    The accelerations solve the KKT system ``[[M, -A^T], [A, 0]] [qdd; lambda] = [rhs; gamma]``
    (with ``lock_toe`` one more row, of the state alone): each is written as a function of every
    symbol of that system, which is what a dense solve makes it. The static tie-rod force is a
    constant of the parameters (the design equilibrium)."""
    q, qd = list(m["q"]), list(m["qd"])
    system = (*m["M"], *m["A"], *m["rhs"], *m["gamma"])
    knowns = sorted(set().union(*(sp.sympify(e).free_symbols for e in system)), key=str)
    qdd = sp.Matrix([sp.Function(f"qdd{i}", real=True)(*knowns) for i in range(len(q))])
    a_wc = m["J_wc"] * qdd + m["a_wc_bias"]
    v_wc = m["J_wc"] * m["qd"]
    static = sp.Symbol("F_tierod_static", real=True)
    # with appendix_c_damper, the vector damper's component along the strut
    d_sp = m["spring_mount"] - sp.Matrix([m["P"][f"CHM_{a}"] for a in "xyz"])
    vector_damper = (
        sp.Symbol("appendix_c_damper", real=True)
        * m["P"]["Csp"]
        * (d_sp.T * m["J_sm"] * m["qd"])[0]
        / sp.sqrt((d_sp.T * d_sp)[0])
    )
    rest = {a: sp.Symbol(f"{a}_hub_rest", real=True) for a in ("x", "z")}  # wheel centre at rest
    outputs = {
        "x_hub": m["wheel_centre"][0] - rest["x"],
        "z_hub": m["wheel_centre"][2] - rest["z"],
        "vx_hub": v_wc[0],
        "vz_hub": v_wc[2],
        "ax_hub": a_wc[0],
        "az_hub": a_wc[2],
        "toe": m["toe"][0],
        "toe_rate": (m["toe_grad"] * m["qd"])[0],
        "vy_contact": m["v_cp"][1],
        "F_tierod": m["tr_tension"][0] - static,
        # the tie rod pulls the rack towards its outer joint; the preload is balanced at rest
        "F_rack": m["tr_tension"][0] * m["tr_dir"][1] - static * sp.Symbol("ey_rest", real=True),
        "F_tierod_static": static,
        "F_spring": -m["spring_tension"][0] - vector_damper,
        "camber": q[4],
        "caster": q[5],
        "constraint_residual": sp.sqrt((m["c"].T * m["c"])[0]),
        **dict(zip(Q_NAMES, q, strict=True)),
    }
    return DerivedOutputs(outputs, m["u"], frozenset(q + qd))


# --------------------------------------------------------------------------------------------
# code generation

GENERATED_PATH = pathlib.Path(__file__).with_name("generated.py")
_DOC = "Generated by fmus/suspension/derive.py from the App. C definitions. Do not edit."
_Q = codegen.Argument("q", tuple(f"q{i}" for i in range(7)))
_QD = codegen.Argument("qd", tuple(f"qd{i}" for i in range(7)))
_U = codegen.Argument("u", U_NAMES)
_P = codegen.Argument("P", P_NAMES)


def _function(
    name: str, arguments: tuple, results: list[tuple[str, sp.Matrix]], doc: str
) -> codegen.Function:
    return codegen.Function(name, doc, arguments, tuple(codegen.Result(n, m, "array") for n, m in results))


def functions(m: dict) -> list[codegen.Function]:
    """The generated functions (geometry and inertia terms; force laws are in equations.py)."""
    kkt = sp.BlockMatrix([[m["M"], -m["A"].T], [m["A"], sp.zeros(3, 3)]]).as_explicit()
    kkt_rhs = m["rhs"].col_join(m["gamma"])
    with_u, without_u = (_Q, _QD, _U, _P), (_Q, _QD, _P)
    return [
        _function(
            "rhs_terms",
            with_u,
            [("M", m["M"]), ("rhs", m["rhs"]), ("A", m["A"]), ("gamma", m["gamma"])],
            "Index-1 system terms: M (7x7), rhs = Q + Qg - h (7), A (3x7), gamma (3).",
        ),
        _function(
            "kkt_system",
            with_u,
            [("K", kkt), ("b", kkt_rhs)],
            "KKT matrix [[M, -A^T], [A, 0]] (10x10) and right-hand side [rhs; gamma] for [qdd; lambda].",
        ),
        _function(
            "output_terms",
            with_u,
            [
                ("K", kkt),
                ("b", kkt_rhs),
                ("r_wc", m["wheel_centre"]),
                ("J_wc", m["J_wc"][[0, 2], :]),
                ("a_wc_bias", m["a_wc_bias"][[0, 2], :]),
                ("toe", m["toe"]),
                ("toe_grad", m["toe_grad"].T),
                ("tr_tension", m["tr_tension"]),
                ("tr_dir", m["tr_dir"]),
                ("spring_tension", m["spring_tension"]),
                ("c", m["c"]),
                ("v_cp", m["v_cp"]),
            ],
            "Outputs in one pass: the KKT system (for the accelerations), wheel centre, its X/Z "
            "Jacobian rows and bias acceleration, toe and its gradient, total tie-rod tension [N] and "
            "unit vector inner -> outer joint, spring + axial damper tension [N], constraint residual "
            "[m], velocity of the spindle-fixed contact point [m/s].",
        ),
        _function(
            "dynamics_terms",
            without_u,
            [("M", m["M"]), ("h", m["h"]), ("Qg", m["Qg"])],
            "Mass matrix (7x7), velocity-product inertia forces h (7) and gravity generalized force (7).",
        ),
        _function(
            "constraint_terms",
            without_u,
            [("c", m["c"]), ("A", m["A"]), ("gamma", m["gamma"])],
            "Constraint residual c (3) [m], Jacobian A (3x7), acceleration right-hand side gamma (3).",
        ),
        _function(
            "constraint_position",
            (_Q, _P),
            [("c", m["c"]), ("A", m["A"])],
            "Constraint residual c (3) [m] and Jacobian A (3x7) (for the projection).",
        ),
        _function(
            "points",
            without_u,
            [
                ("r_wc", m["wheel_centre"]),
                ("J_wc", m["J_wc"]),
                ("a_wc_bias", m["a_wc_bias"]),
                ("J_cp", m["J_cp"]),
                ("r_tr", m["tr_outer"]),
                ("J_tr", m["J_tr"]),
                ("r_sm", m["spring_mount"]),
                ("J_sm", m["J_sm"]),
                ("toe", m["toe"]),
                ("toe_grad", m["toe_grad"].T),
            ],
            "Wheel centre, contact point, tie-rod outer joint, spring mount: positions and Jacobians; toe.",
        ),
    ]


def generate(model: dict | None = None) -> str:
    """Source text of generated.py."""
    m = derive() if model is None else model
    return codegen.python_module(_DOC, functions(m), {"P_NAMES": P_NAMES, "U_NAMES": U_NAMES})


#: The functions of generated.py that the native suspension uses.
C_FUNCTIONS = ("rhs_terms", "kkt_system", "output_terms", "dynamics_terms", "constraint_position", "points")


def c_unit(model: dict | None = None) -> codegen_c.CUnit:
    """The C of the native suspension (native/suspension_equations.c/.h), each function with its
    subexpressions of ``P`` alone evaluated once per parameter set."""
    from .equations import SuspensionModel

    m = derive() if model is None else model
    declared = {p.name for p in SuspensionModel.PARAMETERS}
    copied = [n for n in P_NAMES if n in declared]  # FMU parameters of the same name (_setup's `base`)
    macro = "SUSPENSION_EQ_P_FROM_PARAMETERS"
    enums = {
        "Q": (Q_NAMES, "generalized coordinates (derive.Q_NAMES)"),
        "U": (U_NAMES, "inputs of the equations (derive.U_NAMES)"),
        "P": (P_NAMES, "runtime parameter vector (derive.P_NAMES)"),
    }
    functions_c = codegen_c.c_functions(functions(m), "suspension", dict.fromkeys(C_FUNCTIONS, "P"))
    inputs = [n for n in U_NAMES if n in {s.name for s in SuspensionModel.INPUTS}]
    constants = [
        codegen_c.x_macro(macro, copied, "the runtime parameters that are FMU parameters"),
        codegen_c.x_macro("SUSPENSION_EQ_U_FROM_INPUTS", inputs, "the equations' inputs that are FMU inputs"),
    ]
    outputs = {"Q": [s.name for s in SuspensionModel.OUTPUTS]}
    return codegen_c.unit_c("suspension", enums, functions_c, constants, fmu_outputs=outputs)


if __name__ == "__main__":  # writes generated.py and the native C
    m = derive()
    codegen.write_files({GENERATED_PATH: generate(m), **c_unit(m).files()})
