"""`RunOptions`: how `master.run` runs a system, every field with its default."""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .algorithms import DEFAULT_ALGORITHM
from .execution import CallHook
from .monitor import DEFAULT_ENERGY_TOLERANCE
from .observers import Output, ProgressCallback, Sink

InputFunction = Callable[[float], Mapping[str, Any]]
#: Asked after every step: a reason (e.g. "SIGINT") stops the run as interrupted.
StopRequest = Callable[[], str | None]


@dataclass(frozen=True)
class RunOptions:
    """How to run a system; every field has a default (the SSD's DefaultExperiment for times).

    stop_time, step, start_time: default to the SSD DefaultExperiment (step from the
        org.nibble.master annotation). The interval must be a whole number of steps.
    algorithm: a name of `master.algorithms.ALGORITHMS` (default `DEFAULT_ALGORITHM`); `order`
        names the components in the order a scheme steps them (default: the SSD's). rtol, atol
        and max_iterations are the options of the iterative scheme (state rollback until the
        exchanged values change < atol + rtol*|value|, at most `max_iterations` per step);
        `Result.iterations` reports what an iterating scheme used.
    extrapolation: a name of `master.extrapolation.EXTRAPOLATIONS` (see master.algorithms).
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
    algorithm: str = DEFAULT_ALGORITHM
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
