"""The steering unit's equations, written once in sympy: the source of its generated code.

``SteeringModel`` (equations.py, where the physics and its sources are described) evaluates the
Python generated from here (``generated.py``), the native FMU the C (``native/steering_*.c/.h``),
both printed by :mod:`fmus.common.codegen`. ``python -m fmus.steering.derive`` regenerates them.

* constants: the parameters reduced to what the equations use (rack mass with the pinion
  inertia, break-away deflections, the wheel with the driver's hands, the assist's knee, ...);
  the switches as 0/1 constants and ``variant``, the friction variant they select;
* right-hand side: rack, housing and steering wheel (eqs. 5.8-5.12), the two compliant-friction
  deflections (elasto-plastic sliders as Piecewise), the hydraulic assist's lag, the amplitude
  filters and the right-hand corner (zero rates when it is off); the column of
  ``friction_model`` 0 has the eq. 5.6/5.7 stiffness at the clamped amplitude, stuck or with
  ``empirical_column_slip`` a slider of break-away torque ``fsc``;
* Jacobian (the Newton matrix): the symbolic derivative but where the exact one would harm the
  simplified Newton iteration: the column stiffness's derivative with respect to the variance is
  floored (``/ max(amplitude, 1)``: singular at zero amplitude) and zero outside the clamp, and
  the empirical slider's break-away deflection ``fsc / k`` is held; its entries of the constants
  alone are generated apart, to be set once per parameter set;
* the functions called in each Newton iteration (rhs, the Jacobian's other entries, outputs) are
  generated for each friction variant (VARIANTS), its switches substituted, as ``hot`` functions
  with their subexpressions of the constants alone in a companion ``<name>_constants``.
"""

from __future__ import annotations

import pathlib

import sympy as sp

from ..common import codegen, codegen_c
from .force_elements import elasto_plastic_rate, hydraulic_assist, is_on, opposite_corner_terms

#: FMU parameters the constants depend on (all of SteeringModel.PARAMETERS but max_substep and the
#: initial amplitude, which only the integration and the initial state use).
# fmt: off
PARAMETER_NAMES = (
    "friction_model", "Mr", "Mh", "Kh", "Ch", "Isw", "Ip", "r_p", "Kb2", "Cb2", "Cd", "Kmesh", "Kmesh2",
    "Ktbar", "Ctbar", "Csc", "B", "assist_linear_windup", "assist_force_max", "assist_time_constant",
    "fr", "fsc", "friction_breakaway_ratio",
    "fn_zero_force", "fn_softening", "fn_force_min", "fn_force_max", "empirical_column_slip",
    "amplitude_time_constant", "fn_force_measure", "fn_force_bias",
    "hand_inertia", "hand_damping", "hand_stiffness",  # driver.py
    "opposite_corner", "opposite_inertia", "opposite_arm", "opposite_tie_rod_direction",  # opposite_corner.py
    "opposite_Ktr", "opposite_toe_damping", "opposite_toe_ratio", "opposite_contact_lever",
    "opposite_C_alpha", "opposite_relaxation_length", "opposite_pneumatic_trail", "opposite_C_Mphi",
    "opposite_turn_slip_relaxation_length", "opposite_speed",
)
#: Constants of the equations (the third argument of every generated function).
CONSTANT_NAMES = (
    "r_p", "inv_rp", "Ktbar", "Ctbar", "Kmesh", "Csc", "Cd", "Kh", "Ch",
    "B", "assist_windup", "assist_knee_force", "assist_span", "assist_lag", "inv_tau_assist",
    "Kb2_hands", "Cb2_hands", "Isw_hands",  # the steering wheel with the driver's hands
    "m_rack", "Mh", "tau", "z_ba_rh", "z_ss_rh", "z_ba_rp", "z_ss_rp", "Kmesh2",
    "empirical", "empirical_slip", "variant", "fsc", "friction_breakaway_ratio",
    "fn_zero_force", "fn_softening", "fn_force_min", "fn_force_max", "omega_coefficient",
    "peak_measure", "fn_force_bias",
    "opposite", "opposite_Ktr", "opposite_arm", "opposite_tie_rod_direction", "opposite_inertia",
    "opposite_toe_damping", "opposite_toe_ratio", "opposite_contact_lever", "opposite_C_alpha",
    "opposite_inv_sigma", "opposite_pneumatic_trail", "opposite_C_Mphi", "opposite_inv_sigma_phi",
    "opposite_speed",
)
#: State vector (SteeringModel.STATES).
STATE_NAMES = (
    "y_rack", "y_housing", "sw_angle", "vy_rack", "vy_housing", "sw_rate", "z_rack_housing", "z_column",
    "F_rack_mean", "F_rack_variance",
    "psi_opposite", "psi_rate_opposite", "slip_angle_opposite", "turn_slip_opposite",
    "assist_force_lagged",
)
INPUT_NAMES = ("F_rack",)
#: Outputs computed by the equations (the others are states, see equations.SteeringModel.outputs).
OUTPUT_NAMES = (
    "ay_rack", "sw_acc", "pinion_angle", "torsion_bar_windup", "f_rack_housing", "f_column",
    "F_rack_amplitude", "Kmesh2_active", "F_rack_opposite", "toe_opposite", "assist_force", "pinion_force",
)
# fmt: on
#: The switches among PARAMETER_NAMES (FMU Integer and Boolean parameters, passed as 0/1).
INTEGER_PARAMETERS = ("friction_model", "fn_force_measure")
BOOLEAN_PARAMETERS = ("empirical_column_slip", "opposite_corner")
#: The column's friction variants, in the order of the constant ``variant`` that selects one
#: (= empirical + empirical_slip), with the values of the two switch constants in it. The
#: functions called in each Newton iteration are generated for each (``rhs_<variant>``, ...), so
#: that they evaluate only the variant's equations.
VARIANTS = {
    "stick_slip": {"empirical": 0, "empirical_slip": 0},  # friction_model 1
    "empirical": {"empirical": 1, "empirical_slip": 0},  # friction_model 0, column stuck
    "empirical_slip": {"empirical": 1, "empirical_slip": 1},  # friction_model 0 with the slip threshold
}
#: The generated functions evaluated per call, one for each variant.
PER_CALL = ("rhs", "jacobian_entries", "outputs")


