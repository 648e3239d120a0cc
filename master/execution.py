"""FMU instances of a system and their life cycle, through FMPy.

`Execution` owns one FMPy ``FMU2Slave`` per SSD component (instance name = component name):
it extracts the FMUs (after the safety checks of `master.safety`), instantiates them with a
logger that keeps each instance's recent log messages, applies parameters (the SSV values
first, then the caller's overrides, each converted to the type the modelDescription
declares), initialises them, steps them and always terminates and frees them (use it as a
context manager). Every FMI failure becomes an `FMUError` naming the component, the FMI
function, the status and the FMU's log.

Nothing here knows a unit or variable name: the coupling comes from the SSD only.
"""

from __future__ import annotations

import contextlib
import difflib
import shutil
import tempfile
from collections import deque
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from fmpy import calloc, extract, free, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
)

from . import safety
from .errors import FMUError, ParameterError
from .ssp import ParameterValue, System, check_system

STATUS_LABELS = ("OK", "WARNING", "DISCARD", "ERROR", "FATAL", "PENDING")


@dataclass(frozen=True)
class Variable:
    name: str
    value_reference: int
    type: str  # Real | Integer | Boolean | String | Enumeration
    causality: str
    variability: str
    unit: str | None


class Instance:
    """One instantiated FMU: the FMPy object, its variables by name and its recent log."""

    def __init__(self, name: str, fmu: FMU2Slave, variables: dict[str, Variable], log_limit: int) -> None:
        self.name = name
        self.fmu = fmu
        self.variables = variables
        self.log: deque[str] = deque(maxlen=log_limit)
        self.callbacks: fmi2CallbackFunctions | None = None  # kept referenced while the FMU lives
        self.instantiated = False
        self.failed = False  # returned fmi2Error or fmi2Fatal: no fmi2Terminate
        self.fatal = False  # returned fmi2Fatal: no further FMI call at all, not even fmi2FreeInstance

    def variable(self, name: str) -> Variable:
        variable = self.variables.get(name)
        if variable is None:
            close = difflib.get_close_matches(name, list(self.variables), n=3)
            hint = f"; did you mean {', '.join(close)}?" if close else ""
            raise ParameterError(f"component '{self.name}' has no variable '{name}'{hint}")
        return variable


def _logger_for(instance: Instance, instances: dict[str, Instance]):
    """FMI logger callback. Messages go to the instance named in the call: pythonfmu 0.7.0 may
    deliver one FMU's messages through another instance's callback (seen here), so the
    instance name, not the callback, decides."""

    def logger(_env, instance_name, status, category, message) -> None:
        name = instance_name.decode("utf-8", "replace") if instance_name else ""
        target = instances.get(name, instance)
        label = STATUS_LABELS[status] if 0 <= status < len(STATUS_LABELS) else str(status)
        text = message.decode("utf-8", "replace") if message else ""
        cat = category.decode("utf-8", "replace") if category else ""
        target.log.append(f"[{label}] {cat}: {text}" if cat else f"[{label}] {text}")

    return logger


def _convert(value: Any, variable: Variable, key: str) -> Any:
    """Convert a parameter value to the FMU variable's type, refusing lossy conversions."""
    if isinstance(value, ParameterValue):
        if value.unit is not None and variable.unit is not None and value.unit != variable.unit:
            raise ParameterError(
                f"parameter '{key}': value given in '{value.unit}' but the FMU variable is in "
                f"'{variable.unit}' (no unit conversion is done)"
            )
        if value.type not in (variable.type, "Real", "Integer") and not (
            value.type == "String" and variable.type == "String"
        ):
            raise ParameterError(f"parameter '{key}': {value.type} value for a {variable.type} variable")
        value = value.value
    try:
        if variable.type == "Real":
            if isinstance(value, (bool, str)):
                raise TypeError
            return float(value)
        if variable.type in ("Integer", "Enumeration"):
            if isinstance(value, (bool, str)) or float(value) != int(value):
                raise TypeError
            return int(value)
        if variable.type == "Boolean":
            if isinstance(value, str):
                if value.lower() not in ("true", "false", "1", "0"):
                    raise TypeError
                return value.lower() in ("true", "1")
            if value not in (0, 1):  # accepts bools and 0/1
                raise TypeError
            return bool(value)
        if variable.type == "String":
            return str(value)
    except (TypeError, ValueError, OverflowError):
        pass
    raise ParameterError(f"parameter '{key}': value {value!r} cannot be used for a {variable.type} variable")


