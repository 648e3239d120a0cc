"""System-level studies behind results/REPORT.md: thesis chapters 6-7 and the step convergence.

Every study runs the SSP through the master (or the monolithic reference) and reduces each
run to first-order amplitudes with :func:`nibble.nvh.nibble_summary`. Variants of the system
(toe locked, one hub-force direction held) are made by changing the system description only:
a parameter, or a connection replaced by a held input, never by changing a unit.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

from .. import defaults, parameter_sets
from ..defaults import ALGORITHMS, mph
from ..nvh import SUMMARY_VARIABLES, NibbleSummary, nibble_summary

RECORDED = list(SUMMARY_VARIABLES)

# The thesis's figures at 28 g, 65/70/75/80 mph. Fig. 7.1's and 7.5's traces are read as the level
# they reach (the point values), Figs. 7.2 and 7.5 also as bands: the axis-tick interval the
# trace's peak lies in. Fig. 7.1's axis reaches -400..300, +-500, +-500 and -600..800 deg/s2.
THESIS_SPEEDS_MPH = (65.0, 70.0, 75.0, 80.0)
MEASURED_SW_ACC = (300.0, 500.0, 550.0, 700.0)  # deg/s2, Fig. 7.1
THESIS_MODEL_SW_ACC = (500.0, 1000.0, 1500.0, 1000.0)  # deg/s2, Fig. 7.2 (the bands' upper ticks)
THESIS_MODEL_SW_BANDS = ((250.0, 500.0), (500.0, 1000.0), (1000.0, 1500.0), (500.0, 1000.0))  # Fig. 7.2
MEASURED_TIE_ROD_LBF = (20.0, 40.0, 40.0, 40.0)  # Fig. 7.5 (the bands' upper ticks)
MEASURED_TIE_ROD_BANDS_LBF = ((10.0, 20.0), (20.0, 40.0), (20.0, 40.0), (20.0, 40.0))  # Fig. 7.5
THESIS_MODEL_TIE_ROD_LBF = tuple(v / 2 for v in MEASURED_TIE_ROD_LBF)  # "about half", Fig. 7.6


@dataclass(frozen=True)
class Case:
    """One nibble case: speed, imbalance and any further ``component.variable`` values.

    ``parameter_set`` names the SSD's parameter set the case runs on (None: the SSD's default);
    ``imbalance_parameter`` is the tire mass the imbalance goes to, which depends on the set
    (:func:`nibble.parameter_sets.imbalance_parameter`; None: resolved from the system by
    :func:`resolve`, which `run_case` does).
    """

    speed_mph: float = defaults.SPEED_MPH
    imbalance_g: float = defaults.IMBALANCE_G
    duration: float = 4.0
    step: float | None = None
    algorithm: str = defaults.ALGORITHM
    extrapolation: str = defaults.EXTRAPOLATION
    extra: tuple[tuple[str, float | int | bool], ...] = ()
    parameter_set: str | None = None
    imbalance_parameter: str | None = None

    def parameters(self) -> dict[str, float | int | bool]:
        if self.imbalance_parameter is None:
            raise ValueError(
                "the case's imbalance parameter is not resolved: use cases.resolve(case, system)"
            )
        values: dict[str, float | int | bool] = {
            "tire.speed": self.speed_mph * mph,
            self.imbalance_parameter: self.imbalance_g * 1e-3,
        }
        values.update(dict(self.extra))
        return values


def with_set(system, parameter_set: str | None):
    """The system with ``parameter_set`` in use (None: as it is)."""
    return system if parameter_set is None else system.with_parameter_set(parameter_set)


def resolve(case: Case, system) -> Case:
    """The case with its parameter set's name and imbalance parameter filled in from ``system``."""
    chosen = with_set(system, case.parameter_set)
    imbalance = case.imbalance_parameter or parameter_sets.imbalance_parameter(
        chosen.parameter_set, chosen.parameters
    )
    return dataclasses.replace(case, parameter_set=chosen.parameter_set, imbalance_parameter=imbalance)


def hold_input(system, component: str, connector: str, value: float):
    """The system with the connection into ``component.connector`` replaced by a held value."""
    from master.ssp import ParameterValue

    connections = [
        c for c in system.connections if not (c.end_element == component and c.end_connector == connector)
    ]
    if len(connections) == len(system.connections):
        raise KeyError(f"no connection ends at {component}.{connector}")
    held = {f"{component}.{connector}": ParameterValue(float(value), "Real")}
    # in every parameter set too, so that selecting one (with_parameter_set) keeps the held value
    sets = {name: {**values, **held} for name, values in system.parameter_sets.items()}
    return dataclasses.replace(
        system, connections=connections, parameters={**system.parameters, **held}, parameter_sets=sets
    )


def check_declared_limits(ssp: Path | str, cases: Sequence[tuple[str, Mapping[str, float]]]) -> None:
    """Refuse, before anything runs, a value of any of ``cases`` ((what, "component.variable" ->
    value)) outside the min/max its FMU declares: ParameterError naming what, the parameter and
    the limit."""
    from master.errors import ParameterError
    from master.safety import read_model_description
    from master.ssp import open_system
    from master.variables import convert, variables_of

    with open_system(ssp) as system:
        declared: dict[str, dict] = {}
        for what, values in cases:
            for key, value in values.items():
                component, _, name = key.partition(".")
                if component not in declared:
                    fmu = system.fmu_path(system.component(component))
                    declared[component] = variables_of(read_model_description(fmu))
                if name not in declared[component]:
                    raise ParameterError(f"{what}: component '{component}' has no variable '{name}'")
                try:
                    convert(value, declared[component][name], key)
                except ParameterError as error:
                    raise ParameterError(f"{what}: {error}") from None