def _symbols(names: tuple[str, ...]) -> list[sp.Symbol]:
    return [sp.Symbol(n, real=True) for n in names]


def _constants(p: dict[str, sp.Symbol]) -> dict[str, sp.Expr]:
    """CONSTANT_NAMES from the parameters."""
    constants = {
        "inv_rp": 1 / p["r_p"],
        "m_rack": p["Mr"] + p["Ip"] / p["r_p"] ** 2,  # the pinion inertia through the ideal mesh
        "tau": p["amplitude_time_constant"],
        "Kb2_hands": p["Kb2"] + p["hand_stiffness"],
        "Cb2_hands": p["Cb2"] + p["hand_damping"],
        "Isw_hands": p["Isw"] + p["hand_inertia"],
        "z_ss_rh": p["fr"] / p["Kmesh"],  # break-away deflection of the rack-housing slider
        "z_ba_rh": p["friction_breakaway_ratio"] * (p["fr"] / p["Kmesh"]),  # its elastic limit
        "z_ss_rp": p["fsc"] / p["Kmesh2"],
        "z_ba_rp": p["friction_breakaway_ratio"] * (p["fsc"] / p["Kmesh2"]),
        "empirical": sp.Piecewise((1, sp.Eq(p["friction_model"], 0)), (0, True)),
        "empirical_slip": sp.Piecewise(
            (1, sp.Eq(p["friction_model"], 0) & is_on(p["empirical_column_slip"])), (0, True)
        ),
        "omega_coefficient": (2 * sp.pi) ** 2 * p["Isw"],  # Kmesh2 = (2 pi f_n)^2 Isw (eq. 5.7)
        "peak_measure": sp.Piecewise((1, sp.Eq(p["fn_force_measure"], 1)), (0, True)),
        "assist_windup": p["assist_linear_windup"],
        "assist_knee_force": p["B"] * p["assist_linear_windup"],  # the force at the end of the linear range
        "assist_span": p["assist_force_max"] - p["B"] * p["assist_linear_windup"],  # what is left above it
        "assist_lag": sp.Piecewise((1, p["assist_time_constant"] > 0), (0, True)),
        "inv_tau_assist": sp.Piecewise(
            (1 / p["assist_time_constant"], p["assist_time_constant"] > 0), (0, True)
        ),
        "variant": sp.Piecewise(
            (2, sp.Eq(p["friction_model"], 0) & is_on(p["empirical_column_slip"])),
            (1, sp.Eq(p["friction_model"], 0)),
            (0, True),
        ),
        "opposite": sp.Piecewise((1, is_on(p["opposite_corner"])), (0, True)),
        "opposite_inv_sigma": 1 / p["opposite_relaxation_length"],
        "opposite_inv_sigma_phi": 1 / p["opposite_turn_slip_relaxation_length"],
    }
    for name in CONSTANT_NAMES:  # the others are parameters as they are
        if name not in constants:
            constants[name] = p[name]
    return constants


