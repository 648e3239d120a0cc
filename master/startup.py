"""What a run checks and does before its first step: the time grid (finite, a whole number of
steps, at most `MAX_STEPS`), the FMUs' initialisation and the exchange of the start values. What
fails here is the configuration, never the communication step: errors name the value and say so.
"""

from __future__ import annotations

import math

from .coupling import Coupling, DivergenceGuard
from .errors import DivergenceError, FMUError, InitializationError, MasterError
from .execution import Execution
from .extrapolation import EXTRAPOLATIONS
from .monitor import RangeMonitor
from .options import RunOptions
from .ssp import System

#: Communication steps a run may take at most (duration / step): beyond it a run would not end in
#: a working day at the cost of an FMU step, and its arrays would not fit in memory.
MAX_STEPS = 100_000_000


def time_grid(system: System, start_time, stop_time, step) -> tuple[float, float, int]:
    experiment = system.default_experiment
    start = experiment.start_time if start_time is None else float(start_time)
    stop = experiment.stop_time if stop_time is None else float(stop_time)
    h = experiment.step_size if step is None else float(step)
    if stop is None:
        raise MasterError("no stop time: pass stop_time or set DefaultExperiment stopTime in the SSD")
    if h is None:
        raise MasterError("no communication step: pass step or set the org.nibble.master stepSize annotation")
    for name, value in (("start time", start), ("stop time", stop)):
        if not math.isfinite(value):
            raise MasterError(f"the {name} must be a finite number of seconds, got {value}")
    if not (h > 0 and math.isfinite(h)):
        raise MasterError(f"the communication step must be positive and finite, got {h}")
    if stop <= start:
        raise MasterError(f"stop time {stop} must be after start time {start}")
    steps = (stop - start) / h
    if not steps <= MAX_STEPS:
        raise MasterError(
            f"[{start:g}, {stop:g}] s at a step of {h:g} s is {steps:.3g} communication steps; a run may take"
            f" at most {MAX_STEPS} (a shorter duration or a larger step)"
        )
    n = round(steps)
    if n < 1 or abs(n * h - (stop - start)) > 1e-9 * max(1.0, abs(stop)):
        raise MasterError(f"the interval [{start}, {stop}] s is not a whole number of steps of {h} s")
    return start, h, n


def _finding(error: Exception) -> str:
    """What a divergence message found, without its advice (the text up to its first sentence end)."""
    text = str(error).split(". ")[0].rstrip(".")
    return text.replace("co-simulation diverged on connection", "connection")


def initialize(
    execution: Execution,
    start: float,
    stop: float,
    o: RunOptions,
    guard: DivergenceGuard,
    ranges: RangeMonitor,
    recorded: dict[str, list] | None = None,
) -> Coupling:
    """Initialise the FMUs and exchange the start values. What fails here is the configuration
    (parameters, start values), never the communication step: InitializationError (bad input)."""
    try:
        execution.initialize(start, stop, o.parameters)
    except FMUError as error:
        raise InitializationError(f"initialization failed: {error}") from error
    refused = [
        f"component '{i.name}': {line}"
        for i in execution.instances
        for line in dict.fromkeys(i.log)
        if line.startswith(("[ERROR]", "[FATAL]"))
    ]
    if refused:  # pythonfmu 0.7.0 cannot return fmi2Error from initialization; its FMUs log it
        raise InitializationError("an FMU refused its initialization:\n  " + "\n  ".join(refused))
    coupling = Coupling(
        execution, EXTRAPOLATIONS[o.extrapolation], guard, o.refresh_outputs, ranges, recorded
    )
    try:
        coupling.initial_exchange(start)
    except DivergenceError as error:
        raise InitializationError(
            f"at the start time, before any step: {_finding(error)}. The parameters or start values put the"
            " system outside what it describes (the communication step plays no part yet): check them"
        ) from error
    return coupling
