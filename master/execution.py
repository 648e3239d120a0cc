"""The one FMU host of the project: load, instantiate, call and free FMUs through FMPy.

`Instance` is one instantiated FMU: extracted after the safety checks of `master.safety`,
instantiated with a logger that keeps its recent log messages, with typed name-based
`set`/`get` and one `call` through which every FMI function goes. Every FMI failure becomes an
`FMUError` naming the instance, the function, the status and the FMU's log. An optional
`CallHook` sees each call's function name and wall time (the benchmarks time FMI calls with it).

`open_fmu` is a stand-alone instance (a unit test, a unit benchmark); `Execution` owns one
instance per SSD component (instance name = component name), applies parameters (the SSV
values first, then the caller's overrides, each converted to the type the modelDescription
declares), initialises them and always terminates and frees them (use both as context
managers). Nothing here knows a unit or variable name: the coupling comes from the SSD only.
"""

from __future__ import annotations

import contextlib
import difflib
import shutil
import tempfile
import time
from collections import deque
from collections.abc import Callable, Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

from fmpy import calloc, extract, free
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
from .ports import Calls, Port
from .ssp import System
from .ssp_check import check_system
from .variables import Variable, convert, variables_of

STATUS_LABELS = ("OK", "WARNING", "DISCARD", "ERROR", "FATAL", "PENDING")

#: Sees every FMI call: ``hook(function name, wall seconds)``.
CallHook = Callable[[str, float], None]


class Instance:
    """One instantiated FMU: the FMPy object, its variables by name, its recent log, its calls."""

    def __init__(
        self,
        name: str,
        fmu: FMU2Slave,
        description: Any,
        log_limit: int,
        call_hook: CallHook | None = None,
    ) -> None:
        self.name = name
        self.fmu = fmu
        self.description = description
        self.variables = variables_of(description)
        self.log: deque[str] = deque(maxlen=log_limit)
        self.call_hook = call_hook
        self.callbacks: fmi2CallbackFunctions | None = None  # kept referenced while the FMU lives
        self.instantiated = False
        self.initialized = False
        self.failed = False  # returned fmi2Error or fmi2Fatal: no fmi2Terminate
        self.fatal = False  # returned fmi2Fatal: no further FMI call at all, not even fmi2FreeInstance
        self.time: float | None = None
        self.calls: Calls | None = None  # the FMU's C functions, once instantiated

    def bind(self) -> None:
        """After fmi2Instantiate: prepare the direct calls of the stepping loop (master.ports)."""
        self.calls = Calls(self)

    def variable(self, name: str) -> Variable:
        variable = self.variables.get(name)
        if variable is None:
            close = difflib.get_close_matches(name, list(self.variables), n=3)
            hint = f"; did you mean {', '.join(close)}?" if close else ""
            raise ParameterError(f"component '{self.name}' has no variable '{name}'{hint}")
        return variable

    # --- calls ----------------------------------------------------------------------------------

    def call(self, function: str, method: Callable, *args: Any, step_size: float | None = None) -> Any:
        """Call an FMI function; a failure becomes an FMUError with the FMU's log."""
        hook = self.call_hook
        start = time.perf_counter() if hook is not None else 0.0
        try:
            return method(*args)
        except FMICallException as e:
            if e.status >= 3:
                self.failed = True
            if e.status >= 4:
                self.fatal = True
            raise FMUError(self.name, function, e.status, list(self.log), self.time, step_size) from e
        finally:
            if hook is not None:
                hook(function, time.perf_counter() - start)

    def fail(self, function: str, status: int, step_size: float | None = None) -> None:
        """Raise the FMUError of an FMI call that returned ``status`` (> fmi2Warning)."""
        if status >= 3:
            self.failed = True
        if status >= 4:
            self.fatal = True
        raise FMUError(self.name, function, status, list(self.log), self.time, step_size)

    def port(self, variables: Sequence[Variable]) -> Port:
        """A prepared read/write handle on a fixed list of variables (see master.ports)."""
        if self.calls is None:
            raise FMUError(self.name, "an FMI call before fmi2Instantiate", 3, [], None)
        return Port(self.calls, variables)

    def set_values(self, variables: Sequence[Variable], values: Sequence[Any]) -> None:
        self.port(variables).set(values)

    def get_values(self, variables: Sequence[Variable]) -> list[Any]:
        return self.port(variables).get()

    def set(self, values: Mapping[str, Any], check: bool = True) -> None:
        """Set variables by name, each converted to the type its declaration has and checked
        against its declared range (``check=False`` passes values to the FMU as they are, to
        test the FMU's own checks)."""
        variables = [self.variable(name) for name in values]
        if check:
            self.set_values(variables, [convert(values[v.name], v, v.name) for v in variables])
        else:
            self.set_values(variables, [values[v.name] for v in variables])

    def get(self, names: Sequence[str]) -> list[Any]:
        return self.get_values([self.variable(n) for n in names])

    def setup(self, start_time: float, stop_time: float | None) -> None:
        """fmi2SetupExperiment and fmi2EnterInitializationMode."""
        self.time = start_time
        self.call("fmi2SetupExperiment", self.fmu.setupExperiment, None, start_time, stop_time)
        self.call("fmi2EnterInitializationMode", self.fmu.enterInitializationMode)

    def exit_initialization(self) -> None:
        self.call("fmi2ExitInitializationMode", self.fmu.exitInitializationMode)
        self.initialized = True

    def initialize(
        self,
        start_time: float,
        stop_time: float | None,
        values: Mapping[str, Any] | None = None,
        check: bool = True,
    ) -> None:
        """Stand-alone initialisation: setup, set ``values`` in initialization mode (see `set`
        for ``check``), exit it."""
        self.setup(start_time, stop_time)
        self.set(values or {}, check)
        self.exit_initialization()

    def do_step(self, time: float, step: float, rollback_possible: bool = False) -> None:
        """fmi2DoStep; ``rollback_possible``: a saved state may still be restored (see `get_state`)."""
        self.calls.do_step(time, step, rollback_possible)

    def get_state(self) -> Any:
        return self.call("fmi2GetFMUstate", self.fmu.getFMUstate)

    def set_state(self, state: Any) -> None:
        self.call("fmi2SetFMUstate", self.fmu.setFMUstate, state)

    def free_state(self, state: Any) -> None:
        """fmi2FreeFMUstate, unless the instance has failed or is freed (no call is safe then)."""
        if self.instantiated and not self.failed:
            self.call("fmi2FreeFMUstate", self.fmu.freeFMUstate, state)

    def release(self) -> None:
        """Terminate (if initialised and healthy) and free; safe to call twice."""
        if not self.instantiated or self.fatal:
            # FMI 2.0: after fmi2Fatal no function may be called. pythonfmu 0.7.0 has already
            # released the Python slave then, and fmi2FreeInstance would release it again and
            # crash the process later; leaking the instance is the safe choice.
            return
        if self.initialized and not self.failed:
            with contextlib.suppress(Exception):  # freeing must go on
                self.fmu.terminate()
        with contextlib.suppress(Exception):
            self.fmu.freeInstance()
        self.instantiated = False


