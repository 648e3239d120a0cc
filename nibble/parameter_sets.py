"""The two parameter sets of the front corner as data: ``thesis`` and ``f150``.

Each set maps ``component.variable`` to a :class:`Setting` (value plus a one-line justification
with its source). The unit defaults (the FMUs' start values) ARE the ``f150`` set, so that a host
that applies no parameter set runs the default F-150 case; ``F150`` lists the values
where it departs from the thesis's tables, each with its reason, and every one equals the unit
default. ``THESIS`` lists every value that differs from the unit defaults (the thesis's tables and
App. C switches). Both state where the 28 g imbalance sits. Everything not listed is the unit
default in both.
``IMBALANCE_PARAMETER`` says which tire parameter ``--imbalance-g`` drives in each set (where the
set puts its imbalance); ``IDENTIFICATION`` records how the identified values of ``f150`` were
found, so that ``nibble calibrate --parameter-set f150`` can repeat it. PARAMETER_SETS.md explains
the choices; docs/DECISIONS.md gives their measured effects and the acceptance results.

This module holds data only (no FMI, no simulation): it can move with the studies.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

Value = float | int | bool


@dataclass(frozen=True)
class Setting:
    value: Value
    why: str  # justification and source, one line


THESIS: dict[str, Setting] = {
    # suspension: App. C as listed
    "suspension.appendix_c_kinetic_energy": Setting(
        True, "App. C's T: UCA, LCA and spindle only, no wheel assembly on the knuckle (Maple listing)"
    ),
    "suspension.appendix_c_lateral_force": Setting(
        True, "App. C applies Fy at the wheel centre plus a q-independent offset (LF_inst_XYZ)"
    ),
    "suspension.appendix_c_damper": Setting(
        True, "App. C's Dashpot_force = -C_susp d/dt(Spring_Inst_len) on the whole mount velocity"
    ),
    "suspension.Ktr": Setting(650000.0, "Table 4.2 tie-rod stiffness"),
    # tire: the Ch. 6 integration tire, steady lateral slip, no contact moment
    "tire.imbalance_mass": Setting(0.028, "28 g on the tread ring at R, as Ch. 6/7 simulate it (eq. 6.3)"),
    "tire.counterbalance_mass": Setting(0.0, "no rim weight: the imbalance is on the tread ring"),
    "tire.C_alpha": Setting(15000.0, "Table 3.1 lateral stiffness ks"),
    "tire.relaxation_length": Setting(0.0, "App. C: F_y = k_alpha * psi, no lag"),
    "tire.toe_only_slip_angle": Setting(True, "App. C: alpha_slip = psi (toe only)"),
    "tire.no_contact_moment": Setting(True, "the thesis has no aligning or turn-slip moment"),
    "tire.hub_inputs_at_step_end": Setting(
        True,
        "numerics: the tire replays the hub's motion over the step; stable at the thesis's 4 ms step"
        " with App. C's light spindle, and nearer the monolithic reference at 0.5 ms",
    ),
    # steering: Ch. 5 empirical column element, Table 5.1 ADAMS column
    "steering.friction_model": Setting(
        0, "Ch. 5 column element: Kmesh2 from eq. 5.6/5.7 (clamped to 5-30 lbf)"
    ),
    "steering.Cd": Setting(30.0, "Table 5.1, ADAMS: hydraulic viscous damping 30 N.s/m"),
    "steering.Cb2": Setting(0.64, "Table 5.1, ADAMS: column bearing damping 0.64 N.m.s/rad"),
    "steering.r_p": Setting(7.23e-3, "Table 5.1, ADAMS: pinion radius 7.23 mm"),
    "steering.Kmesh2": Setting(
        790.0, "model 1 only (unused by model 0): the sticking value chosen for Table 5.1"
    ),
    "steering.fsc": Setting(0.452, "Table 5.1 break-away friction torque of the column"),
    # the assist as the thesis's model has it: eq. 5.1's B (theta_sw - theta_p), static
    "steering.B": Setting(
        507.6,
        "Table 5.1's 3.67 N-m/rad read as printed, a pinion torque: 3.67 / r_p on the rack (3 % of the bar)",
    ),
    "steering.assist_time_constant": Setting(0.0, "eq. 5.1: the boost acts without a lag"),
    # eq. 5.6 reads the tie-rod force as the thesis's Simulink had it: a raw signal with its bias
    "steering.fn_force_measure": Setting(
        1, "Ch. 5: the steering's input is 'the tie rod force amplitude vs. time', read with its bias"
    ),
    "steering.fn_force_bias": Setting(
        -22.24,
        "Ch. 4: the tie-rod force's bias of 'a few lbs' (truncated dimensions); -5 lbf in Figs. 6.6, 7.6",
    ),
}

F150: dict[str, Setting] = {
    # tire: rim weight, realistic cornering stiffness; transient slip and Mz_contact are the unit defaults
    "tire.imbalance_mass": Setting(0.0, "the tests put no mass on the tread"),
    "tire.counterbalance_mass": Setting(
        0.028, "App. D: weights hammered onto the rim; a clip-on weight sits at the 18 in rim flange, RH"
    ),
    "tire.C_alpha": Setting(
        60000.0, "the low end of 60-90 kN/rad for a P275/65R18 at 6.5 kN (literature); not fitted"
    ),
    # suspension: wheel assembly on the knuckle (unit default); toe path stiffness
    "suspension.Ktr": Setting(
        1.53e6,
        "identified on the K&C aligning-moment compliance, 0.0031 deg/N.m (Fig. 5.10), with the assist on"
        " and both wheels loaded (Table 4.2: 650 kN/m gives 0.0059)",
    ),
    # steering: stick-slip column friction, K&C column of Table 5.1
    "steering.friction_model": Setting(
        1, "elasto-plastic stick-slip on both friction interfaces (dissipates)"
    ),
    "steering.Cd": Setting(2000.0, "Table 5.1, K&C test: hydraulic viscous damping 2000 N.s/m"),
    "steering.Cb2": Setting(0.89, "Table 5.1, K&C test: column bearing damping 0.89 N.m.s/rad"),
    "steering.r_p": Setting(0.007856, "Table 5.1, K&C test: rack travel 49.36 mm per pinion turn / 2 pi"),
    "steering.Kmesh2": Setting(
        742.7, "identified on eq. 5.6 (the shaker tests, Fig. 5.4) with the assist: RMS ln 0.044"
    ),
    "steering.fsc": Setting(0.2938, "identified on eq. 5.6 with the assist, with Kmesh2"),
    # the hydraulic assist: identified on the road (the steering alone under Fig. 7.5's tie-rod force
    # gives Fig. 7.1's SW acceleration)
    "steering.B": Setting(
        31660.0, "boost ratio N = 2.30 (B = N Ktbar / r_p) fitted on the road: RMS ln 0.11 on the 4 speeds"
    ),
    "steering.assist_time_constant": Setting(
        0.005, "held: the middle of the estimated 1-20 ms (0 ms gives N = 2.08, 10 ms N = 2.86)"
    ),
}

PARAMETER_SETS: dict[str, dict[str, Setting]] = {"thesis": THESIS, "f150": F150}

#: Which tire parameter ``--imbalance-g`` sets in each parameter set (where the set puts its imbalance).
IMBALANCE_PARAMETER: dict[str, str] = {"thesis": "tire.imbalance_mass", "f150": "tire.counterbalance_mass"}

#: How the f150 set's identified values were found (``nibble calibrate --parameter-set f150`` repeats
#: it: nibble.studies.identification). Each truck test fixes what it measures; the 28 g road runs'
#: response of the integrated corner is fitted to nothing and stays a prediction.
IDENTIFICATION: dict[str, object] = {
    "parameter_set": "f150",
    "tests": {
        "road": "the steering alone driven at the wheel order by Fig. 7.5's tie-rod force must give Fig."
        " 7.1's SW acceleration: one unknown, the boost ratio N (B = N Ktbar / r_p), on 4 speeds",
        "shaker": "eq. 5.6 over 5-30 lbf (Fig. 5.4), at the assist of each trial N: Kmesh2 and fsc",
        "kc": "Fig. 5.10's 0.0031 deg/N.m, assist on, both wheels: Ktr",
    },
    "held": {
        "steering.assist_time_constant": "5 ms, the middle of 1-20 ms on a log scale (the road data cannot"
        " tell the lag from N: 0 ms gives N 2.08, 10 ms N 2.86)",
        "tire.C_alpha": "60 kN/rad, the low end of the literature's 60-90 kN/rad; not fitted",
        "steering.Kb2": "2 N.m/rad, Table 5.1 (ADAMS column)",
    },
    "result": {
        "boost_ratio": 2.297,
        "steering.B": 31660.0,
        "steering.Kmesh2": 742.66,
        "steering.fsc": 0.2938,
        "suspension.Ktr": 1.5301e6,
        "road_rms_ln": 0.112,
        "eq56_rms_ln": 0.044,
        "leave_one_speed_out_worst_ln": 0.190,
        "kc_deg_per_nm": 0.00310,
    },
}


#: Investigated and not adopted, on the set as it was before the assist (docs/DECISIONS.md): the
#: right-hand corner on the rack (``steering.opposite_corner``, the left corner's mirror reduced to
#: its toe), with four parameters re-calibrated and the right corner tied to the left. It is in the
#: truck (App. D: tested fully assembled), but it lowered the tie-rod force further (RMS ln 1.34
#: against 1.19) and fitted the SW acceleration worse (0.101 against 0.062); inside the steering
#: unit it needs the vehicle speed, which the steering contract does not carry (here a fixed 70
#: mph); and the corner belongs in the SSP as a second corner rather than hidden in the steering
#: unit. Kept for studies: ``--set``.
RIGHT_CORNER_TRIAL: dict[str, object] = {
    "settings": {
        "steering.opposite_corner": True,
        "steering.opposite_Ktr": 2.2e6,
        "steering.opposite_C_alpha": 9.0e4,
        "steering.opposite_toe_damping": 11.85,
        "steering.opposite_speed": 31.2928,
        "suspension.Ktr": 2.2e6,
        "tire.C_alpha": 9.0e4,
        "steering.fsc": 0.452,
    },
    "result": {"rms_ln_sw": 0.101, "rms_ln_tie_rod": 1.34, "evaluations": 35, "all_on_a_bound": True},
}


def parameter_set(name: str) -> dict[str, Setting]:
    """The settings of a parameter set by name (case-insensitive: ``thesis``, ``f150``)."""
    key = name.lower()
    if key not in PARAMETER_SETS:
        raise KeyError(f"unknown parameter set {name!r}; choose one of {sorted(PARAMETER_SETS)}")
    return PARAMETER_SETS[key]


IMBALANCE_LOCATIONS = ("tire.counterbalance_mass", "tire.imbalance_mass")


def imbalance_parameter(set_name: str | None, set_values: Mapping[str, object] | None = None) -> str:
    """Which tire mass an imbalance of the case goes to under the parameter set ``set_name``.

    The sets here by name (``IMBALANCE_PARAMETER``). Another set (an OEM's own) by the mass it
    loads: the one of ``IMBALANCE_LOCATIONS`` it gives a positive value to, when only one; else
    the unit defaults' place, the rim (``tire.counterbalance_mass``, the F-150 case). Values may
    be numbers or objects with a ``value`` (the master's parameter values).
    """
    if set_name is not None and set_name.lower() in IMBALANCE_PARAMETER:
        return IMBALANCE_PARAMETER[set_name.lower()]
    given = set_values or {}
    loaded = [
        k for k in IMBALANCE_LOCATIONS if float(getattr(given.get(k), "value", given.get(k)) or 0.0) > 0
    ]
    return loaded[0] if len(loaded) == 1 else IMBALANCE_LOCATIONS[0]


def values(name: str, imbalance_g: float | None = None) -> dict[str, Value]:
    """``component.variable -> value`` of a set; ``imbalance_g`` overrides its imbalance where it puts it."""
    out: dict[str, Value] = {k: s.value for k, s in parameter_set(name).items()}
    if imbalance_g is not None:
        out[IMBALANCE_PARAMETER[name.lower()]] = imbalance_g * 1e-3
    return out


def differences(
    a: Mapping[str, Value], b: Mapping[str, Value]
) -> dict[str, tuple[Value | None, Value | None]]:
    """Entries that differ between two value mappings (for reports)."""
    return {k: (a.get(k), b.get(k)) for k in sorted(set(a) | set(b)) if a.get(k) != b.get(k)}
