"""Exceptions of the co-simulation master. Every message names what failed and where."""

from __future__ import annotations


class MasterError(Exception):
    """Base class of all errors raised by the master."""


class UnsafeInputError(MasterError):
    """An archive or XML file was refused because reading it could harm the machine
    (path traversal, absolute member paths, zip bombs, DTD/entity declarations)."""


class SystemStructureError(MasterError):
    """The SSP/SSD is malformed, inconsistent with itself, or with the FMUs it references."""


class ParameterError(MasterError):
    """A parameter value names no variable, has the wrong type, or cannot be set."""


class InitializationError(ParameterError):
    """The FMUs refused the parameters or start values while initialising (or the values at the
    start time are already far outside their physical range): bad input, not a failed run."""


class SimulationError(MasterError):
    """A run stopped before its stop time. `partial_result` holds what was computed;
    `run_status` is the run status it ends with (``failed``, ``diverged`` or ``interrupted``)."""

    run_status = "failed"

    def __init__(self, message: str) -> None:
        super().__init__(message)
        self.partial_result = None


class DivergenceError(SimulationError):
    """An exchanged value became non-finite, exploded or left its physical range far behind."""

    run_status = "diverged"


class RunInterruptedError(SimulationError):
    """The run was asked to stop (Ctrl-C, SIGTERM); `signal_name` says by what."""

    run_status = "interrupted"

    def __init__(self, signal_name: str) -> None:
        super().__init__(f"interrupted by {signal_name}")
        self.signal_name = signal_name


#: The words of a unit of this project that refuses a step which would take a state or an output
#: outside its physical range (docs/CONTRACT.md, "Physical ranges"): both are in its log line.
RANGE_EXIT = ("the step would take", "outside its physical range")


class FMUError(SimulationError):
    """An FMU returned fmi2Discard, fmi2Error or fmi2Fatal.

    `component` is the SSD component name, `function` the FMI function, `status` the FMI
    status code and `log` the FMU's recent log messages.
    """

    def __init__(
        self,
        component: str,
        function: str,
        status: int,
        log: list[str],
        time: float | None,
        step_size: float | None = None,
    ) -> None:
        labels = ["ok", "warning", "discard", "error", "fatal", "pending"]
        label = labels[status] if 0 <= status < len(labels) else f"illegal status {status}"
        where = f" at t = {time:.9g} s" if time is not None else ""
        outcome = f"returned fmi2{label.capitalize()}" if function.startswith("fmi2") else "failed"
        message = f"component '{component}': {function} {outcome}{where}"
        if log:
            message += "\nFMU log:\n  " + "\n  ".join(dict.fromkeys(log))  # each line once
        else:
            message += " (the FMU logged nothing)"
        invalid_value = any("is invalid: it must be" in line for line in log)
        # A unit refuses a step that would take a state or an output outside its physical range:
        # in a coupled run that is the divergence the master's own range check names.
        left_range = function == "fmi2DoStep" and any(all(w in line for w in RANGE_EXIT) for line in log)
        if left_range:
            self.run_status = "diverged"
            message += "\nThe run has diverged: a unit's state would leave its physical range."
        if function == "fmi2DoStep" and status == 2 and step_size is not None and not invalid_value:
            # A unit that cannot complete a step (Newton failure, non-finite state) under
            # co-simulation is most often fed by a coupling that went unstable at this step.
            message += (
                f"\nA refused step usually means the coupling is unstable at the communication step"
                f" {step_size:g} s: try a smaller step (e.g. {step_size / 4:g} s)."
            )
        super().__init__(message)
        self.step_size = step_size
        self.component = component
        self.function = function
        self.status = status
        self.log = log
        self.time = time