class Execution:
    """The FMU instances of a system. Use as a context manager so they are always freed."""

    def __init__(self, system: System, work_dir: Path | None = None, log_limit: int = 200) -> None:
        self.system = system
        self.descriptions = check_system(system)
        self._own_work_dir = work_dir is None
        self.work_dir = Path(tempfile.mkdtemp(prefix="nibble-run-")) if work_dir is None else Path(work_dir)
        self.instances: list[Instance] = []
        self._by_name: dict[str, Instance] = {}
        self.time: float | None = None
        self._terminated = False
        self._log_limit = log_limit

    # --- life cycle ---------------------------------------------------------------------------

    def __enter__(self) -> Execution:
        self.instantiate()
        return self

    def __exit__(self, *_exc) -> None:
        self.close()

    def instantiate(self) -> None:
        try:
            for component in self.system.components:
                description = self.descriptions[component.name]
                fmu_path = self.system.fmu_path(component)
                safety.check_fmu_archive(fmu_path)
                unzip_dir = extract(str(fmu_path), unzipdir=str(self.work_dir / component.name))
                try:
                    fmu = FMU2Slave(
                        guid=description.guid,
                        unzipDirectory=unzip_dir,
                        modelIdentifier=description.coSimulation.modelIdentifier,
                        instanceName=component.name,
                    )
                except Exception as e:  # FMPy raises a bare Exception when the binary is missing
                    raise FMUError(component.name, f"loading the FMU's binary ({e})", 3, [], None) from e
                variables = {
                    v.name: Variable(v.name, v.valueReference, v.type, v.causality, v.variability, v.unit)
                    for v in read_model_description(unzip_dir, validate=False).modelVariables
                }
                instance = Instance(component.name, fmu, variables, self._log_limit)
                self.instances.append(instance)
                self._by_name[instance.name] = instance
                callbacks = fmi2CallbackFunctions()
                callbacks.logger = fmi2CallbackLoggerTYPE(_logger_for(instance, self._by_name))
                callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
                callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
                instance.callbacks = callbacks
                try:
                    fmu.instantiate(callbacks=callbacks, loggingOn=True)
                except Exception as e:
                    instance.failed = True
                    raise FMUError(
                        component.name, f"fmi2Instantiate ({e})", 3, list(instance.log), None
                    ) from e
                instance.instantiated = True
        except BaseException:
            self.close()
            raise

    def close(self) -> None:
        """Terminate (if initialised and healthy) and free every instance; safe to call twice."""
        for instance in self.instances:
            if not instance.instantiated or instance.fatal:
                # FMI 2.0: after fmi2Fatal no function may be called. pythonfmu 0.7.0 has
                # already released the Python slave then, and fmi2FreeInstance would release
                # it again and crash the process later; leaking the instance is the safe choice.
                continue
            if self.time is not None and not self._terminated and not instance.failed:
                with contextlib.suppress(Exception):  # freeing must go on for the other instances
                    instance.fmu.terminate()
            with contextlib.suppress(Exception):
                instance.fmu.freeInstance()
            instance.instantiated = False
        self._terminated = True
        self.instances = []
        self._by_name = {}
        if self._own_work_dir:
            shutil.rmtree(self.work_dir, ignore_errors=True)

    def _call(self, instance: Instance, function: str, call, *args, step_size: float | None = None):
        try:
            return call(*args)
        except FMICallException as e:
            if e.status >= 3:
                instance.failed = True
            if e.status >= 4:
                instance.fatal = True
            raise FMUError(instance.name, function, e.status, list(instance.log), self.time, step_size) from e

    # --- variables ----------------------------------------------------------------------------

    def instance(self, name: str) -> Instance:
        for instance in self.instances:
            if instance.name == name:
                return instance
        raise ParameterError(
            f"no component '{name}' in the system; components: {', '.join(i.name for i in self.instances)}"
        )

    def resolve(self, key: str) -> tuple[Instance, Variable]:
        """'component.variable' -> (instance, variable). The component name ends at the first dot."""
        component, dot, name = key.partition(".")
        if not dot:
            raise ParameterError(f"'{key}' must be written component.variable")
        instance = self.instance(component)
        return instance, instance.variable(name)

    _SETTERS = {
        "Real": "setReal",
        "Integer": "setInteger",
        "Enumeration": "setInteger",
        "Boolean": "setBoolean",
        "String": "setString",
    }
    _GETTERS = {
        "Real": "getReal",
        "Integer": "getInteger",
        "Enumeration": "getInteger",
        "Boolean": "getBoolean",
        "String": "getString",
    }

    def _by_type(self, variables: list[Variable]) -> list[tuple[str, list[int], list[int]]]:
        """[(FMI type, value references, positions)]; one group when all are Real (the usual case)."""
        if all(v.type == "Real" for v in variables):
            return [("Real", [v.value_reference for v in variables], list(range(len(variables))))]
        groups: dict[str, tuple[list[int], list[int]]] = {}
        for index, variable in enumerate(variables):
            vrs, positions = groups.setdefault(variable.type, ([], []))
            vrs.append(variable.value_reference)
            positions.append(index)
        return [(type_name, vrs, positions) for type_name, (vrs, positions) in groups.items()]

    def set_values(self, instance: Instance, variables: list[Variable], values: list[Any]) -> None:
        for type_name, vrs, positions in self._by_type(variables):
            setter = getattr(instance.fmu, self._SETTERS[type_name])
            vals = values if len(positions) == len(values) else [values[i] for i in positions]
            self._call(instance, f"fmi2Set{type_name}", setter, vrs, vals)

    def get_values(self, instance: Instance, variables: list[Variable]) -> list[Any]:
        groups = self._by_type(variables)
        if len(groups) == 1:  # one FMI type: the values come back in order
            type_name, vrs, _ = groups[0]
            return list(
                self._call(
                    instance, f"fmi2Get{type_name}", getattr(instance.fmu, self._GETTERS[type_name]), vrs
                )
            )
        values: list[Any] = [None] * len(variables)
        for type_name, vrs, positions in groups:
            getter = getattr(instance.fmu, self._GETTERS[type_name])
            for position, value in zip(
                positions, self._call(instance, f"fmi2Get{type_name}", getter, vrs), strict=True
            ):
                values[position] = value
        return values

    def apply_parameters(self, values: Mapping[str, Any]) -> None:
        """Set 'component.variable' -> value (parameters or input start values), typed by the FMU."""
        pending: dict[str, tuple[Instance, list[Variable], list[Any]]] = {}
        for key, value in values.items():
            instance, variable = self.resolve(key)
            if variable.causality not in ("parameter", "input"):
                raise ParameterError(
                    f"'{key}' is a variable of causality '{variable.causality}'; "
                    "only parameters and inputs can be set"
                )
            if variable.variability == "constant":
                raise ParameterError(f"'{key}' is a constant and cannot be set")
            entry = pending.setdefault(instance.name, (instance, [], []))
            entry[1].append(variable)
            entry[2].append(_convert(value, variable, key))
        for instance, variables, converted in pending.values():
            self.set_values(instance, variables, converted)

    # --- simulation ---------------------------------------------------------------------------

    def initialize(
        self, start_time: float, stop_time: float | None, parameters: Mapping[str, Any] | None = None
    ) -> None:
        """Apply SSV values then `parameters`, and run the FMI 2.0 initialisation of all instances."""
        merged: dict[str, Any] = dict(self.system.parameters)
        merged.update(parameters or {})
        self.apply_parameters(merged)
        self.time = start_time
        for instance in self.instances:
            self._call(
                instance, "fmi2SetupExperiment", instance.fmu.setupExperiment, None, start_time, stop_time
            )
            self._call(instance, "fmi2EnterInitializationMode", instance.fmu.enterInitializationMode)
        for instance in self.instances:
            self._call(instance, "fmi2ExitInitializationMode", instance.fmu.exitInitializationMode)

    def do_step(self, instance: Instance, time: float, step: float, rollback_possible: bool = False) -> None:
        self.time = time
        self._call(
            instance, "fmi2DoStep", instance.fmu.doStep, time, step, not rollback_possible, step_size=step
        )

    def get_state(self, instance: Instance):
        return self._call(instance, "fmi2GetFMUstate", instance.fmu.getFMUstate)

    def set_state(self, instance: Instance, state) -> None:
        self._call(instance, "fmi2SetFMUstate", instance.fmu.setFMUstate, state)

    def free_state(self, instance: Instance, state) -> None:
        self._call(instance, "fmi2FreeFMUstate", instance.fmu.freeFMUstate, state)
