"""Symbolic derivation of the integration tire (thesis Ch. 6, App. A "Simulation Model").

Run ``python -m fmus.tire.derive`` to regenerate ``fmus/tire/generated.py`` and the native C
``fmus/tire/native/tire_equations.c/.h`` (both from the same :mod:`fmus.common.codegen` functions).
The generated module is plain Python (``math`` only): the FMU never imports sympy. Tests re-run
this derivation in memory and check that the files on disk match it.

Frame and angles (ISO 8855, seen from the left, +Y towards the viewer): X forward, Z up. The wheel
spins about +Y; a forward-rolling wheel has a positive spin rate ``Omega0 = speed / R``. A point of
the tread ring at ring angle ``theta`` (measured from the ring's reference mark) sits at the angle
``psi_T + theta`` from the downward vertical, i.e. at ``R (-sin(psi_T + theta), -cos(psi_T + theta))``
from the ring centre; it is in the contact patch when ``psi_T + theta = 0 (mod 2 pi)``. Likewise a
point on the hub at ``psi_H + theta``. ``psi = spin_angle + phi``: the mean spin angle
``spin_angle`` (a state, d/dt spin_angle = Omega0) plus the perturbation ``phi_H`` or ``phi_T``.

Kinematics (Model 2 with hub translation, eq. 6.1-6.3, in the vehicle frame moving at ``speed``):

* hub centre at ``(x_H, z_H)`` -- prescribed by the suspension;
* tread-ring centre at ``(x_H + u_x, z_H + u_z)``;
* no longitudinal slip: the ring's contact point keeps the road's velocity ``-speed``, so
  ``d/dt (x_H + u_x) - R d(phi_T)/dt = 0``, i.e. ``u_x = R phi_T - x_H``. With a fixed hub this
  is the thesis's ``u_x = R phi_T``. The thesis kept ``u_x = R phi_T`` also with a
  moving hub, which lets the ring slide on the road by ``x_H``; here the hub's fore-aft motion
  deflects the tangential sidewall instead -- the mechanism the thesis itself names for Fig. 6.9
  ("the ability of the hub to translate fore and aft and decrease the deflection in the sidewall").

Energies (``energies.py``; eq. 6.3-6.6 plus the sidewall elements of eq. 3.52-3.66):

* T: uniform tread ring (mass mT, inertia mT R^2, by integrating the ring's velocity squared as
  the thesis does), imbalance point mass m on the ring, uniform hub (mH, inertia mH RH^2),
  counterbalance point mass mw on the hub; the spin ``Omega0`` is taken quasi-steady (a run-up
  changes it slowly; the spin-acceleration torque is left out, see equations.py);
* V: elastic sidewall springs kx u_x^2/2, ktheta (phi_T - phi_H)^2/2 and the radial spring with a
  first-harmonic stiffness variation kz (1 + eps cos(psi_T + theta_k)) (u_zs + u_z)^2/2, and the
  contact patch kT (u_cs - (z_H + u_z - z_RO))^2/2, both carrying the static wheel load
  Fz_static (u_zs = Fz_static/kz, u_cs = Fz_static/kT); radial run-out
  z_RO = A cos(psi_T + alpha_RO) (eq. 6.4). Where the load works against a nonuniformity that
  depends on the ring angle (run-out slope, stiffness variation) it yields a rolling torque.
* D (Rayleigh): sidewall viscous dampers cvx, cvz, cvtheta and the contact damper
  cT (d/dt (z_H + u_z - z_RO))^2/2;
* Q: the Maxwell element forces F1x, F2x, F1z, F2z, M1theta, M2theta (generalized forces, as in
  the thesis's Model 5), and the harmonic force-variation sources at the contact patch: a vertical
  road force Sz cos(psi_T + phase_Sz) on the ring and a rolling moment R Sx cos(psi_T + phase_Sx)
  (a fore-aft shift of the load in the footprint; a tangential force at a no-slip contact point
  does no work).

Generalized coordinates q = (phi_H, phi_T, u_z); Lagrange's equations give M(q, t) q'' = f.
"""

from __future__ import annotations

import pathlib
from dataclasses import dataclass

import sympy as sp

from ..common import codegen, codegen_c
from ..common.feedthrough import DerivedOutputs
from .energies import ring_model
from .lateral import LATERAL_NAMES, LATERAL_PARAMETERS, lateral_constants, lateral_equations

