"""Shared by the native FMU tests: the unit acceptance inputs and the equality criterion."""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.constants import lbf

from fmus.packaging.native_fmu import native_units
from fmus.tire.equations import TireModel
from master.safety import read_model_description
from nibble.studies.tire import SPEED_20MPH, SPEED_70MPH, hub_oscillation

#: The units with a native build (fmus/<unit>/native/).
NATIVE_MODELS = tuple(u.model_identifier for u in native_units())

#: The native build equals the reference "within 1e-9 relative" (docs/NATIVE_FMUS.md).
RELATIVE = 1e-9
#: Below these magnitudes a signal is rounding noise (a suspension at rest has |x_hub| ~ 1e-17 m):
#: a difference is judged relative to max(|signal|, floor of its unit).
UNIT_FLOOR = {
    "N": 1.0,
    "N.m": 1e-2,
    "N2": 1.0,
    "N.m/rad": 1.0,
    "m": 1e-6,
    "m/s": 1e-4,
    "m/s2": 1e-2,
    "rad": 1e-6,
    "rad/s": 1e-4,
    "rad/s2": 1e-2,
    "s": 1e-6,
}
DEFAULT_FLOOR = 1e-6
#: Outputs that are round-off by construction, with their bound: the suspension's constraint
#: residual after the projection (~1e-16 m). Two builds agree on them when both stay below the
#: bound; their difference, noise on noise, is not compared relative to anything.
ROUND_OFF = {"constraint_residual": 1e-13}

InputFunction = Callable[[float], Mapping[str, float]]


@dataclass(frozen=True)
class Case:
    """One acceptance run of a unit: parameters, inputs over time, duration and step."""

    model: str
    name: str
    inputs: InputFunction
    duration: float
    step: float = 1e-3
    parameters: Mapping[str, float | int | bool] = field(default_factory=dict)

    @property
    def id(self) -> str:
        return f"{self.model}-{self.name}"


_P = TireModel().p
_FZ = 6500.0


def _speed(value: float, hub: InputFunction | None = None) -> InputFunction:
    if hub is None:
        return lambda t: {"speed": value}
    return lambda t: {"speed": value, **hub(t)}


def _suspension_sines(t: float) -> dict[str, float]:
    return {
        "Fx_hub": 200.0 * math.sin(2 * math.pi * 14.0 * t),
        "Fz_hub": _FZ + 200.0 * math.sin(2 * math.pi * 9 * t),
    }


def _steering_sine(force: float, frequency: float) -> InputFunction:
    return lambda t: {"F_rack": force * math.sin(2 * math.pi * frequency * t)}


def _steering_case(
    name: str,
    force_lbf: float,
    frequency: float,
    duration: float,
    friction_model: int,
    step: float = 1e-3,
    amplitude_start: bool = True,
    parameters: Mapping[str, float | int | bool] | None = None,
) -> Case:
    """A sine of ``force_lbf`` at ``frequency`` Hz on F_rack; with ``amplitude_start`` the
    amplitude estimate starts at that force (as the steering tests and study run it)."""
    parameters = {"friction_model": friction_model, **(parameters or {})}
    if amplitude_start:
        parameters["F_rack_amplitude_start"] = force_lbf * lbf
    return Case("Steering", name, _steering_sine(force_lbf * lbf, frequency), duration, step, parameters)


def _toe_oscillation(amplitude: float, omega: float, speed: float | None = None) -> InputFunction:
    """Toe A sin(w t) with its rate, and a lateral contact velocity (the suspension's vy_contact)."""

    def inputs(t: float) -> dict[str, float]:
        values = {
            "toe": amplitude * math.sin(omega * t),
            "toe_rate": amplitude * omega * math.cos(omega * t),
            "vy_contact": 0.03 * amplitude * omega * math.cos(omega * t + 0.4),
        }
        return values if speed is None else {"speed": speed, **values}

    return inputs


def _suspension_lateral(t: float) -> dict[str, float]:
    """Hub forces, a lateral force and the tire's moment about the contact normal."""
    return {
        **_suspension_sines(t),
        "Fy_contact": 300.0 * math.sin(2 * math.pi * 13.0 * t),
        "Mz_contact": -12.0 * math.sin(2 * math.pi * 13.0 * t + 0.3),
    }


