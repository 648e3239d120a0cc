"""What the FMI adapter (`slave.UnitSlave`) checks before a step and before restoring a state, in
the words and the order of the native runtime (fmus/common/native/nibble_instance.c,
nibble_fmustate.c), so that both builds refuse the same calls with the same messages."""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

from .errors import InvalidValueError, StepFailedError
from .unit import UnitModel
from .variables import check_ranges


def check_step(
    model: type[UnitModel], reached: float, current_time: float, step_size: float, max_substep: float | None
) -> None:
    """A step the instance at time ``reached`` may take: at most MAX_COMMUNICATION_STEP long, from a
    finite time not before ``reached`` (a host's rounding of its own time is no step back), and
    needing at most MAX_SUBSTEPS substeps of ``max_substep`` (so the host's wait is bounded)."""
    if not (math.isfinite(step_size) and 0.0 < step_size <= model.MAX_COMMUNICATION_STEP):
        limit = f"a finite number > 0 s and <= {model.MAX_COMMUNICATION_STEP:g} s"
        raise InvalidValueError("communicationStepSize", step_size, limit)
    if not math.isfinite(current_time):
        raise InvalidValueError("currentCommunicationPoint", current_time, "a finite number")
    if current_time < reached - 1e-9 * max(1.0, abs(reached)):
        limit = f">= {reached!r} s, the time the instance has reached (a step cannot start before it)"
        raise InvalidValueError("currentCommunicationPoint", current_time, limit)
    if max_substep is not None:
        count = math.ceil(step_size / max_substep - 1e-9)  # as integrate.advance splits the step
        if count > model.MAX_SUBSTEPS:
            raise StepFailedError(
                f"a communication step of {step_size:g} s needs {count} substeps of max_substep ="
                f" {max_substep:g} s, more than the {model.MAX_SUBSTEPS} one step may take: use a shorter"
                " step or a larger max_substep"
            )


def check_restored(model: type[UnitModel], state: Mapping[str, Any]) -> None:
    """Raise naming the first value of a (deserialised) state that no instance can hold: a number
    that is not finite (pythonfmu's JSON reads NaN and Infinity back as numbers), a state, input or
    output outside its physical range."""
    time = float(state["time"])
    if not math.isfinite(time):
        raise InvalidValueError("time", time, "a finite number")
    x = [float(v) for v in state["x"]]
    if len(x) != len(model.STATES):
        raise InvalidValueError("x", len(x), f"{len(model.STATES)} state values")
    inputs = [float(state["inputs"][s.name]) for s in model.INPUTS]
    outputs = [float(state["outputs"][s.name]) for s in model.OUTPUTS]
    groups = ((model.STATES, x), (model.INPUTS, inputs), (model.OUTPUTS, outputs))
    for signals, values in groups:
        for s, value in zip(signals, values, strict=True):
            if not math.isfinite(value):
                raise InvalidValueError(s.name, value, "a finite number")
    for p in model.PARAMETERS:
        value = state["parameters"][p.name]
        if p.kind is float and not math.isfinite(float(value)):
            raise InvalidValueError(p.name, float(value), "a finite number")
    for signals, values in groups:
        check_ranges(signals, values, in_step=False)