#: Order of the state vector (must match equations.TireModel.STATES).
STATE_NAMES = (
    "spin_angle",
    "phi_H",
    "phi_T",
    "u_z",
    "phi_H_rate",
    "phi_T_rate",
    "u_z_rate",
    "F1x",
    "F2x",
    "F1z",
    "F2z",
    "M1theta",
    "M2theta",
    "slip_angle_lagged",
    "turn_slip_lagged",
)
#: Hub kinematics and the mean spin rate, then the wheel's toe, toe rate and the lateral velocity of
#: its contact point: the second argument of every generated function.
HUB_NAMES = ("x_H", "z_H", "vx_H", "vz_H", "ax_H", "az_H", "Omega0", "toe", "toe_rate", "vy_contact")
# fmt: off
#: Model constants, the third argument. g*/r* are Maxwell gains k_i and relaxation rates k_i/c_i.
PARAMETER_NAMES = (
    "mT", "R", "mH", "RH", "m", "theta_m", "mw", "theta_mw",  # ring, hub, imbalance, counterbalance
    "kx", "cvx", "g1x", "r1x", "g2x", "r2x",  # sidewall x: spring, damper, two Maxwell elements
    "kz", "cvz", "g1z", "r1z", "g2z", "r2z",  # sidewall z
    "ktheta", "cvtheta", "g1theta", "r1theta", "g2theta", "r2theta",  # sidewall theta
    "kT", "cT", "Fz_static",  # contact patch and static load
    "A_RO", "alpha_RO", "eps_kz", "theta_kz", "Sx", "phase_Sx", "Sz", "phase_Sz",  # nonuniformities
    "C_alpha", "inv_sigma_alpha", "lag_alpha", "slip_vy",  # lateral slip: stiffness, relaxation
    "t_p", "C_Mphi", "inv_sigma_phi",  # contact moment: pneumatic trail, turn slip and its relaxation
)
# fmt: on


@dataclass
class Derivation:
    """The symbolic model: energies, equations of motion and output expressions."""

    x: list[sp.Symbol]  # state symbols in STATE_NAMES order
    hub: list[sp.Symbol]
    par: list[sp.Symbol]
    kinetic: sp.Expr  # T in terms of state symbols
    potential: sp.Expr  # V
    dissipation: sp.Expr  # Rayleigh D
    mass_matrix: sp.Matrix  # M(q, t), 3x3
    forcing: sp.Matrix  # f with M q'' = f
    rhs: sp.Matrix  # dx/dt, 13x1
    hub_forces: dict[str, sp.Expr]  # output expressions (need phi_H_acc)
    phi_H_acc: sp.Symbol
    energy: sp.Expr


