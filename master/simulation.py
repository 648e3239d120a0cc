"""`run`: simulate a system described by an SSP with a fixed communication step.

A run ends with one status (`Result.status`, the CSV's first line, its JSON sidecar):

* ``complete``: the stop time was reached and the monitors (``master.monitor``: energy balance
  of the power bonds, physical ranges) found nothing wrong; the estimated coupling error is in
  `Result.coupling_error`;
* ``inaccurate``: the stop time was reached but a monitor says the numbers are not to be trusted
  (`Result.message` says why, with the figure);
* ``diverged``, ``failed``, ``interrupted``: the run stopped early and raised a SimulationError
  (DivergenceError, FMUError, RunInterruptedError) whose `partial_result` holds what was computed.
"""

from __future__ import annotations

import contextlib
import dataclasses
import tempfile
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .algorithms import EXTRAPOLATION_ORDERS, DivergenceGuard, IterationStats, make_algorithm
from .errors import MasterError, ParameterError, RunInterruptedError, SimulationError
from .execution import CallHook, Execution, Variable
from .monitor import DEFAULT_ENERGY_TOLERANCE, EnergyMonitor, RangeMonitor, accuracy_verdict
from .observers import MemorySink, Output, ProgressCallback, ProgressThrottle, Recorder, Sink, as_output
from .series_files import SeriesFile
from .ssp import System, load_system
from .startup import initialize, time_grid

InputFunction = Callable[[float], Mapping[str, Any]]
#: Asked after every step: a reason (e.g. "SIGINT") stops the run as interrupted.
StopRequest = Callable[[], str | None]


@dataclass
class Result:
    """Time series of a run. `columns` maps 'component.variable' to an array aligned with `time`."""

    time: np.ndarray
    columns: dict[str, np.ndarray]
    status: str  # complete | inaccurate | diverged | failed | interrupted
    message: str | None
    algorithm: str
    extrapolation: str
    step_size: float
    steps: int  # macro steps completed
    iterations: IterationStats | None  # iterative scheme only
    csv_path: Path | None = None
    coupling_error: float | None = None  # estimated (master.monitor): the worst power bond's
    energy: list[dict[str, Any]] = dataclasses.field(default_factory=list)  # per bond

    def __getitem__(self, name: str) -> np.ndarray:
        if name == "time":
            return self.time
        return self.columns[name]


@dataclass(frozen=True)
class RunOptions:
    """How to run a system; every field has a default (the SSD's DefaultExperiment for times).

    stop_time, step, start_time: default to the SSD DefaultExperiment (step from the
        org.nibble.master annotation). The interval must be a whole number of steps.
    algorithm: "gauss-seidel" (in `order`, default SSD component order), "jacobi" or
        "iterative" (state rollback until exchanged values change < atol + rtol*|value|,
        at most `max_iterations` per step; `Result.iterations` reports what was used).
    extrapolation: "constant", "linear" or "quadratic" (see master.algorithms).
    parameter_set: the name of one of the SSD's parameter sets (case-insensitive; default: the first
        the SSD binds, see master.ssp.System.parameter_sets).
    parameters: {"component.variable": value} applied after the SSD's parameter set; inputs
        that no connection drives may be given start values here too.
    inputs: optional time function t -> {"component.input": value} for inputs that no
        connection drives (e.g. a speed ramp); evaluated at the middle of each step, which is
        the second-order value to hold over the step.
    allow_unconnected: run even if an input is neither connected, nor given a value by the SSD's
        parameter set, `parameters` or `inputs` (it then keeps the FMU's start value).
    record: extra "component.variable" columns; all connected variables are recorded too
        unless record_connected=False. A connected input's value at t_{n+1} is its end-of-step
        value (with refresh_outputs; else the value it held over [t_n, t_{n+1}]); an input
        driven by `inputs` shows the value it held over [t_n, t_{n+1}].
    out_csv: stream the time series there: a path (CSV, or NPY for ``.npy``; master.series_files)
        or a `master.observers.Output` (every n-th step, some of the columns, files to remove).
    keep_in_memory: also keep the time series in `Result` (False: only the file has them).
    listeners: more sinks of the rows (`master.observers.Sink`), e.g. a summary as the run goes.
    progress: called as progress(steps_done, steps_total, time).
    should_stop: asked after every step; a reason ends the run as interrupted.
    refresh_outputs: set each FMU's inputs to their end-of-step values before reading its
        outputs, so outputs with direct feedthrough are consistent at t_{n+1} (see
        master.algorithms); False reads right after doStep.
    divergence_factor, divergence_floor: see master.coupling.DivergenceGuard.
    energy_tolerance: estimated coupling error of a power bond (master.monitor) above which the run
        is inaccurate.
    call_hook: sees every FMI call with its wall time (see master.execution.CallHook).
    """

    stop_time: float | None = None
    step: float | None = None
    algorithm: str = "gauss-seidel"
    extrapolation: str = "constant"
    parameter_set: str | None = None
    parameters: Mapping[str, Any] | None = None
    record: Sequence[str] | None = None
    out_csv: Path | str | Output | None = None
    keep_in_memory: bool = True
    listeners: Sequence[Sink] = ()
    progress: ProgressCallback | None = None
    should_stop: StopRequest | None = None
    inputs: InputFunction | None = None
    allow_unconnected: bool = False
    start_time: float | None = None
    order: Sequence[str] | None = None
    record_connected: bool = True
    refresh_outputs: bool = True
    rtol: float = 1e-9
    atol: float = 1e-12
    max_iterations: int = 50
    divergence_factor: float = 1e3
    divergence_floor: float = 1e6
    energy_tolerance: float = DEFAULT_ENERGY_TOLERANCE
    work_dir: Path | None = None
    call_hook: CallHook | None = None