def _logger_for(instance: Instance, instances: dict[str, Instance]):
    """FMI logger callback. Messages go to the instance named in the call: pythonfmu 0.7.0 may
    deliver one FMU's messages through another instance's callback (seen here), so the
    instance name, not the callback, decides."""

    def logger(_env, instance_name, status, category, message) -> None:
        name = instance_name.decode("utf-8", "replace") if instance_name else ""
        target = instances.get(name, instance)
        label = STATUS_LABELS[status] if 0 <= status < len(STATUS_LABELS) else str(status)
        # The message is a printf format (FMI 2.0, 2.1.5) that FMUs pass without arguments: its
        # '%%' prints as '%' (an FMU escapes the '%' of an instance name so).
        text = message.decode("utf-8", "replace").replace("%%", "%") if message else ""
        cat = category.decode("utf-8", "replace") if category else ""
        target.log.append(f"[{label}] {cat}: {text}" if cat else f"[{label}] {text}")

    return logger


def _needed_to_run(member: str) -> bool:
    return not member.startswith(("sources/", "documentation/"))


def instantiate(
    fmu_path: Path,
    name: str,
    unzip_dir: Path,
    description: Any | None = None,
    log_limit: int = 200,
    call_hook: CallHook | None = None,
    log_router: Mapping[str, Instance] | None = None,
) -> Instance:
    """Check, extract, load and instantiate one FMU (``name`` is its instance name).

    ``log_router`` maps instance names to instances: pythonfmu 0.7.0 may deliver one FMU's log
    messages through another instance's callback, so the name in the call decides where a
    message goes."""
    safety.check_fmu_archive(fmu_path)
    if description is None:
        description = safety.read_model_description(fmu_path)
    # sources/ and documentation/ are not needed to run the binary (a native FMU ships its C)
    extracted = extract(str(fmu_path), unzipdir=str(unzip_dir), include=_needed_to_run)
    try:
        fmu = FMU2Slave(
            guid=description.guid,
            unzipDirectory=extracted,
            modelIdentifier=description.coSimulation.modelIdentifier,
            instanceName=name,
        )
    except Exception as e:  # FMPy raises a bare Exception when the binary is missing
        raise FMUError(name, f"loading the FMU's binary ({e})", 3, [], None) from e
    instance = Instance(name, fmu, description, log_limit, call_hook)
    callbacks = fmi2CallbackFunctions()
    callbacks.logger = fmi2CallbackLoggerTYPE(_logger_for(instance, log_router or {}))
    callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    instance.callbacks = callbacks
    try:
        fmu.instantiate(callbacks=callbacks, loggingOn=True)
    except Exception as e:
        instance.failed = True
        raise FMUError(name, f"fmi2Instantiate ({e})", 3, list(instance.log), None) from e
    instance.instantiated = True
    instance.bind()
    return instance