def derive() -> Derivation:
    """Lagrange's equations of the integration tire from T, V, D and Q (energies.py)."""
    S = {n: sp.Symbol(n, real=True) for n in STATE_NAMES + HUB_NAMES + PARAMETER_NAMES}
    g = S.__getitem__
    Omega0 = g("Omega0")
    ring = ring_model(g)
    t, q, x_H, z_H, spin = ring.t, ring.q, ring.x_H, ring.z_H, ring.spin
    T, V, D = ring.kinetic, ring.potential, ring.dissipation

    # Replace time functions by symbols: q, q', q'', hub kinematics, d(spin)/dt = Omega0.
    qd = [g("phi_H_rate"), g("phi_T_rate"), g("u_z_rate")]
    qdd = [sp.Symbol(n + "_acc", real=True) for n in ("phi_H", "phi_T", "u_z")]
    subs_order = []
    for fn, s1, s2, s0 in zip(q, qd, qdd, (g("phi_H"), g("phi_T"), g("u_z")), strict=True):
        subs_order += [(fn.diff(t, 2), s2), (fn.diff(t), s1), (fn, s0)]
    subs_order += [
        (x_H.diff(t, 2), g("ax_H")),
        (x_H.diff(t), g("vx_H")),
        (x_H, g("x_H")),
        (z_H.diff(t, 2), g("az_H")),
        (z_H.diff(t), g("vz_H")),
        (z_H, g("z_H")),
        (spin.diff(t, 2), 0),
        (spin.diff(t), Omega0),
        (spin, g("spin_angle")),
    ]

    def to_symbols(expr: sp.Expr) -> sp.Expr:
        for old, new in subs_order:
            expr = expr.subs(old, new)
        return expr

    L = T - V
    eqs = []
    for qi, Qi in zip(q, ring.forces, strict=True):
        dL_dqd = L.diff(qi.diff(t))
        eq = dL_dqd.diff(t) - L.diff(qi) + D.diff(qi.diff(t)) - Qi
        eqs.append(sp.expand(to_symbols(eq)))
    zero = {s: 0 for s in qdd}
    Mmat = sp.Matrix(3, 3, lambda i, j: sp.trigsimp(eqs[i].coeff(qdd[j])))
    forcing = sp.Matrix([sp.expand(-eqs[i].subs(zero)) for i in range(3)])
    # The equations are linear in q'': nothing is lost by splitting them into M q'' - f.
    for i in range(3):
        residual = eqs[i] - sum(Mmat[i, j] * qdd[j] for j in range(3)) + forcing[i]
        assert sp.trigsimp(sp.expand(residual)) == 0, residual
    acc = _solve_mass_matrix(Mmat, forcing)

    # Maxwell elements: dF_i/dt = -(k_i/c_i) F_i + k_i d(delta)/dt (eq. 3.54-3.55, 3.59-3.60).
    delta_rates = [to_symbols(d.diff(t)) for d in ring.deltas]
    maxwell_rhs = []
    for name, rate in zip(("x", "z", "theta"), delta_rates, strict=True):
        for i in (1, 2):
            force = g(f"F{i}{name}") if name != "theta" else g(f"M{i}theta")
            maxwell_rhs.append(-g(f"r{i}{name}") * force + g(f"g{i}{name}") * rate)
    # Order of STATE_NAMES: F1x, F2x, F1z, F2z, M1theta, M2theta.
    lateral_rhs, lateral_outputs = lateral_equations(g)
    rhs = sp.Matrix([Omega0, *qd, *acc, *maxwell_rhs, *lateral_rhs])

    # Force of the wheel on the spindle (energies.py) with the Maxwell forces; phi_H'' as phi_H_acc.
    x_s = [g(n) for n in STATE_NAMES]
    sidewall_x = to_symbols(ring.sidewall[0]) + ring.maxwell[0]
    sidewall_z = to_symbols(ring.sidewall[1]) + ring.maxwell[1]
    cb_force = ring.counterbalance.applyfunc(to_symbols)
    cb_force = cb_force.subs(qdd[0], sp.Symbol("phi_H_acc", real=True))
    road_load = to_symbols(ring.road_load)
    outputs = {
        "Fx_sidewall": sp.expand(sidewall_x),
        "Fz_sidewall": sp.expand(sidewall_z),
        "Fx_counterbalance": sp.expand(cb_force[0]),
        "Fz_counterbalance": sp.expand(cb_force[1]),
        "Fz_road": sp.expand(road_load),
        "u_x": to_symbols(ring.u_x),
        **lateral_outputs,
    }

    # Mechanical energy of the motion relative to steady rolling: kinetic energy of the
    # perturbation velocities (q' M q' / 2) plus the springs' stored energy relative to the static
    # state (with the hub and ring at rest); the Maxwell springs' part is added in equations.py.
    qd_vec = sp.Matrix(qd)
    V_sym = to_symbols(V)
    V_static = V_sym.subs({g("phi_H"): 0, g("phi_T"): 0, g("u_z"): 0, g("x_H"): 0, g("z_H"): 0})
    energy = sp.Rational(1, 2) * (qd_vec.T * Mmat * qd_vec)[0, 0] + V_sym - V_static

    return Derivation(
        x=x_s,
        hub=[g(n) for n in HUB_NAMES],
        par=[g(n) for n in PARAMETER_NAMES],
        kinetic=to_symbols(T),
        potential=V_sym,
        dissipation=to_symbols(D),
        mass_matrix=Mmat,
        forcing=forcing,
        rhs=rhs,
        hub_forces=outputs,
        phi_H_acc=sp.Symbol("phi_H_acc", real=True),
        energy=energy,
    )