def run(system_path: Path | str | System, options: RunOptions | None = None, /, **changes: Any) -> Result:
    """Simulate the system of an SSP (archive, directory or loaded `System`).

    Options are a `RunOptions` and/or its fields as keywords (``run(ssp, stop_time=2.0,
    step=1e-3)``). Errors in the SSD, the FMUs or the parameters are raised before the first
    step (InitializationError when the FMUs refuse their parameters or start values) and leave
    out_csv untouched. A run that starts stepping writes out_csv at once (status ``running``), so an
    older file never passes for it.
    """
    try:
        options = dataclasses.replace(options or RunOptions(), **changes)
    except TypeError as error:
        raise MasterError(f"run: {error}") from None
    if options.extrapolation not in EXTRAPOLATION_ORDERS:
        raise MasterError(
            f"unknown extrapolation '{options.extrapolation}'; choose {', '.join(EXTRAPOLATION_ORDERS)}"
        )
    if isinstance(system_path, System):
        return _run_system(system_path, options)
    with tempfile.TemporaryDirectory(prefix="nibble-ssp-") as extract_dir:
        return _run_system(load_system(system_path, extract_dir=Path(extract_dir)), options)


def _recorded_variables(
    execution: Execution, record_connected: bool, record: Iterable[str] | None
) -> tuple[list[str], dict[str, list[Variable]]]:
    keys: list[str] = []
    if record_connected:
        for c in execution.system.connections:
            keys += [f"{c.start_element}.{c.start_connector}", f"{c.end_element}.{c.end_connector}"]
    keys += list(record or [])
    keys = list(dict.fromkeys(keys))
    per_instance: dict[str, list[Variable]] = {i.name: [] for i in execution.instances}
    ordered: list[str] = []
    for instance in execution.instances:  # columns grouped per component in SSD order
        for key in keys:
            owner, variable = execution.resolve(key)
            if owner is instance:
                per_instance[instance.name].append(variable)
                ordered.append(key)
    return ordered, per_instance


def _resolve_external_inputs(execution: Execution, keys: Iterable[str]) -> dict:
    connected = {(c.end_element, c.end_connector) for c in execution.system.connections}
    resolved = {}
    for key in keys:
        instance, variable = execution.resolve(key)
        if variable.causality != "input":
            raise MasterError(f"inputs: '{key}' is not an input (causality '{variable.causality}')")
        if (instance.name, variable.name) in connected:
            raise MasterError(f"inputs: '{key}' is driven by a connection of the SSD")
        resolved[key] = (instance, variable)
    return resolved


def _apply_external_inputs(execution: Execution, inputs: InputFunction, time: float, cache: dict) -> None:
    values = inputs(time)
    new_keys = [k for k in values if k not in cache]
    if new_keys:
        cache.update(_resolve_external_inputs(execution, new_keys))
    per_instance: dict[str, tuple] = {}
    for key, value in values.items():
        instance, variable = cache[key]
        entry = per_instance.setdefault(instance.name, (instance, [], []))
        entry[1].append(variable)
        entry[2].append(value)
    for instance, variables, vals in per_instance.values():
        execution.set_values(instance, variables, vals)


def unset_inputs(execution: Execution, o: RunOptions) -> list[str]:
    """Inputs that nothing drives: no connection, no value of the SSD's set, of `parameters`, of
    `inputs` (at the start time). They would silently keep the FMU's start value."""
    given = {*execution.system.parameters, *(o.parameters or {})}
    if o.inputs is not None:
        given |= set(o.inputs(o.start_time or 0.0))
    connected = {f"{c.end_element}.{c.end_connector}" for c in execution.system.connections}
    return [
        f"{instance.name}.{v.name}"
        for instance in execution.instances
        for v in instance.variables.values()
        if v.causality == "input" and f"{instance.name}.{v.name}" not in connected | given
    ]


def _recorder(columns: list[str], o: RunOptions) -> tuple[Recorder, MemorySink, SeriesFile | None]:
    """Where the rows go: memory (`keep_in_memory`), the file of `out_csv`, the `listeners`."""
    memory = MemorySink(columns)  # empty columns when not kept, as the Result of a streamed run has
    output = None if o.out_csv is None else as_output(o.out_csv).sink()
    sinks = [memory] if o.keep_in_memory else []
    sinks += [output] if output is not None else []
    return Recorder(columns, [*sinks, *o.listeners]), memory, output


