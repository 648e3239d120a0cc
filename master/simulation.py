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
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .algorithms import IterationStats, algorithm_class, divergence_advice, make_algorithm
from .coupling import DivergenceGuard
from .errors import MasterError, ParameterError, RunInterruptedError, SimulationError
from .execution import Execution, Variable
from .extrapolation import EXTRAPOLATIONS
from .monitor import EnergyMonitor, RangeMonitor, accuracy_verdict
from .observers import MemorySink, ProgressThrottle, Recorder, as_output
from .options import InputFunction, RunOptions, StopRequest
from .series_files import SeriesFile
from .ssp import System, load_system
from .startup import initialize, time_grid

__all__ = ["InputFunction", "Result", "RunOptions", "StopRequest", "run", "unset_inputs"]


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
    iterations: IterationStats | None  # iterating schemes only
    csv_path: Path | None = None
    coupling_error: float | None = None  # estimated (master.monitor): the worst power bond's
    energy: list[dict[str, Any]] = dataclasses.field(default_factory=list)  # per bond

    def __getitem__(self, name: str) -> np.ndarray:
        if name == "time":
            return self.time
        return self.columns[name]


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
    if options.extrapolation not in EXTRAPOLATIONS:
        raise MasterError(
            f"unknown extrapolation '{options.extrapolation}'; choose {', '.join(EXTRAPOLATIONS)}"
        )
    algorithm_class(options.algorithm)  # an unknown name is refused before anything is loaded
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
        instance.set_values(variables, vals)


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
    """Where the rows go: memory (`keep_in_memory`), the file of `out_csv`, the `listeners`. The
    file is opened when the run starts stepping: a run refused before (bad parameters, values at
    the start outside their range) leaves out_csv as it was."""
    memory = MemorySink(columns)  # empty columns when not kept, as the Result of a streamed run has
    output = None if o.out_csv is None else as_output(o.out_csv).sink()
    sinks = [memory] if o.keep_in_memory else []
    sinks += [output] if output is not None else []
    return Recorder(columns, [*sinks, *o.listeners]), memory, output


def _run_system(system: System, o: RunOptions) -> Result:
    if o.parameter_set is not None:
        system = system.with_parameter_set(o.parameter_set)
    start, h, n_steps = time_grid(system, o.start_time, o.stop_time, o.step)
    options = {name: getattr(o, name) for name in algorithm_class(o.algorithm).options}
    scheme = make_algorithm(o.algorithm, o.order, **options)
    guard = DivergenceGuard(factor=o.divergence_factor, floor=o.divergence_floor)
    guard.step_size = h
    guard.advice = divergence_advice(scheme.name)
    stats = IterationStats() if scheme.iterates else None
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
                time, data, status, message, scheme.name, o.extrapolation, h, steps_done, stats,
                None if output is None else output.path, error, bonds,
            )  # fmt: skip

        steps_done = 0
        try:
            coupling = initialize(execution, start, start + n_steps * h, o, guard, ranges, recorded)
            scheme.start(coupling)
            energy = EnergyMonitor(system.monitoring.power_bonds, coupling, h, n_steps // 2)
            if o.inputs is not None:
                _apply_external_inputs(execution, o.inputs, start, input_cache)
            first: list = []
            for instance in execution.instances:
                first += instance.get_values(recorded[instance.name])
            record = recorder.start(start, first, coupling.raw_layout(), coupling.row)
            begin, step, commit, update = coupling.begin_step, scheme.step, coupling.commit, energy.update
            inputs, should_stop, window_start = o.inputs, o.should_stop, energy.window_start
            progress_every = throttle.every if o.progress is not None else 0
            for n in range(n_steps):
                t = start + n * h
                if inputs is not None:
                    _apply_external_inputs(execution, inputs, t + 0.5 * h, input_cache)
                begin(n, t, h)
                taken = step(t, h)
                commit()
                if stats is not None:
                    stats.add(taken)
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
    notes = [reason] if reason else []
    if stats is not None and stats.not_converged:
        notes.append(
            f"the {scheme.name} scheme hit max_iterations in {stats.not_converged} of {stats.steps} steps "
            f"(largest final change {stats.worst_change:.3g} x tolerance)"
        )
    final = result(status, "; ".join(notes) or None, steps_done, coupling_error)
    recorder.finish(status, reason, {"coupling_error": coupling_error, "energy": final.energy})
    return final
