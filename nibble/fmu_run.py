"""Run one FMU stand-alone through FMPy with inputs given as a function of time.

Used by the unit tests (which must exercise the built FMU, not only the Python class), the
unit studies and the benchmarks. Inputs are set before each ``fmi2DoStep`` and held over it,
as an FMI 2.0 CS master does.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import sys
import tempfile
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import NoReturn

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

InputFunction = Callable[[float], Mapping[str, float]]


@dataclass
class FmuLog:
    """Messages an FMU logged, kept so that a failure can say what the FMU said."""

    messages: list[str] = field(default_factory=list)

    def __call__(
        self, component: object, instance: bytes, status: int, category: bytes, message: bytes
    ) -> None:
        self.messages.append(message.decode(errors="replace"))


class LoadedFmu:
    """An instantiated FMU2 co-simulation slave with name-based access to its variables.

    Use as a context manager so the instance is freed and the unpacked FMU removed.
    """

    def __init__(self, fmu_path: str | Path, instance_name: str = "instance") -> None:
        self.path = Path(fmu_path)
        self.model_description = read_model_description(str(self.path))
        self.variables = {v.name: v for v in self.model_description.modelVariables}
        self._unzip_dir = extract(str(self.path), unzipdir=tempfile.mkdtemp(prefix="nibble_fmu_"))
        self.log = FmuLog()
        self.slave = FMU2Slave(
            guid=self.model_description.guid,
            unzipDirectory=self._unzip_dir,
            modelIdentifier=self.model_description.coSimulation.modelIdentifier,
            instanceName=instance_name,
        )
        self.slave.instantiate(loggingOn=True, callbacks=None)
        self.slave.setDebugLogging(True, [])
        self._install_logger()

    def _install_logger(self) -> None:
        # FMPy's default logger prints; keep the messages so errors can be reported with them.
        from fmpy.fmi2 import fmi2CallbackLoggerTYPE

        self._logger_ref = fmi2CallbackLoggerTYPE(self.log)
        self.slave.callbacks.logger = self._logger_ref

    def vr(self, name: str) -> int:
        try:
            return self.variables[name].valueReference
        except KeyError:
            raise KeyError(f"{self.path.name} has no variable {name!r}") from None

    def set(self, values: Mapping[str, float | int | bool]) -> None:
        """Set variables by name, each with the FMI type its declaration has."""
        for name, value in values.items():
            variable = self.variables.get(name)
            if variable is None:
                raise KeyError(f"{self.path.name} has no variable {name!r}")
            if variable.type == "Real":
                self.slave.setReal([variable.valueReference], [float(value)])
            elif variable.type in ("Integer", "Enumeration"):
                self.slave.setInteger([variable.valueReference], [int(value)])
            elif variable.type == "Boolean":
                self.slave.setBoolean([variable.valueReference], [bool(value)])
            else:
                raise TypeError(f"{name}: unsupported type {variable.type}")

    def get(self, names: Iterable[str]) -> list[float]:
        return self.slave.getReal([self.vr(n) for n in names])

    def initialize(
        self, start_time: float, stop_time: float, values: Mapping[str, float] | None = None
    ) -> None:
        self.slave.setupExperiment(startTime=start_time, stopTime=stop_time)
        self.slave.enterInitializationMode()
        self.set(values or {})
        self.slave.exitInitializationMode()

    def close(self) -> None:
        with contextlib.suppress(Exception):  # a failed instance may refuse terminate; still free it
            self.slave.terminate()
        self.slave.freeInstance()
        shutil.rmtree(self._unzip_dir, ignore_errors=True)

    def __enter__(self) -> LoadedFmu:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def simulate_fmu(
    fmu_path: str | Path,
    stop_time: float,
    step: float,
    parameters: Mapping[str, float | int | bool] | None = None,
    inputs: InputFunction | None = None,
    outputs: Iterable[str] | None = None,
    start_time: float = 0.0,
) -> dict[str, np.ndarray]:
    """Simulate an FMU with a fixed communication step; returns ``time`` and each output.

    ``parameters`` are set in initialization mode, ``inputs(t)`` before every step (and at the
    start time, before initialization ends). ``outputs`` defaults to every output variable.
    """
    with LoadedFmu(fmu_path) as fmu:
        if outputs is None:
            outputs = [v.name for v in fmu.model_description.modelVariables if v.causality == "output"]
        outputs = list(outputs)
        n_steps = int(round((stop_time - start_time) / step))
        values = dict(parameters or {})
        if inputs is not None:
            values.update(inputs(start_time))
        fmu.initialize(start_time, stop_time, values)
        output_vrs = [fmu.vr(n) for n in outputs]
        input_names = list(inputs(start_time)) if inputs is not None else []
        input_vrs = [fmu.vr(n) for n in input_names]
        rows = np.empty((n_steps + 1, len(outputs)))
        rows[0] = fmu.slave.getReal(output_vrs)
        time = start_time + step * np.arange(n_steps + 1)
        for i in range(n_steps):
            t = float(time[i])
            if inputs is not None:
                u = inputs(t)
                fmu.slave.setReal(input_vrs, [float(u[n]) for n in input_names])
            fmu.slave.doStep(currentCommunicationPoint=t, communicationStepSize=step)
            rows[i + 1] = fmu.slave.getReal(output_vrs)
    result = {"time": time}
    result.update({name: rows[:, j] for j, name in enumerate(outputs)})
    return result


def pythonfmu_loaded() -> bool:
    """Whether an FMU binary is mapped into this process (Linux: /proc/self/maps)."""
    try:
        with open("/proc/self/maps") as maps:
            return any("/binaries/linux64/" in line for line in maps)
    except OSError:
        return False


def exit_process(code: int) -> NoReturn:
    """End the process with ``code``, skipping interpreter teardown once an FMU was loaded.

    pythonfmu 0.7.0's binary keeps a static shared pointer to its Python state that the exit
    handlers destroy before the library's own destructor uses it: a use-after-free at exit
    that sometimes aborts a process whose work is complete ("corrupted double-linked list",
    exit status 134). Everything this project writes is written atomically before it exits,
    so skipping the teardown loses nothing.
    """
    sys.stdout.flush()
    sys.stderr.flush()
    if pythonfmu_loaded():
        os._exit(code)
    sys.exit(code)
