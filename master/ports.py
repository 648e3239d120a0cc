"""Direct FMI calls for the stepping loop: prepared value-reference and value arrays.

FMPy's ``FMU2Slave.getReal(vr)`` builds two ctypes arrays per call and goes through a function
whose ``argtypes`` make ctypes convert every argument again; for a fast FMU that costs several
times the call itself. A `Port` is a fixed list of variables of one instance whose value
references and value buffer are built once: ``get()`` and ``set(values)`` are one call of the
FMU's C function per FMI type, with arguments already in their C form. `Calls` holds the
instance's C functions (without ``argtypes``, restype ``fmi2Status``); a call hook
(``master.execution.CallHook``) wraps each of them, so it still sees every call with its wall
time. A status above fmi2Warning becomes the instance's `FMUError`, as through FMPy.

This module and `master.plan` are the only places that pass ctypes values: everything above
them (the coupling algorithms) works with plain floats.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from ctypes import Array, c_double, c_int, c_size_t, c_uint, c_void_p
from dataclasses import dataclass
from typing import Any, Protocol

from .variables import Variable, by_type

#: FMI type -> (C value type, getter, setter). fmi2Boolean is an int; Enumerations are Integers.
C_TYPES = {
    "Real": (c_double, "fmi2GetReal", "fmi2SetReal"),
    "Integer": (c_int, "fmi2GetInteger", "fmi2SetInteger"),
    "Enumeration": (c_int, "fmi2GetInteger", "fmi2SetInteger"),
    "Boolean": (c_int, "fmi2GetBoolean", "fmi2SetBoolean"),
}
FMI2_TRUE, FMI2_FALSE = c_int(1), c_int(0)


class Host(Protocol):
    """What `Calls` needs of an instantiated FMU (``master.execution.Instance``)."""

    fmu: Any  # the FMPy FMU2Slave
    call_hook: Callable[[str, float], None] | None
    time: float | None

    def fail(self, function: str, status: int, step_size: float | None = None) -> None: ...

    def call(self, function: str, method: Callable, *args: Any, step_size: float | None = None) -> Any: ...


def _timed(function: Callable[..., int], name: str, hook: Callable[[str, float], None]) -> Callable[..., int]:
    clock = time.perf_counter

    def timed(*args: Any) -> int:
        start = clock()
        try:
            return function(*args)
        finally:
            hook(name, clock() - start)

    return timed


class Calls:
    """The C functions of one instantiated FMU, called without FMPy's argument conversion."""

    def __init__(self, host: Host) -> None:
        self.host = host
        self.component = c_void_p(host.fmu.component)
        self._dll = host.fmu.dll
        self._hook = host.call_hook
        self._functions: dict[str, Callable[..., int]] = {}

    def function(self, name: str) -> Callable[..., int]:
        """The FMU's ``name`` (a new function object, so FMPy's argtypes do not apply)."""
        function = self._functions.get(name)
        if function is None:
            raw = self._dll[name]  # CDLL.__getitem__ makes a new function pointer each time
            raw.restype = c_int
            function = raw if self._hook is None else _timed(raw, name, self._hook)
            self._functions[name] = function
        return function

    def fail(self, function: str, status: int, step_size: float | None = None) -> None:
        self.host.fail(function, status, step_size)

    def do_step(self, time: float, step: float, rollback_possible: bool = False) -> None:
        """fmi2DoStep from ``time`` over ``step`` [s]; ``rollback_possible``: the master may still
        restore an earlier state (noSetFMUStatePriorToCurrentPoint false)."""
        self.host.time = time
        flag = FMI2_FALSE if rollback_possible else FMI2_TRUE
        status = self.function("fmi2DoStep")(self.component, c_double(time), c_double(step), flag)
        if status > 1:
            self.host.fail("fmi2DoStep", status, step)

    def strings(self, variables: Sequence[Variable], values: Sequence[Any] | None = None) -> list[Any] | None:
        """fmi2GetString (``values`` None) or fmi2SetString through FMPy."""
        host, vrs = self.host, [v.value_reference for v in variables]
        if values is None:
            return list(host.call("fmi2GetString", host.fmu.getString, vrs))
        host.call("fmi2SetString", host.fmu.setString, vrs, list(values))
        return None