def derive() -> dict[str, object]:
    """The steering equations: constants, rhs, Jacobian, outputs (sympy)."""
    p = dict(zip(PARAMETER_NAMES, _symbols(PARAMETER_NAMES), strict=True))
    c = dict(zip(CONSTANT_NAMES, _symbols(CONSTANT_NAMES), strict=True))
    x = _symbols(STATE_NAMES)
    (force,) = _symbols(INPUT_NAMES)
    y_r, y_h, th, v_r, v_h, w, z_rh, z_rp, f_mean, f_var = x[:10]
    constants = _constants(p)

    empirical = is_on(c["empirical"])
    windup = th - y_r * c["inv_rp"]
    torque_tb = c["Ktbar"] * windup + c["Ctbar"] * (w - v_r * c["inv_rp"])
    v_rel = v_r - v_h
    dz_rh = elasto_plastic_rate(v_rel, z_rh, c["z_ba_rh"], c["z_ss_rh"])
    f_rh = c["Kmesh"] * z_rh
    amplitude = sp.Piecewise((sp.sqrt(2 * f_var), f_var > 0), (0, True))
    # the force eq. 5.6 reads: the first-order amplitude, or the peak of the biased force
    peak = is_on(c["peak_measure"])
    biased = f_mean + c["fn_force_bias"]
    measured = sp.Piecewise((amplitude + sp.Abs(biased), peak), (amplitude, True))
    inside = (measured >= c["fn_force_min"]) & (measured <= c["fn_force_max"])
    clamped = sp.Min(sp.Max(measured, c["fn_force_min"]), c["fn_force_max"])  # eq. 5.6 in its fitted range
    fn = c["fn_zero_force"] * sp.exp(-c["fn_softening"] * clamped)
    k_empirical = c["omega_coefficient"] * fn**2  # eq. 5.7
    # The column stiffness as symbols first: its derivative is taken (floored) by hand below, and
    # the empirical slider's break-away deflection fsc / k is held in the Newton matrix.
    k_col, k_slip = sp.Symbol("k_col", real=True), sp.Symbol("k_slip", real=True)
    k_col_value = sp.Piecewise((k_empirical, empirical), (c["Kmesh2"], True))
    z_ss_slip = c["fsc"] / k_slip
    slider = elasto_plastic_rate(w, z_rp, c["friction_breakaway_ratio"] * z_ss_slip, z_ss_slip)
    dz_rp = sp.Piecewise(
        (slider, is_on(c["empirical_slip"])),
        (w, empirical),
        (elasto_plastic_rate(w, z_rp, c["z_ba_rp"], c["z_ss_rp"]), True),
    )
    f_rp = k_col * z_rp + c["Csc"] * dz_rp
    assist, assist_rate = hydraulic_assist(c, windup, x[14])
    f_opposite, opposite_rates, toe_opposite = opposite_corner_terms(c, y_r, x[10:14])
    a_r = (force + f_opposite - f_rh - c["Cd"] * v_rel + assist + torque_tb * c["inv_rp"]) / c["m_rack"]
    a_h = (f_rh + c["Cd"] * v_rel - assist - c["Kh"] * y_h - c["Ch"] * v_h) / c["Mh"]
    a_w = (-torque_tb - c["Kb2_hands"] * th - c["Cb2_hands"] * w - f_rp) / c["Isw_hands"]
    deviation = force - f_mean
    rhs_k = sp.Matrix(
        [
            *(v_r, v_h, w, a_r, a_h, a_w, dz_rh, dz_rp),
            deviation / c["tau"],
            (deviation**2 - f_var) / c["tau"],
            *opposite_rates,
            assist_rate,
        ]
    )
    # d(k_col)/d(variance) = -2 softening k / A inside the clamp, floored at A = 1 (singular at A = 0)
    dk_dvar = sp.Piecewise(
        (-2 * c["fn_softening"] * k_empirical / sp.Max(amplitude, 1), empirical & inside), (0, True)
    )
    # ... and with respect to the mean, through the bias's peak (the sign of the biased force)
    dk_dmean = sp.Piecewise(
        (-2 * c["fn_softening"] * k_empirical * sp.sign(biased), empirical & inside & peak), (0, True)
    )
    chain = sp.Matrix([[dk_dvar if s == f_var else dk_dmean if s == f_mean else 0 for s in x]])
    jacobian = rhs_k.jacobian(sp.Matrix(x)) + rhs_k.diff(k_col) * chain
    stiffness = {k_col: k_col_value, k_slip: k_col_value}
    rhs = rhs_k.subs(stiffness)
    jacobian = jacobian.subs(stiffness)
    pinion = y_r / c["r_p"]
    outputs = {
        "ay_rack": rhs[3],
        "sw_acc": rhs[5],
        "pinion_angle": pinion,
        "torsion_bar_windup": th - pinion,
        "f_rack_housing": f_rh,
        "f_column": f_rp.subs(stiffness),
        "F_rack_amplitude": amplitude,
        "Kmesh2_active": k_col_value,
        "F_rack_opposite": f_opposite,
        "toe_opposite": toe_opposite,
        "assist_force": assist,
        "pinion_force": torque_tb * c["inv_rp"],
    }
    return {
        "parameters": [p[n] for n in PARAMETER_NAMES],
        "constant_symbols": [c[n] for n in CONSTANT_NAMES],
        "constants": sp.Matrix([constants[n] for n in CONSTANT_NAMES]),
        "x": x,
        "u": [force],
        "rhs": rhs,
        "jacobian": jacobian,
        "outputs": outputs,
    }