_APPENDIX_C = ("appendix_c_kinetic_energy", "appendix_c_lateral_force", "appendix_c_damper")
_HANDS = {"hand_inertia": 0.03, "hand_damping": 1.2, "hand_stiffness": 4.0}
_W70 = SPEED_70MPH / _P.R
#: The inputs of tests/<unit>/ (the units' acceptance tests) and nibble/studies/<unit>.py.
CASES: tuple[Case, ...] = (
    # Tire (tests/tire/test_tire_fmu_acceptance.py)
    Case("Tire", "imbalance_70mph", _speed(SPEED_70MPH), 3.0, parameters={"imbalance_mass": 0.03}),
    Case("Tire", "imbalance_70mph_half_step", _speed(SPEED_70MPH), 1.0, 5e-4, {"imbalance_mass": 0.03}),
    Case(
        "Tire",
        "balanced_20mph",
        _speed(SPEED_20MPH),
        3.0,
        parameters={
            "imbalance_mass": 0.03,
            "counterbalance_mass": 0.03 * _P.R / _P.RH,
            "counterbalance_angle": math.pi,
        },
    ),
    Case(
        "Tire",
        "runout_20mph",
        _speed(SPEED_20MPH),
        3.0,
        parameters={"runout_amplitude": 5e-4, "runout_phase": 1.0},
    ),
    Case(
        "Tire",
        "hub_motion_70mph",
        _speed(SPEED_70MPH, hub_oscillation(1e-4, _W70, 0.7)),
        3.0,
        parameters={"imbalance_mass": 0.03},
    ),
    Case(
        "Tire",
        "force_variation_and_stiffness",
        _speed(SPEED_70MPH),
        1.0,
        parameters={"R1H": 40.0, "T1H": 30.0, "R1H_phase": 0.3, "radial_stiffness_variation": 0.05},
    ),
    Case("Tire", "uniform_with_toe", lambda t: {"toe": 0.002}, 0.2),
    # Tire, transient slip and contact moment (tests/tire/test_tire_contact_moment.py)
    Case(
        "Tire", "toe_oscillation_70mph", _speed(SPEED_70MPH, _toe_oscillation(1e-3, 2 * math.pi * 13.0)), 1.0
    ),
    Case(
        "Tire",
        "steady_slip_no_moment",
        _speed(SPEED_70MPH, _toe_oscillation(1e-3, 2 * math.pi * 4.0)),
        0.5,
        parameters={"relaxation_length": 0.0, "toe_only_slip_angle": True, "no_contact_moment": True},
    ),
    Case("Tire", "standing_yaw_spring", _toe_oscillation(1e-3, 2 * math.pi * 5.0, speed=0.0), 0.3),
    # the two other readings of the held hub inputs, on a moving hub at the thesis's 4 ms step
    *(
        Case(
            "Tire",
            reading,
            _speed(SPEED_70MPH, hub_oscillation(1e-4, _W70, 0.7)),
            1.0,
            4e-3,
            {reading: True, "imbalance_mass": 0.028, "counterbalance_mass": 0.0},
        )
        for reading in ("hub_held_over_step", "hub_inputs_at_step_end")
    ),
    # Suspension (tests/suspension/test_suspension_fmu.py)
    Case("Suspension", "static", lambda t: {"Fz_hub": _FZ}, 2.0),
    Case("Suspension", "sines", _suspension_sines, 1.0),
    Case(
        "Suspension",
        "lock_toe",
        lambda t: {"Fx_hub": 100.0 * math.sin(2 * math.pi * 14.0 * t), "Fz_hub": _FZ},
        1.5,
        parameters={"lock_toe": True},
    ),
    Case(
        "Suspension",
        "rack_held_knuckle",
        lambda t: {"Fz_hub": _FZ, "y_rack": 1e-4},
        0.5,
        parameters={"lock_toe": True},
    ),
    Case(
        "Suspension",
        "rack_and_lateral_force",
        lambda t: {
            "Fz_hub": _FZ,
            "y_rack": 1e-3 * math.sin(2 * math.pi * 5 * t),
            "vy_rack": 1e-3 * 2 * math.pi * 5 * math.cos(2 * math.pi * 5 * t),
            "Fy_contact": 300.0 * math.sin(20 * t),
        },
        1.0,
    ),
    Case(
        "Suspension",
        "printed_free_lengths",
        _suspension_sines,
        0.5,
        parameters={"free_lengths_as_given": True},
    ),
    Case("Suspension", "short_substeps", _suspension_sines, 0.3, parameters={"max_substep": 2.5e-4}),
    # Suspension, App. C switches and the contact moment (tests/suspension/test_suspension_appendix_c.py)
    Case("Suspension", "appendix_c", _suspension_lateral, 1.0, parameters=dict.fromkeys(_APPENDIX_C, True)),
    *(Case("Suspension", name, _suspension_lateral, 0.5, parameters={name: True}) for name in _APPENDIX_C),
    Case("Suspension", "contact_moment", _suspension_lateral, 1.0),
    # Steering (tests/steering/test_steering_fmu.py: 15 lbf at 13.8 Hz, both friction models)
    Case("Steering", "rest", lambda t: {"F_rack": 0.0}, 0.3),
    _steering_case("model0_15lbf", 15.0, 13.8, 2.0, friction_model=0),
    _steering_case("model0_15lbf_half_step", 15.0, 13.8, 1.0, friction_model=0, step=5e-4),
    _steering_case("model1_15lbf", 15.0, 13.8, 2.0, friction_model=1),
    _steering_case("model1_30lbf_stick_slip", 30.0, 9.0, 1.0, friction_model=1, amplitude_start=False),
    # Steering: the column element and the opposite corner
    # (tests/steering/test_steering_column_element.py, test_opposite_corner.py)
    _steering_case(
        "model0_column_slip_15lbf", 15.0, 13.8, 1.0, 0, parameters={"empirical_column_slip": True}
    ),
    _steering_case("model0_above_the_fit_60lbf", 60.0, 9.0, 1.0, friction_model=0),
    _steering_case("model0_below_the_fit_2lbf", 2.0, 14.0, 1.0, friction_model=0),
    _steering_case(
        "model1_opposite_corner_and_hands", 15.0, 13.8, 1.0, 1, parameters={"opposite_corner": True, **_HANDS}
    ),
    _steering_case(
        "model0_opposite_corner_and_hands",
        15.0,
        13.8,
        1.0,
        0,
        parameters={"opposite_corner": True, "empirical_column_slip": True, **_HANDS},
    ),
    # Steering with the hydraulic assist (tests/steering/test_steering_assist.py): a boost ratio of
    # 2 (B = 2 Ktbar / r_p) with a 10 ms lag, and one saturating without lag (linear to 1 mrad)
    _steering_case(
        "model1_assist_lagged_15lbf",
        15.0,
        13.8,
        1.0,
        1,
        parameters={"B": 27566.0, "assist_time_constant": 0.01},
    ),
    _steering_case(
        "model0_assist_saturating_30lbf",
        30.0,
        9.0,
        1.0,
        0,
        parameters={"B": 27566.0, "assist_linear_windup": 1e-3, "assist_force_max": 60.0},
    ),
    # PlaybackTire (tests/playback_tire/test_playback_tire.py)
    Case(
        "PlaybackTire",
        "harmonics_fixed_hub",
        _speed(33.528),
        0.5,
        parameters={"Fx1": 120.0, "Fx1_phase": 0.4, "Fz1": 200.0, "Fz1_phase": -0.7, "Fx2": 30.0},
    ),
    Case("PlaybackTire", "speed_ramp", lambda t: {"speed": 10.0 + 40.0 * t}, 0.5),
    Case(
        "PlaybackTire",
        "masses_runout_moving_hub",
        lambda t: {
            "speed": 25.0,
            **hub_oscillation(1e-4, 60.0, 0.3)(t),
            "z_hub": 2e-4 * math.sin(50.0 * t),
            "vz_hub": 1e-2 * math.cos(50.0 * t),
            "az_hub": -0.5 * math.sin(50.0 * t),
            "toe": 1e-3,
            "vy_contact": 0.05 * math.sin(40.0 * t),  # not used by the playback tire
        },
        0.5,
        parameters={
            "imbalance_mass": 0.028,
            "counterbalance_mass": 0.02,
            "counterbalance_angle": 2.0,
            "runout_amplitude": 3e-4,
            "Fz2": 40.0,
            "speed_exponent": 2.0,
            "radial_damping": 300.0,
        },
    ),
)


