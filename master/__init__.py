"""Co-simulation master of nibble: couples FMI 2.0 Co-Simulation FMUs described by an SSP.

Public API::

    from master import run
    result = run("ssp/F150.ssp", stop_time=2.0, step=0.004, algorithm="gauss-seidel",
                 parameters={"tire.imbalance_mass": 0.028}, out_csv="results/run.csv")
    result.time, result["steering.sw_angle"]

Modules: `ssp` (load and check an SSP), `ssp_writer` (write SSD/SSV/SSP), `execution`
(FMU instances via FMPy), `ports` (the stepping loop's FMI calls, prepared once), `links`,
`extrapolation` and `coupling` (connections, held values, exchange, divergence guard), `plan`
(one instance's calls of a step, in plain floats), `algorithms` (the coupling schemes and their
registry `ALGORITHMS`), `monitor` (energy balance, ranges), `observers` (time series, CSV with
completion status, progress), `options` and `simulation` (`run`), `safety` (archive and XML
checks), `errors`.

The names below are loaded when first used, so that importing a light module of the master
(``master.algorithms``, ``master.errors``) does not load FMPy.
"""

from __future__ import annotations

import importlib
from typing import Any

#: Public name -> the module that defines it.
_EXPORTS = {
    "DivergenceError": "errors",
    "FMUError": "errors",
    "MasterError": "errors",
    "ParameterError": "errors",
    "SimulationError": "errors",
    "SystemStructureError": "errors",
    "UnsafeInputError": "errors",
    "IterationStats": "algorithms",
    "read_csv": "observers",
    "Result": "simulation",
    "run": "simulation",
    "System": "ssp",
    "load_system": "ssp",
    "check_system": "ssp_check",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'master' has no attribute '{name}'")
    return getattr(importlib.import_module(f".{module}", __name__), name)


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_EXPORTS))