# ----------------------------------------------------------------------------- code generation

GENERATED_PATH = pathlib.Path(__file__).with_name("generated.py")

_DOC = """Steering equations, GENERATED by fmus/steering/derive.py -- do not edit.

Regenerate with ``python -m fmus.steering.derive``. Plain Python + math. ``p`` are the parameters
(PARAMETER_NAMES), ``c`` the constants of the equations (CONSTANT_NAMES, from ``constants(p)``),
``x`` the state (STATE_NAMES), ``u`` the input (INPUT_NAMES).
"""


def jacobian_parts(d: dict[str, object]) -> dict[str, tuple[list[int], list[int], list[sp.Expr]]]:
    """The Newton Jacobian's nonzero entries, split into those of the constants alone (``constant``:
    set once per parameter set) and the others (``varying``: per call), each rows, cols, values."""
    rows, cols, entries = codegen.sparse_entries(d["jacobian"])
    constant, varying = codegen.split_constant_entries(rows, cols, entries, CONSTANT_NAMES)
    return {"constant": constant, "varying": varying}


def functions(d: dict[str, object]) -> list[codegen.Function]:
    """The generated functions: the constants and the Newton Jacobian's constant entries (once per
    parameter set), and for each of VARIANTS the rhs, the Jacobian's other entries and the outputs,
    which take the subexpressions of ``c`` alone from their ``<name>_constants`` and write a
    temporary used once into its use."""
    args = (
        codegen.Argument("x", STATE_NAMES),
        codegen.Argument("u", INPUT_NAMES),
        codegen.Argument("c", CONSTANT_NAMES),
    )
    parts = jacobian_parts(d)
    outputs = [d["outputs"][n] for n in OUTPUT_NAMES]
    fast = {"constant": "c", "hot": True}
    per_call = [
        codegen.Function(
            "rhs", "dx/dt (STATE_NAMES order).", args, (codegen.Result("dxdt", d["rhs"]),), **fast
        ),
        codegen.Function(
            "jacobian_entries",
            "The Newton Jacobian's entries but the constant ones, at (JACOBIAN_ROWS, JACOBIAN_COLS).",
            args,
            (codegen.Result("entries", parts["varying"][2]),),
            **fast,
        ),
        codegen.Function("outputs", "OUTPUT_NAMES values.", args, (codegen.Result("out", outputs),), **fast),
    ]
    symbols = dict(zip(CONSTANT_NAMES, d["constant_symbols"], strict=True))
    return [
        codegen.Function(
            "constants",
            "The constants of the equations (CONSTANT_NAMES).",
            (codegen.Argument("p", PARAMETER_NAMES),),
            (codegen.Result("c", d["constants"]),),
        ),
        codegen.Function(
            "jacobian_constant_entries",
            "The Newton Jacobian's entries of the constants alone, at (JACOBIAN_CONSTANT_ROWS, _COLS).",
            (args[2],),
            (codegen.Result("entries", parts["constant"][2]),),
        ),
        *(
            codegen.specialize(f, variant, {symbols[k]: v for k, v in values.items()})
            for variant, values in VARIANTS.items()
            for f in per_call
        ),
    ]


