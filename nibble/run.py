"""``nibble run``: one nibble case in user units, co-simulated (or monolithic), with a summary.

User units on the command line (mph, grams), SI everywhere else. Parameters are given as
``--set component.variable=value`` over the SSP's own parameter set.

What a user can rely on (docs/USER_GUIDE.md, "Safety and failure behaviour"): every argument and
the output path are checked, and the output locked (``nibble.outputs``), before anything is
changed: a refused run changes no file, a second run on a held ``--out`` is refused at once. Earlier outputs
at that path are removed when the run starts stepping; rows are streamed to the file (memory
does not grow with the simulated duration) and the summary is computed from the rows as they
were recorded (``nibble.recorded``); the run ends ``complete``, ``inaccurate`` (why, with the
estimated coupling error) or stops ``diverged``/``failed``/``interrupted``. From the command line
the run is supervised (``nibble.isolation``): a unit that kills the process with a signal is
named, the file marked ``failed``, the temporary folder removed. Exit status: 0 for a run that
reached its stop time, 1 for a run that failed or diverged (or could not write its results), 2
for bad input, 130/143 when interrupted.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import sys
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, fields, replace
from pathlib import Path

import numpy as np

from . import defaults, parameter_sets
from .arguments import (
    EXIT_BAD_INPUT,
    EXIT_RUN_FAILED,
    MAX_IMBALANCE_G,
    SPEED_LIMITS_MPH,
    add_system_arguments,
    build_of,
    number,
    parse_overrides,
    positive,
    selected_system,
    signal_names,
)
from .defaults import mph
from .interrupts import StopOnSignals
from .nvh import SUMMARY_VARIABLES, nibble_summary
from .outputs import OutputError, check_output_file, lock_path, output_lock
from .results_io import write_text_atomic

ProgressCallback = Callable[[int, int, float], None]  # (steps done, steps total, time)


@dataclass(frozen=True)
class RunRequest:
    """One ``nibble run``: the case in user units, the coupling, what is recorded and where."""

    system: Path | None = None  # None: the default build's (selected_system)
    speed_mph: float | None = defaults.SPEED_MPH
    imbalance_g: float | None = None  # None: the parameter set's
    duration: float = defaults.DURATION_S
    step: float | None = None  # None: the SSD's
    algorithm: str = defaults.ALGORITHM
    extrapolation: str = defaults.EXTRAPOLATION
    overrides: tuple[str, ...] = ()  # "component.variable=value"
    monolithic: bool = False
    out: Path = defaults.RESULTS / "run.csv"  # .npy: binary
    plot: bool = False
    allow_unconnected: bool = False
    parameter_set: str | None = None  # None: the SSD's first (F150)
    build: str | None = None  # "native" or "pythonfmu" (arguments.BUILDS); None: native when built
    record: tuple[str, ...] | None = None  # columns of the file; None: every contract signal
    output_interval: int = 1  # every n-th step to the file
    command_line: str = "nibble run"  # what a second run on the same --out is told holds it

    @classmethod
    def from_arguments(cls, args: argparse.Namespace) -> RunRequest:
        """The request of ``nibble run``'s arguments: the fields named as the options, and four
        that the options name otherwise or that need a type."""
        same_name = {f.name: getattr(args, f.name) for f in fields(cls) if hasattr(args, f.name)}
        return cls(
            **same_name
            | {
                "system": None if args.system is None else Path(args.system),
                "overrides": tuple(args.set or ()),
                "out": Path(args.out),
                "allow_unconnected": args.allow_unconnected_inputs,
            }
        )

    @property
    def outputs(self) -> tuple[Path, Path, Path, Path]:
        """The time series, its status sidecar, the summary and the plot."""
        return self.out, self.out.with_name(self.out.name + ".json"), self.summary_path, self.plot_path

    @property
    def summary_path(self) -> Path:
        return self.out.with_suffix(".summary.json")

    @property
    def plot_path(self) -> Path:
        return self.out.with_suffix(".png")


def case_parameters(
    request: RunRequest, imbalance_parameter: str = "tire.counterbalance_mass"
) -> dict[str, float | int | bool]:
    """The case's parameters and held inputs: speed and imbalance (as ``imbalance_parameter``, where
    the parameter set puts it), then the --set overrides."""
    values: dict[str, float | int | bool] = {}
    if request.speed_mph is not None:
        values["tire.speed"] = request.speed_mph * mph
    if request.imbalance_g is not None:
        values[imbalance_parameter] = request.imbalance_g * 1e-3
    values.update(parse_overrides(list(request.overrides)))
    return values


@contextlib.contextmanager
def _progress_bar(total_time: float) -> Iterator[ProgressCallback | None]:
    """The progress callback of a bar on a terminal; None elsewhere (not even tqdm's import, ~0.1 s)."""
    if not sys.stderr.isatty():
        yield None
        return
    from tqdm import tqdm

    with tqdm(total=round(total_time, 6), unit="s sim", leave=False) as bar:

        def update(done: int, total: int, time: float) -> None:
            bar.n = round(time, 6)
            bar.refresh()

        yield update


def _output(request: RunRequest):
    from master.observers import Output

    _, _, *companions = request.outputs
    columns = None if request.record is None else tuple(request.record)
    return Output(request.out, request.output_interval, columns, tuple(companions))


def run_cosimulation(
    request: RunRequest, parameters: Mapping[str, float | int | bool], system, should_stop=None
):
    """The co-simulation of ``request`` on a loaded, set-selected ``system``; the result, and the
    summary variables at every step (`nibble.recorded.SummaryRows`)."""
    from master.simulation import run as master_run

    from .contract import contract_signals
    from .recorded import SummaryRows

    rows = SummaryRows()
    chosen = request.record is not None
    with _progress_bar(request.duration) as progress:
        result = master_run(
            system,
            stop_time=request.duration,
            step=request.step,
            algorithm=request.algorithm,
            extrapolation=request.extrapolation,
            parameters=parameters,
            record=[*(request.record if chosen else contract_signals()), *SUMMARY_VARIABLES],
            record_connected=not chosen,
            out_csv=_output(request),
            keep_in_memory=False,
            listeners=[rows],
            progress=progress,
            should_stop=should_stop,
            allow_unconnected=request.allow_unconnected,
        )
    return result, rows


def run_monolithic(request: RunRequest, parameters: Mapping[str, float | int | bool], system):
    from fmus.registry import equations
    from master.monolithic import monolithic_from_system

    reference = monolithic_from_system(system, equations, parameters)
    step = request.step or system.default_experiment.step_size or defaults.MONOLITHIC_OUTPUT_STEP_S
    result = reference.simulate(request.duration, step)
    sink = _output(request).sink()
    sink.start(list(result.columns))
    sink.write(0, result.time, np.column_stack(list(result.columns.values())))
    sink.finish("complete")
    return result


def add_arguments(p: argparse.ArgumentParser) -> None:
    add_system_arguments(p, "--system")
    p.add_argument(
        "--parameter-set",
        default=None,
        metavar="NAME",
        help="parameter set of the SSD (case-insensitive; default: its first, F150; also Thesis)",
    )
    p.add_argument(
        "--speed-mph",
        type=number("--speed-mph", minimum=SPEED_LIMITS_MPH[0], maximum=SPEED_LIMITS_MPH[1], unit="mph"),
        default=defaults.SPEED_MPH,
        help=f"vehicle speed [mph] (default {defaults.SPEED_MPH:g})",
    )
    p.add_argument(
        "--imbalance-g",
        type=number("--imbalance-g", minimum=0.0, maximum=MAX_IMBALANCE_G, unit="g"),
        default=None,
        help="imbalance [g], put where the parameter set puts it"
        f" (default: the set's, {defaults.IMBALANCE_G:g})",
    )
    for option, default, what in (
        ("--duration", defaults.DURATION_S, f"simulated time [s] (default {defaults.DURATION_S:g})"),
        ("--step", None, "communication step [s] (default: SSD)"),
    ):
        p.add_argument(option, type=positive(option), default=default, help=what)
    p.add_argument(
        "--algorithm",
        default=defaults.ALGORITHM,
        choices=list(defaults.ALGORITHMS),
        help="coupling scheme (default %(default)s): "
        + "; ".join(f"{name}: {a.description}" for name, a in defaults.ALGORITHMS.items()),
    )
    p.add_argument(
        "--extrapolation",
        default=defaults.EXTRAPOLATION,
        choices=defaults.EXTRAPOLATIONS,
        help="input extrapolation (default %(default)s: see results/REPORT.md, section 7)",
    )
    p.add_argument("--set", action="append", metavar="COMPONENT.VARIABLE=VALUE", help="override a parameter")
    p.add_argument(
        "--monolithic", action="store_true", help="the monolithic reference instead of co-simulation"
    )
    p.add_argument(
        "--allow-unconnected-inputs",
        action="store_true",
        help="run even if an input is neither connected nor given a value (it keeps its start value)",
    )
    p.add_argument(
        "--out",
        default=str(defaults.RESULTS / "run.csv"),
        help="file of the time series: CSV, or NPY (binary, for long runs) for a .npy name",
    )
    p.add_argument(
        "--record",
        type=signal_names,
        default=None,
        metavar="COMPONENT.VARIABLE,...",
        help="the signals the file keeps (default: every input and output of the interface contract)",
    )
    p.add_argument(
        "--output-interval",
        type=number("--output-interval", minimum=1, integer=True),
        default=1,
        metavar="N",
        help="write every N-th step to the file (and the last); the summary uses every step (default 1)",
    )
    p.add_argument("--plot", action="store_true", help="write <out>.png: time histories and SW-acc. PSD")


def check_outputs(request: RunRequest) -> None:
    """Every file the run writes (the time series, its status sidecar, the summary, the plot,
    the lock) can be written, is none of the run's inputs and is not another of its outputs
    (``--out run.png``)."""
    labels = ["--out", *(f"the {what} of --out" for what in ("status file", "summary", "plot", "lock"))]
    seen: dict[Path, str] = {}
    inputs = [] if request.system is None else [request.system]
    for path, label in zip((*request.outputs, lock_path(request.out)), labels, strict=True):
        check_output_file(path, inputs=inputs, what=label)
        other = seen.setdefault(path.resolve(), label)
        if other != label:
            raise OutputError(
                f"--out {request.out}: {label} would be {path}, which is {other}; use a .csv or .npy name"
            )


def _fail(message: object, code: int) -> int:
    print(f"nibble run: {message}", file=sys.stderr)
    return code


def run_command(request: RunRequest, supervise: bool = False) -> int:
    """The command: checks, the lock, then the run (in a supervised child with ``supervise``)."""
    try:
        parse_overrides(list(request.overrides))
        system, note = selected_system(None if request.system is None else str(request.system), request.build)
        request = replace(request, system=system)
        check_outputs(request)
    except (ValueError, OutputError, FileNotFoundError) as error:
        return _fail(error, EXIT_BAD_INPUT)
    if note:
        print(f"nibble run: note: {note}", file=sys.stderr)
    try:
        with output_lock(request.out, request.command_line):
            if not supervise:
                return _run_case(request)
            from .isolation import supervise_run

            return supervise_run(
                lambda: _run_case(request, own_process=True), request.out, request.system, "nibble run"
            )
    except OutputError as error:
        return _fail(error, EXIT_BAD_INPUT)
    except OSError as error:
        return _fail(
            f"cannot write {error.filename or request.out}: {error.strerror or error}", EXIT_RUN_FAILED
        )


def _run_case(request: RunRequest, own_process: bool = False) -> int:
    """Load the system, run the case, print and write its summary (and plot). ``own_process``:
    this is the supervised child, which says what a second Ctrl-C ends (nibble.cli does else)."""
    from master.errors import MasterError, RunInterruptedError, SimulationError
    from master.ssp import open_system

    with StopOnSignals() as stop, contextlib.ExitStack() as stack:
        try:
            system = stack.enter_context(open_system(request.system))
            if request.parameter_set is not None:
                system = system.with_parameter_set(request.parameter_set)
            imbalance = parameter_sets.imbalance_parameter(system.parameter_set, system.parameters)
            parameters = case_parameters(request, imbalance)
            build = build_of(system)
            if request.monolithic:
                result = run_monolithic(request, parameters, system)
                status, reason, coupling_error = "complete", None, None
                summary, rows = nibble_summary(result.time, result.columns), None
            else:
                result, rows = run_cosimulation(request, parameters, system, should_stop=stop)
                status, reason, coupling_error = result.status, result.message, result.coupling_error
                summary = rows.summary()
        except RunInterruptedError as error:
            _fail(f"{error}; the partial time series, marked interrupted, is in {request.out}", 0)
            return stop.exit_code
        except KeyboardInterrupt:
            if not own_process:
                raise
            return _fail("interrupted", stop.exit_code)
        except SimulationError as error:
            return _fail(
                f"{error}\nthe partial time series, marked {error.run_status}, is in {request.out}",
                EXIT_RUN_FAILED,
            )
        except (MasterError, KeyError, ValueError) as error:
            return _fail(error, EXIT_BAD_INPUT)
        except OSError as error:
            where = error.filename or request.out
            kept = f"the time series so far, marked failed, is in {request.out}"
            return _fail(f"cannot write {where}: {error.strerror or error} ({kept})", EXIT_RUN_FAILED)
    mode = "monolithic reference" if request.monolithic else f"{request.algorithm} co-simulation"
    imbalance_g = parameters.get(imbalance, _value(system.parameters.get(imbalance), 0.0) or 0.0) * 1e3
    print(f"{mode}: {request.speed_mph:g} mph, {request.duration:g} s")
    print(f"system                  {request.system}")
    print(f"build                   {build}")
    print(f"parameter set           {system.parameter_set} (imbalance {imbalance_g:g} g as {imbalance})")
    print(f"status                  {status}" + (f": {reason}" if reason else ""))
    if coupling_error is not None:
        print(f"coupling error (est.)   {100 * coupling_error:8.2f} %  (energy defect of the power bonds)")
    print(summary.text())
    record = {
        "status": status,
        "reason": reason,
        "coupling_error": coupling_error,
        "build": build,
        "system": str(request.system),
        "parameter_set": system.parameter_set,
        "imbalance_parameter": imbalance,
        "imbalance_g": imbalance_g,
        **summary.as_dict(),
    }
    try:
        write_text_atomic(request.summary_path, json.dumps(record, indent=2) + "\n")
        if request.plot:
            from .plots import run_figure
            from .recorded import SummaryRows

            rows = rows if rows is not None else SummaryRows.of(result.time, result.columns)
            run_figure(request.plot_path, summary, rows)
            print(f"plot: {request.plot_path}")
    except OSError as error:
        return _fail(
            f"cannot write {error.filename or request.summary_path}: {error.strerror or error}",
            EXIT_RUN_FAILED,
        )
    print(f"time series: {request.out}")
    return 0


def _value(parameter: object, default: float) -> float:
    """The number of a master parameter value (or ``default`` when the set does not give it)."""
    return float(getattr(parameter, "value", default)) if parameter is not None else default