@contextlib.contextmanager
def open_fmu(
    fmu_path: Path | str, name: str = "instance", log_limit: int = 1000, call_hook: CallHook | None = None
) -> Iterator[Instance]:
    """A stand-alone instance of one FMU, released and its extraction folder removed at the end."""
    work = Path(tempfile.mkdtemp(prefix="nibble-fmu-"))
    instance = None
    try:
        instance = instantiate(Path(fmu_path), name, work / "fmu", log_limit=log_limit, call_hook=call_hook)
        yield instance
    finally:
        if instance is not None:
            instance.release()
        shutil.rmtree(work, ignore_errors=True)


class Execution:
    """The FMU instances of a system. Use as a context manager so they are always freed."""

    def __init__(
        self,
        system: System,
        work_dir: Path | None = None,
        log_limit: int = 200,
        call_hook: CallHook | None = None,
    ) -> None:
        self.system = system
        self.descriptions = check_system(system)
        self._own_work_dir = work_dir is None
        self.work_dir = Path(tempfile.mkdtemp(prefix="nibble-run-")) if work_dir is None else Path(work_dir)
        self.instances: list[Instance] = []
        self._by_name: dict[str, Instance] = {}
        self._log_limit = log_limit
        self.call_hook = call_hook

    # --- life cycle ---------------------------------------------------------------------------

    def __enter__(self) -> Execution:
        self.instantiate()
        return self

    def __exit__(self, *_exc) -> None:
        self.close()

    def instantiate(self) -> None:
        try:
            for index, component in enumerate(self.system.components):
                instance = instantiate(
                    self.system.fmu_path(component),
                    component.name,
                    self.work_dir / f"component-{index}",  # never a path made of what the SSD says
                    self.descriptions[component.name],
                    self._log_limit,
                    self.call_hook,
                    self._by_name,
                )
                self.instances.append(instance)
                self._by_name[instance.name] = instance
        except BaseException:
            self.close()
            raise

    def close(self) -> None:
        """Terminate (if initialised and healthy) and free every instance; safe to call twice."""
        for instance in self.instances:
            instance.release()
        self.instances = []
        self._by_name = {}
        if self._own_work_dir:
            shutil.rmtree(self.work_dir, ignore_errors=True)

    # --- variables ----------------------------------------------------------------------------

    def instance(self, name: str) -> Instance:
        instance = self._by_name.get(name)
        if instance is None:
            names = ", ".join(i.name for i in self.instances)
            raise ParameterError(f"no component '{name}' in the system; components: {names}")
        return instance

    def resolve(self, key: str) -> tuple[Instance, Variable]:
        """'component.variable' -> (instance, variable). The component name ends at the first dot."""
        component, dot, name = key.partition(".")
        if not dot:
            raise ParameterError(f"'{key}' must be written component.variable")
        instance = self.instance(component)
        return instance, instance.variable(name)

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
            entry[2].append(convert(value, variable, key))
        for instance, variables, converted in pending.values():
            instance.set_values(variables, converted)

    # --- simulation ---------------------------------------------------------------------------

    def initialize(
        self, start_time: float, stop_time: float | None, parameters: Mapping[str, Any] | None = None
    ) -> None:
        """Apply SSV values then `parameters`, and run the FMI 2.0 initialisation of all instances."""
        merged: dict[str, Any] = dict(self.system.parameters)
        merged.update(parameters or {})
        self.apply_parameters(merged)
        for instance in self.instances:
            instance.setup(start_time, stop_time)
        for instance in self.instances:
            instance.exit_initialization()