def resolve_for(ssp: Path | str, case: Case) -> Case:
    """:func:`resolve` against the system of an SSP file or folder (read here, then closed)."""
    from master.ssp import open_system

    with open_system(ssp) as system:
        return resolve(case, system)


def run_case(system, case: Case, record: Sequence[str] = RECORDED, out_csv: Path | None = None):
    from master.simulation import run as master_run

    case = resolve(case, system)
    return master_run(
        with_set(system, case.parameter_set),
        stop_time=case.duration,
        step=case.step,
        algorithm=case.algorithm,
        extrapolation=case.extrapolation,
        parameters=case.parameters(),
        record=list(record),
        out_csv=out_csv,
    )


def summarize(result) -> NibbleSummary:
    return nibble_summary(result.time, result.columns)


def run_monolithic_case(system, case: Case, output_step: float = defaults.MONOLITHIC_OUTPUT_STEP_S):
    from fmus.registry import equations
    from master.monolithic import monolithic_from_system

    case = resolve(case, system)
    chosen = with_set(system, case.parameter_set)
    return monolithic_from_system(chosen, equations, case.parameters()).simulate(case.duration, output_step)


def speed_sweep(system, speeds_mph: Sequence[float], case: Case) -> list[NibbleSummary]:
    return [summarize(run_case(system, dataclasses.replace(case, speed_mph=v))) for v in speeds_mph]


def threshold_crossing(speeds: Sequence[float], values: Sequence[float], threshold: float) -> float | None:
    """First speed where ``values`` rises through ``threshold`` (linear interpolation).

    None when the values never rise through it; the caller tells "always above" from "always
    below" by the first value.
    """
    for i in range(len(speeds) - 1):
        a0, a1 = values[i], values[i + 1]
        if a0 < threshold <= a1:
            return speeds[i] + (threshold - a0) * (speeds[i + 1] - speeds[i]) / (a1 - a0)
    return None


#: Coupling schemes of the convergence study, (algorithm, input extrapolation): every scheme with
#: constant hold; linear extrapolation too for the default scheme (second order on the toy
#: system, tests/master) and for the iterating ones (a trapezoidal, implicit hold).
SCHEMES = tuple(
    (name, extrapolation)
    for name, algorithm in ALGORITHMS.items()
    for extrapolation in ("constant", "linear")
    if extrapolation == "constant" or name == defaults.ALGORITHM or algorithm.iterates
)


def convergence_study(
    system,
    case: Case,
    steps: Sequence[float] = (4e-3, 2e-3, 1e-3, 5e-4, 2.5e-4),
    schemes: Sequence[tuple[str, str]] = SCHEMES,
    reference: NibbleSummary | None = None,
) -> tuple[NibbleSummary, list[dict[str, object]]]:
    """First-order SW acceleration and tie-rod force per scheme and step vs the monolithic reference."""
    from master.errors import SimulationError

    if reference is None:
        monolithic = run_monolithic_case(system, case, output_step=min(steps))
        reference = nibble_summary(monolithic.time, monolithic.columns)
    rows: list[dict[str, object]] = []
    for algorithm, extrapolation in schemes:
        for h in steps:
            row: dict[str, object] = {"algorithm": algorithm, "extrapolation": extrapolation, "step_s": h}
            started = time.perf_counter()
            try:
                variant = dataclasses.replace(case, step=h, algorithm=algorithm, extrapolation=extrapolation)
                s = summarize(run_case(system, variant))
            except SimulationError as error:
                row.update(status="diverged", message=str(error).splitlines()[0])
            else:
                row.update(
                    status="ok",
                    sw_acc_deg_s2=s.sw_acc_deg_s2,
                    tie_rod_force_lbf=s.tie_rod_force_lbf,
                    sw_acc_error=abs(s.sw_acc_deg_s2 - reference.sw_acc_deg_s2) / reference.sw_acc_deg_s2,
                    tie_rod_error=abs(s.tie_rod_force_lbf - reference.tie_rod_force_lbf)
                    / reference.tie_rod_force_lbf,
                )
            row["wall_s"] = time.perf_counter() - started
            rows.append(row)
    return reference, rows


def amplitude_table(summaries: Mapping[str, NibbleSummary]) -> str:
    lines = [
        "| case | SW acc. [deg/s2] | tie rod [lbf] | Fx_hub [N] | Fz_hub [N] | rack [m] |",
        "|---|---|---|---|---|---|",
    ]
    for name, s in summaries.items():
        lines.append(
            f"| {name} | {s.sw_acc_deg_s2:.0f} | {s.tie_rod_force_lbf:.2f} | {s.fx_hub_n:.1f}"
            f" | {s.fz_hub_n:.1f} | {s.rack_m:.2e} |"
        )
    return "\n".join(lines)


def relative(a: float, b: float) -> str:
    return "-" if b == 0 or not math.isfinite(a) else f"{a / b:.2f}"