def _run_system(system: System, o: RunOptions) -> Result:
    if o.parameter_set is not None:
        system = system.with_parameter_set(o.parameter_set)
    start, h, n_steps = time_grid(system, o.start_time, o.stop_time, o.step)
    iteration = {"rtol": o.rtol, "atol": o.atol, "max_iterations": o.max_iterations}
    order = None if o.order is None else list(o.order)
    scheme = make_algorithm(o.algorithm, order, **(iteration if o.algorithm == "iterative" else {}))
    guard = DivergenceGuard(factor=o.divergence_factor, floor=o.divergence_floor)
    guard.step_size = h
    guard.algorithm = scheme.name
    ranges = RangeMonitor(dict(system.monitoring.ranges))

    with Execution(system, work_dir=o.work_dir, call_hook=o.call_hook) as execution:
        scheme.check(execution)  # `order`, FMU state support, ... before initialising
        input_cache: dict = {}
        if o.inputs is not None:  # inputs that do not exist or are connected are refused first
            input_cache.update(_resolve_external_inputs(execution, o.inputs(start)))
        unset = [] if o.allow_unconnected else unset_inputs(execution, o)
        if unset:
            raise ParameterError(
                f"inputs neither connected nor given a value: {', '.join(unset)} (connect them in the SSD,"
                " give them a value in its parameter set, or run with allow_unconnected)"
            )
        columns, recorded = _recorded_variables(execution, o.record_connected, o.record)
        throttle = ProgressThrottle(o.progress, n_steps)
        recorder, memory, output = _recorder(columns, o)
        energy: EnergyMonitor | None = None

        def result(status: str, message: str | None, steps_done: int, error: float | None = None) -> Result:
            with contextlib.suppress(OSError):  # a file that failed has said so already
                recorder.flush()
            time, data = memory.arrays()
            bonds = [] if energy is None else [e.report() for e in energy.energies]
            return Result(
                time, data, status, message, scheme.name, o.extrapolation, h, steps_done, scheme.stats,
                None if output is None else output.path, error, bonds,
            )  # fmt: skip

        steps_done = 0
        try:
            coupling = initialize(execution, start, start + n_steps * h, o, guard, ranges, recorded)
            energy = EnergyMonitor(system.monitoring.power_bonds, coupling, h, n_steps // 2)
            if o.inputs is not None:
                _apply_external_inputs(execution, o.inputs, start, input_cache)
            first: list = []
            for instance in execution.instances:
                first += instance.get_values(recorded[instance.name])
            record = recorder.start(start, first, coupling.raw_layout(), coupling.row)
            step, update = scheme.step, energy.update
            inputs, should_stop, window_start = o.inputs, o.should_stop, energy.window_start
            progress_every = throttle.every if o.progress is not None else 0
            for n in range(n_steps):
                t = start + n * h
                if inputs is not None:
                    _apply_external_inputs(execution, inputs, t + 0.5 * h, input_cache)
                step(coupling, n, t, h)
                steps_done = n + 1
                if steps_done > window_start:
                    update(steps_done)
                record(start + steps_done * h)
                if progress_every and (steps_done % progress_every == 0 or steps_done == n_steps):
                    throttle(steps_done, start + steps_done * h)
                if should_stop is not None:
                    reason = should_stop()
                    if reason:
                        raise RunInterruptedError(reason)
        except BaseException as error:
            status = error.run_status if isinstance(error, SimulationError) else "failed"
            stop = o.should_stop() if o.should_stop is not None else None
            if isinstance(error, KeyboardInterrupt) or (stop and isinstance(error, SimulationError)):
                # an FMU that fails while a stop is under way (a second Ctrl-C lands in its code and
                # it returns fmi2Fatal) was interrupted, not refuted by its inputs
                status = "interrupted"
                if not isinstance(error, (KeyboardInterrupt, RunInterruptedError)):
                    interrupted = RunInterruptedError(stop)
                    interrupted.partial_result = result(status, str(interrupted), steps_done)
                    with contextlib.suppress(OSError):
                        recorder.finish(status, str(interrupted), {"steps": steps_done})
                    raise interrupted from error
            message = str(error) or type(error).__name__
            partial = result(status, message, steps_done)
            with contextlib.suppress(OSError):  # the error being raised says more
                recorder.finish(status, message.splitlines()[0], {"steps": steps_done})
            if isinstance(error, SimulationError):
                error.partial_result = partial
            raise
    status, reason, coupling_error = accuracy_verdict(energy, ranges, o.energy_tolerance)
    stats = scheme.stats
    notes = [reason] if reason else []
    if stats is not None and stats.not_converged:
        notes.append(
            f"the iterative scheme hit max_iterations in {stats.not_converged} of {stats.steps} steps "
            f"(largest final change {stats.worst_change:.3g} x tolerance)"
        )
    final = result(status, "; ".join(notes) or None, steps_done, coupling_error)
    recorder.finish(status, reason, {"coupling_error": coupling_error, "energy": final.energy})
    return final