def generate_source(d: dict[str, object] | None = None) -> str:
    """The text of generated.py."""
    d = derive() if d is None else d
    parts = jacobian_parts(d)
    constants = {
        "PARAMETER_NAMES": PARAMETER_NAMES,
        "CONSTANT_NAMES": CONSTANT_NAMES,
        "STATE_NAMES": STATE_NAMES,
        "INPUT_NAMES": INPUT_NAMES,
        "OUTPUT_NAMES": OUTPUT_NAMES,
        "VARIANTS": tuple(VARIANTS),
        "JACOBIAN_CONSTANT_ROWS": tuple(parts["constant"][0]),
        "JACOBIAN_CONSTANT_COLS": tuple(parts["constant"][1]),
        "JACOBIAN_ROWS": tuple(parts["varying"][0]),
        "JACOBIAN_COLS": tuple(parts["varying"][1]),
    }
    return codegen.python_module(_DOC, functions(d), constants)


def c_unit(d: dict[str, object] | None = None) -> codegen_c.CUnit:
    """The C of the native steering (native/steering_equations.c/.h): the constants once per
    parameter set, the other functions with their subexpressions of ``c`` alone hoisted too."""
    from .equations import SteeringModel

    d = derive() if d is None else d
    parts = jacobian_parts(d)
    declarations, definitions = codegen_c.sparsity_arrays("steering", *parts["varying"][:2])
    constant = codegen_c.sparsity_arrays("steering", *parts["constant"][:2], name="jacobian_constant")
    declarations, definitions = [*declarations, *constant[0]], [*definitions, *constant[1]]
    kinds = {p.name: p.kind for p in SteeringModel.PARAMETERS}
    if not set(PARAMETER_NAMES) <= set(kinds):
        raise ValueError("every parameter of the steering's constants must be an FMU parameter")
    macros = codegen_c.parameter_x_macros("STEERING_EQ_P", PARAMETER_NAMES, kinds, "steering_constants")
    enums = {
        "P": (PARAMETER_NAMES, "parameters of steering_constants"),
        "C": (CONSTANT_NAMES, "constants of the equations"),
        "X": (STATE_NAMES, "state vector (derive.STATE_NAMES)"),
        "U": (INPUT_NAMES, "inputs"),
        "OUT": (OUTPUT_NAMES, "outputs of steering_outputs"),
    }
    names = ("constants", "jacobian_constant_entries", *(f"{f}_{v}" for v in VARIANTS for f in PER_CALL))
    functions_c = codegen_c.c_functions(functions(d), "steering", dict.fromkeys(names))
    count = max(f.constant_count for f in functions_c if f.has_constants)
    # the glue keeps one buffer of this size for each per-call function, whichever variant is in use
    declarations.append(f"#define STEERING_EQ_VARIANT_CONSTANT_COUNT {max(count, 1)}")
    outputs = [s.name for s in SteeringModel.OUTPUTS]
    return codegen_c.unit_c(
        "steering", enums, functions_c, [*macros, *declarations], definitions, {"X": outputs, "OUT": outputs}
    )


if __name__ == "__main__":  # writes generated.py and the native C
    d = derive()
    codegen.write_files({GENERATED_PATH: generate_source(d), **c_unit(d).files()})
