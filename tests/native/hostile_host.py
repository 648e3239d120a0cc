"""A hostile or careless FMI host, run as a child process so that a crash of the FMU fails a test
instead of killing pytest: ``python hostile_host.py <scenario> <fmu> [instance name]``.

Each scenario drives one FMU through FMPy's own objects (``FMU2Slave`` with FMPy's default
callbacks: its C logger proxy formats every message as a printf format, as many C hosts do),
prints one JSON line of what it saw and exits 0. A segfault shows as a negative return code.
"""

from __future__ import annotations

import ctypes
import json
import locale
import math
import shutil
import sys
import tempfile

from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave


def _slave(fmu: str, name: str) -> tuple[FMU2Slave, object, str]:
    description = read_model_description(fmu)
    unzipped = extract(fmu, unzipdir=tempfile.mkdtemp(prefix="nibble-hostile-"))
    slave = FMU2Slave(
        guid=description.guid,
        unzipDirectory=unzipped,
        modelIdentifier=description.coSimulation.modelIdentifier,
        instanceName=name,
    )
    return slave, description, unzipped


def _inputs(description) -> dict[str, object]:
    return {v.name: v for v in description.modelVariables if v.causality == "input"}


def _status(call, *args) -> int:
    """The fmi2Status of a call of FMPy's C function wrapper (which raises above fmi2Warning)."""
    try:
        return int(call(*args))
    except FMICallException as error:
        return int(error.status)


def logged_refusal(fmu: str, name: str) -> dict[str, object]:
    """Instantiate with logging on and make the FMU refuse a step with a message (a NaN input)."""
    slave, description, unzipped = _slave(fmu, name)
    slave.instantiate(loggingOn=True)  # FMPy's default callbacks, with its C logger proxy
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    first = next(iter(_inputs(description).values()))
    slave.setReal([first.valueReference], [math.nan])
    status = _status(slave.fmi2DoStep, slave.component, 0.0, 1e-3, 1)
    slave.terminate()
    slave.freeInstance()
    shutil.rmtree(unzipped, ignore_errors=True)
    return {"doStep": status}


def null_arguments(fmu: str, name: str) -> dict[str, object]:
    """NULL arrays with a nonzero length, in every get/set and in fmi2SetDebugLogging."""
    slave, description, unzipped = _slave(fmu, name)
    slave.instantiate(loggingOn=True)
    c = slave.component
    seen: dict[str, object] = {}
    seen["fmi2SetDebugLogging"] = _status(slave.fmi2SetDebugLogging, c, 1, 3, None)
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    vr = (ctypes.c_uint * 1)(0)
    for kind in ("Real", "Integer", "Boolean", "String"):
        for direction in ("Get", "Set"):
            function = getattr(slave, f"fmi2{direction}{kind}")
            seen[f"fmi2{direction}{kind}(vr=NULL)"] = _status(function, c, None, 3, None)
            seen[f"fmi2{direction}{kind}(value=NULL)"] = _status(function, c, vr, 1, None)
    slave.terminate()
    slave.freeInstance()
    shutil.rmtree(unzipped, ignore_errors=True)
    return seen


def german_locale(fmu: str, name: str) -> dict[str, object]:
    """LC_NUMERIC de_DE (decimal comma) in the host process, then a refused step of 150.5 s."""
    locale.setlocale(locale.LC_NUMERIC, sys.argv[4])
    messages: list[str] = []
    slave, _, unzipped = _slave(fmu, name)
    from fmpy.fmi2 import fmi2CallbackFunctions, fmi2CallbackLoggerTYPE

    def logger(_env, _name, _status, _category, message) -> None:
        messages.append(message.decode("utf-8", "replace"))

    callbacks = fmi2CallbackFunctions()
    callbacks.logger = fmi2CallbackLoggerTYPE(logger)
    slave.instantiate(callbacks=callbacks, loggingOn=True)
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    slave.doStep(0.0, 1.5e-3)
    status = _status(slave.fmi2DoStep, slave.component, 1.5e-3, 150.5, 1)
    slave.terminate()
    slave.freeInstance()
    shutil.rmtree(unzipped, ignore_errors=True)
    return {"doStep": status, "messages": messages, "decimal_point": locale.localeconv()["decimal_point"]}


SCENARIOS = {
    "logged_refusal": logged_refusal,
    "null_arguments": null_arguments,
    "german_locale": german_locale,
}

if __name__ == "__main__":
    scenario, fmu_path, instance_name = sys.argv[1], sys.argv[2], sys.argv[3]
    print(json.dumps(SCENARIOS[scenario](fmu_path, instance_name)), flush=True)
