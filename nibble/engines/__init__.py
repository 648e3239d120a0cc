"""Run this project's SSP in third-party co-simulation engines, for comparison with our master.

    run_ssp_with("libcosim", "dist/FrontCorner.ssp", stop_time=2.0, step=1e-3,
                 parameters={"tire.imbalance_mass": 0.028}, record=["steering.sw_angle"])
    -> {"time": array, "steering.sw_angle": array}          # rows at t = 0, h, ..., stop

Engines (all from PyPI wheels, see docs/THIRD_PARTY_TOOLS.md):

* ``"libcosim"`` — libcosim (Open Simulation Platform, C++), the ``libcosimc.so`` that the
  ``libcosimpy`` wheel ships, driven by a small C program (compiled here on first use) in its own
  process: a non-Python FMI host. SSP loaded unchanged with ``cosim_ssp_fixed_step_execution_create``;
  fixed-step Jacobi coupling (libcosim's ``fixed_step_algorithm``).
* ``"ecos"`` — Ecos (C++), the ``libecosc.so`` of the ``ecospy`` wheel, driven the same way
  (``ecos_simulation_create_from_ssp``); fixed-step Jacobi (``fixed_step_algorithm``, parallel).
* ``"ecos-cli"`` — the ``ecos`` command-line program of the ``ecospy`` wheel, unchanged
  (``ecos simulate --path X.ssp [--parameterSet NAME]``). It writes its CSV with 6 decimals: a
  check that a stock C++ tool runs the SSP, not a precision comparison.

What each applies of the SSD's component-level parameter bindings (measured on this archive):
libcosim's SSP loader applies the first-bound set (F150); Ecos's C API applies none; the ecos CLI
applies the set named by ``--parameterSet``, none without it. The FMUs' start values are the F150
set, so all of them run the default case unchanged (``stock=True``: nothing applied by us). For
comparisons to rounding, `run_ssp_with` by default reads the bound parameter set itself
(``master.ssp.load_system``), overlays `parameters`, and sets every value through the engine's
API before initialisation (libcosim ``cosim_execution_set_*_initial_value``; Ecos
``ecos_simulation_set_*`` before ``ecos_simulation_init``), each converted to the type the FMU
declares. ``ecos-cli`` has no such API: it refuses to run when a parameter to apply differs from
the FMU's start value. The engines ignore the step-size annotation of the DefaultExperiment.

`timed_run_ssp_with` also returns the wall time of the engine's stepping phase as our C hosts
measure it (``nibble bench --native`` compares it with our master's).

The non-Python hosts get `nibble.hostenv.merged_environment` (LD_PRELOAD libpython,
PYTHONHOME, PYTHONPATH), which pythonfmu FMUs need outside a Python process.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from .programs import EngineError, ecos_cli_program, engine_problems, libcosimc_library, libecosc_library
from .runners import RUNNERS, EngineRun, _parameter_settings, _read_system, _record_variables, _time_grid

__all__ = [
    "ENGINES",
    "SCHEME",
    "EngineError",
    "EngineRun",
    "ecos_cli_program",
    "engine_problems",
    "libcosimc_library",
    "libecosc_library",
    "run_ssp_with",
    "timed_run_ssp_with",
]

ENGINES = ("libcosim", "ecos", "ecos-cli")


#: The master's scheme that does what every engine does with a fixed step: Jacobi (every FMU
#: steps from the inputs of the previous communication point); none offers Gauss-Seidel.
SCHEME = "jacobi"


#: Debian packages the engines need at run time (``libecosc.so`` and ``ecos`` link libtbb.so.12)
#: and the C compiler for the small host programs.
APT_PACKAGES = ("libtbb12", "gcc", "libc6-dev")


#: PyPI packages (exact versions checked here).
PIP_PACKAGES = ("libcosimpy==0.0.6", "ecospy==0.7.2")


DEFAULT_TIMEOUT_S = 900.0


def run_ssp_with(engine: str, ssp_path: str | Path, *arguments: Any, **options: Any) -> dict[str, np.ndarray]:
    """Simulate the SSP (archive or directory, passed to the engine unchanged) from 0 to `stop_time`.

    engine: "libcosim", "ecos" or "ecos-cli" (see the module docstring); all couple with a
        fixed-step Jacobi scheme.
    parameters: {"component.variable": value} applied over the SSD's bound parameter set, all
        set through the engine's API before initialisation (the engines ignore the .ssv).
    record: "component.variable" Real variables to return.
    stock: apply nothing of ours: the engine loads the SSP and applies (or not) its parameter
        bindings itself, as a user running the tool would get; `parameters` must then be empty.
        ``parameter_set`` is passed to the ecos CLI as ``--parameterSet`` (the other engines'
        C APIs take none: libcosim applies the SSD's first set).

    The other arguments are `timed_run_ssp_with`'s: ``stop_time, step, parameters, record`` and
    the keywords ``timeout``, ``stock``, ``parameter_set``.

    Returns {"time": t, key: values...} with rows at t = 0, step, ..., stop_time (the first row
    is the state after initialisation). libcosim reads like our master (end of step, before the
    exchange); Ecos reads after the exchange, so its inputs are the next step's and its outputs
    with direct feed-through are re-evaluated with them: compare those through the receiving
    input (docs/THIRD_PARTY_TOOLS.md). Raises EngineError naming the engine and its message.
    """
    return timed_run_ssp_with(engine, ssp_path, *arguments, **options).table


def timed_run_ssp_with(
    engine: str,
    ssp_path: str | Path,
    stop_time: float,
    step: float,
    parameters: Mapping[str, float | int | bool] | None = None,
    record: Iterable[str] = (),
    *,
    timeout: float = DEFAULT_TIMEOUT_S,
    stock: bool = False,
    parameter_set: str | None = None,
) -> EngineRun:
    """`run_ssp_with`, also giving the wall time of the engine's stepping phase as our C host
    measures it (``stepping_s``: from the first step to the last, with the reads of `record`;
    loading, instantiating and initialising are not in it; None for the ecos CLI)."""
    if engine not in RUNNERS:
        raise EngineError(f"unknown engine '{engine}'; choose one of {', '.join(ENGINES)}")
    ssp = Path(ssp_path).resolve()
    if not ssp.exists():
        raise EngineError(f"{ssp} does not exist")
    n_steps = _time_grid(float(stop_time), float(step))
    info = _read_system(ssp)
    if stock and parameters:
        raise EngineError("a stock run applies no parameters of ours; got " + ", ".join(parameters))
    if parameter_set is not None and (engine != "ecos-cli" or not stock):
        raise EngineError("only the stock ecos CLI takes a parameter set name (--parameterSet)")
    settings = [] if stock else _parameter_settings(info, parameters)
    recorded = _record_variables(info, record)
    import tempfile

    with tempfile.TemporaryDirectory(prefix=f"nibble-{engine}-") as work:
        run = RUNNERS[engine]
        if engine == "ecos-cli":
            return run(
                ssp, float(step), n_steps, settings, recorded, float(timeout), Path(work), parameter_set
            )
        return run(ssp, float(step), n_steps, settings, recorded, float(timeout), Path(work))