def cases_of(models: set[str]) -> list[Case]:
    return [c for c in CASES if c.model in models]


def real_variables(fmu: Path) -> list[tuple[str, str]]:
    """(name, unit) of every output and calculated local of the FMU."""
    md = read_model_description(fmu)
    return [
        (v.name, v.unit or "")
        for v in md.modelVariables
        if v.type == "Real" and v.causality in ("output", "local")
    ]


def relative_differences(
    reference: Mapping[str, np.ndarray], native: Mapping[str, np.ndarray], units: Mapping[str, str]
) -> dict[str, float]:
    """max |native - reference| / max(max |reference|, floor of the unit), per variable (but the
    ROUND_OFF ones: see :func:`round_off_excess`)."""
    out = {}
    for name, unit in units.items():
        if name in ROUND_OFF:
            continue
        scale = max(float(np.max(np.abs(reference[name]))), UNIT_FLOOR.get(unit, DEFAULT_FLOOR))
        out[name] = float(np.max(np.abs(native[name] - reference[name]))) / scale
    return out


def round_off_excess(runs: Mapping[str, Mapping[str, np.ndarray]]) -> dict[str, float]:
    """``build/variable`` -> max |value| of each ROUND_OFF variable of each run that exceeds its bound."""
    out = {}
    for build, run in runs.items():
        for name, bound in ROUND_OFF.items():
            if name in run and float(np.max(np.abs(run[name]))) > bound:
                out[f"{build}/{name}"] = float(np.max(np.abs(run[name])))
    return out