def fmu_outputs(d: Derivation) -> DerivedOutputs:
    """Every FMU output (``TireModel.outputs``) in the state, the parameters and the FMU inputs,
    for the declared direct feed-through (:mod:`fmus.common.feedthrough`).

    Inputs set at a communication point are samples of now (``TireModel.resample``): the hub
    kinematics are the inputs themselves (``TireModel._hub`` at age 0), the hub's velocity and
    acceleration zero with ``hub_held_over_step``; the mean spin rate is ``speed / R``. The hub
    outputs add the counterbalance reaction, which needs the hub's angular acceleration (rhs)."""
    u = {s: sp.Symbol(s, real=True) for s in ("speed", *_HUB_INPUTS.values())}
    moving = 1 - sp.Symbol("hub_held_over_step", real=True)
    hub = {sp.Symbol(h, real=True): u[i] * (moving if h in _MOVING else 1) for h, i in _HUB_INPUTS.items()}
    hub[sp.Symbol("Omega0", real=True)] = u["speed"] / sp.Symbol("R", real=True)
    o = {n: e.xreplace({d.phi_H_acc: d.rhs[4]}).xreplace(hub) for n, e in d.hub_forces.items()}
    x = dict(zip(STATE_NAMES, d.x, strict=False))
    outputs = {
        **o,
        "Fx_hub": o["Fx_sidewall"] + o["Fx_counterbalance"],
        "Fz_hub": o["Fz_sidewall"] + o["Fz_counterbalance"],
        "wheel_angle": x["spin_angle"] + x["phi_H"],
        "spin_rate": hub[sp.Symbol("Omega0", real=True)] + x["phi_H_rate"],
    }
    return DerivedOutputs(outputs, u, frozenset(d.x))


#: FMU input of each hub symbol of HUB_NAMES but Omega0 (TireModel._hub).
_HUB_INPUTS = {
    "x_H": "x_hub",
    "z_H": "z_hub",
    "vx_H": "vx_hub",
    "vz_H": "vz_hub",
    "ax_H": "ax_hub",
    "az_H": "az_hub",
    "toe": "toe",
    "toe_rate": "toe_rate",
    "vy_contact": "vy_contact",
}
#: The hub symbols that hub_held_over_step sets to zero.
_MOVING = ("vx_H", "vz_H", "ax_H", "az_H")


def _solve_mass_matrix(M: sp.Matrix, f: sp.Matrix) -> list[sp.Expr]:
    """q'' = M^-1 f, exploiting the block structure M = diag(a, [[b, c], [c, d]])."""
    assert M[0, 1] == 0 and M[0, 2] == 0 and M[1, 0] == 0 and M[2, 0] == 0, M
    det = sp.Symbol("_det")
    acc_H = f[0] / M[0, 0]
    acc_T = (M[2, 2] * f[1] - M[1, 2] * f[2]) / det
    acc_z = (M[1, 1] * f[2] - M[2, 1] * f[1]) / det
    det_expr = M[1, 1] * M[2, 2] - M[1, 2] * M[2, 1]
    return [acc_H, acc_T.subs(det, det_expr), acc_z.subs(det, det_expr)]


# ----------------------------------------------------------------------------- code generation

GENERATED_PATH = pathlib.Path(__file__).with_name("generated.py")

_DOC = """Equations of motion of the integration tire, GENERATED by fmus/tire/derive.py -- do not edit.

Regenerate with ``python -m fmus.tire.derive``. Plain Python + math (no sympy at run time).
Arguments: ``x`` the state (list, STATE_NAMES order), ``hub`` the hub kinematics and mean spin rate
(HUB_NAMES), ``par`` the model constants (PARAMETER_NAMES; see derive.py for their meaning).
"""


def jacobian_entries(d: Derivation) -> tuple[list[int], list[int], list[sp.Expr]]:
    """Rows, columns and expressions of the nonzero entries of d(rhs)/dx."""
    return codegen.sparse_entries(d.rhs.jacobian(sp.Matrix(d.x)))