@dataclass(frozen=True)
class PreparedCall:
    """The get and set of a port whose variables share one (non-String) FMI type, with their C
    arguments built once: ``get(component, refs, count, buffer)`` fills `buffer`."""

    get: Callable[..., int]
    set: Callable[..., int]
    component: c_void_p
    refs: Array  # value references
    count: c_size_t
    buffer: Array  # the values, as the FMU last gave or took them
    getter: str  # function names, for the error of a failed call
    setter: str
    code: str  # struct format letter of one value ("d" for Reals)


class Port:
    """A fixed list of variables of one instance, read and written in one call per FMI type.

    Values come back as a list in the order of the variables (floats for Reals, ints for
    Integers and Booleans, as FMPy returns them); ``set`` takes any sequence of that length.
    String variables go through FMPy's own calls (no unit here has one). When the variables
    are all of one (non-String) type, `prepared` is that one `PreparedCall`, for the stepping
    loop's code that calls it directly (`master.plan`)."""

    def __init__(self, calls: Calls, variables: Sequence[Variable]) -> None:
        self.calls = calls
        self.variables = list(variables)
        self.size = len(self.variables)
        self._groups = []
        for type_name, vrs, positions in by_type(self.variables):
            if type_name == "String":
                self._groups.append((None, None, None, "fmi2GetString", "fmi2SetString", positions))
                continue
            c_type, getter, setter = C_TYPES[type_name]
            refs, buffer = (c_uint * len(vrs))(*vrs), (c_type * len(vrs))()
            self._groups.append((refs, buffer, c_size_t(len(vrs)), getter, setter, positions))
        self.prepared: PreparedCall | None = None
        if self.size == 0:
            self.get = list  # type: ignore[method-assign]  # nothing to call
            self.set = _ignore  # type: ignore[method-assign]
        elif len(self._groups) == 1 and self._groups[0][0] is not None:
            refs, buffer, count, getter, setter, _ = self._groups[0]
            one = PreparedCall(
                calls.function(getter), calls.function(setter), calls.component, refs, count, buffer,
                getter, setter, buffer._type_._type_,
            )  # fmt: skip
            self.prepared = one
            get, put, component, fail = one.get, one.set, one.component, calls.fail

            def get_values() -> list:
                status = get(component, refs, count, buffer)
                if status > 1:
                    fail(getter, status)
                return buffer[:]

            def set_values(values: Sequence[Any]) -> None:
                buffer[:] = values
                status = put(component, refs, count, buffer)
                if status > 1:
                    fail(setter, status)

            self.get = get_values  # type: ignore[method-assign]
            self.set = set_values  # type: ignore[method-assign]

    def get(self) -> list:
        values: list[Any] = [None] * self.size
        for refs, buffer, count, getter, _setter, positions in self._groups:
            if refs is None:
                got = self.calls.strings([self.variables[i] for i in positions]) or []
            else:
                status = self.calls.function(getter)(self.calls.component, refs, count, buffer)
                if status > 1:
                    self.calls.fail(getter, status)
                got = buffer[:]
            for position, value in zip(positions, got, strict=True):
                values[position] = value
        return values

    def set(self, values: Sequence[Any]) -> None:
        for refs, buffer, count, _getter, setter, positions in self._groups:
            if refs is None:
                variables = [self.variables[i] for i in positions]
                self.calls.strings(variables, [values[i] for i in positions])
                continue
            buffer[:] = [values[i] for i in positions]
            status = self.calls.function(setter)(self.calls.component, refs, count, buffer)
            if status > 1:
                self.calls.fail(setter, status)


def _ignore(_values: Sequence[Any]) -> None:
    return None