def functions(d: Derivation) -> list[codegen.Function]:
    """The generated functions: rhs, its Jacobian entries, the hub outputs and the energy."""
    x, hub, par = (
        codegen.Argument("x", STATE_NAMES),
        codegen.Argument("hub", HUB_NAMES),
        codegen.Argument("par", PARAMETER_NAMES),
    )
    _, _, entries = jacobian_entries(d)
    phi_H_acc = codegen.Argument("phi_H_acc", ("phi_H_acc",))
    return [
        codegen.Function(
            "lateral_constants",
            "The lateral model constants (LATERAL_NAMES) from LATERAL_PARAMETERS.",
            (codegen.Argument("q", LATERAL_PARAMETERS),),
            (codegen.Result("constants", lateral_constants()),),
        ),
        codegen.Function(
            "rhs",
            "dx/dt as a list (one entry per state, STATE_NAMES order).",
            (x, hub, par),
            (codegen.Result("dx", d.rhs),),
        ),
        codegen.Function(
            "jacobian_entries",
            "Nonzero entries of d(rhs)/dx at (JACOBIAN_ROWS, JACOBIAN_COLS).",
            (x, hub, par),
            (codegen.Result("entries", entries),),
        ),
        codegen.Function(
            "hub_outputs",
            "OUTPUT_NAMES values; phi_H_acc is the hub's angular acceleration from rhs.",
            (x, hub, par, phi_H_acc),
            (codegen.Result("outputs", list(d.hub_forces.values())),),
        ),
        codegen.Function(
            "mechanical_energy",
            "Kinetic energy of the perturbation motion plus spring energy relative to the static state.",
            (x, hub, par),
            (codegen.Result("energy", d.energy, "scalar"),),
        ),
    ]


def generate_source(d: Derivation | None = None) -> str:
    """The text of generated.py (deterministic for a given sympy version)."""
    d = derive() if d is None else d
    rows, cols, _ = jacobian_entries(d)
    constants = {
        "STATE_NAMES": STATE_NAMES,
        "HUB_NAMES": HUB_NAMES,
        "PARAMETER_NAMES": PARAMETER_NAMES,
        "JACOBIAN_ROWS": tuple(rows),
        "JACOBIAN_COLS": tuple(cols),
        "OUTPUT_NAMES": tuple(d.hub_forces),
        "LATERAL_NAMES": LATERAL_NAMES,
        "LATERAL_PARAMETERS": LATERAL_PARAMETERS,
    }
    return codegen.python_module(_DOC, functions(d), constants)


def c_unit(d: Derivation | None = None) -> codegen_c.CUnit:
    """The C of the native tire (native/tire_equations.c/.h): the functions of generated.py but the
    energy, each with its subexpressions of ``par`` alone evaluated once per parameter set."""
    from .equations import TireModel

    d = derive() if d is None else d
    rows, cols, _ = jacobian_entries(d)
    declarations, definitions = codegen_c.sparsity_arrays("tire", rows, cols)
    enums = {
        "X": (STATE_NAMES, "state vector of the equations (derive.STATE_NAMES)"),
        "HUB": (HUB_NAMES, "hub kinematics, mean spin rate (derive.HUB_NAMES)"),
        "PAR": (PARAMETER_NAMES, "model constants (derive.PARAMETER_NAMES)"),
        "OUT": (list(d.hub_forces), "outputs of tire_hub_outputs (generated.OUTPUT_NAMES)"),
        "LAT": (LATERAL_NAMES, "results of tire_lateral_constants (derive.LATERAL_NAMES)"),
        "LATP": (LATERAL_PARAMETERS, "parameters of tire_lateral_constants (derive.LATERAL_PARAMETERS)"),
    }
    hoisted = {"lateral_constants": None, **{n: "par" for n in ("rhs", "jacobian_entries", "hub_outputs")}}
    functions_c = codegen_c.c_functions(functions(d), "tire", hoisted)
    kinds = {p.name: p.kind for p in TireModel.PARAMETERS}
    copied = [n for n in PARAMETER_NAMES if n in kinds and n not in LATERAL_NAMES]
    macro = codegen_c.x_macro("TIRE_EQ_PAR_FROM_PARAMETERS", copied, "the constants that are FMU parameters")
    macros = codegen_c.parameter_x_macros("TIRE_EQ_LATP", LATERAL_PARAMETERS, kinds, "tire_lateral_constants")
    comment = "the results of tire_lateral_constants, model constants of the same name"
    macros.append(codegen_c.x_macro("TIRE_EQ_LAT_TO_PAR", LATERAL_NAMES, comment))
    outputs = {"OUT": [s.name for s in TireModel.OUTPUTS]}
    return codegen_c.unit_c("tire", enums, functions_c, [macro, *macros, *declarations], definitions, outputs)


if __name__ == "__main__":  # writes generated.py and the native C
    d = derive()
    codegen.write_files({GENERATED_PATH: generate_source(d), **c_unit(d).files()})
