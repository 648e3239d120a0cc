"""How each engine is driven: the parameter settings and recorded variables of a run, the host
process, and reading back what it wrote."""

from __future__ import annotations

import math
import subprocess
import tempfile
import warnings
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from master.execution import Variable, variables_of

from ..hostenv import merged_environment
from .programs import EngineError, ecos_cli_program, host_program, libcosimc_library, libecosc_library


@dataclass
class _SystemInfo:
    components: list[str]
    variables: dict[str, dict[str, Variable]]  # component -> name -> variable
    bound: dict[str, Any]  # "component.variable" -> value from the SSD's parameter bindings


def _read_system(ssp_path: Path) -> _SystemInfo:
    from master.safety import read_model_description
    from master.ssp import load_system

    with tempfile.TemporaryDirectory(prefix="nibble-engine-ssp-") as tmp:
        extract_dir = Path(tmp) / "ssp" if ssp_path.is_file() else None
        system = load_system(ssp_path, extract_dir=extract_dir)
        variables = {}
        for component in system.components:
            description = read_model_description(system.fmu_path(component))
            variables[component.name] = variables_of(description)
        bound = {key: p.value for key, p in system.parameters.items()}
        return _SystemInfo([c.name for c in system.components], variables, bound)


def _split(key: str, info: _SystemInfo, what: str) -> tuple[str, Variable]:
    component, _, name = key.partition(".")
    if not name or any(c.isspace() for c in key):
        raise EngineError(f"{what} '{key}': expected 'component.variable' without blanks")
    if component not in info.variables:
        raise EngineError(
            f"{what} '{key}': the SSP has no component '{component}' (has {', '.join(info.components)})"
        )
    variable = info.variables[component].get(name)
    if variable is None:
        raise EngineError(f"{what} '{key}': component '{component}' has no variable '{name}'")
    return component, variable


def _typed(value: Any, variable: Variable, key: str) -> tuple[str, str]:
    """(type letter, text) of a value converted to the variable's declared type."""
    if variable.type == "Real":
        number = float(value)
        if not math.isfinite(number):
            raise EngineError(f"parameter '{key}' = {value!r} is not finite")
        return "R", repr(number)
    if variable.type in ("Integer", "Enumeration"):
        if isinstance(value, float) and not value.is_integer():
            raise EngineError(f"parameter '{key}' is an Integer, got {value!r}")
        return "I", str(int(value))
    if variable.type == "Boolean":
        if isinstance(value, str):
            value = value.strip().lower() in ("1", "true")
        return "B", "1" if bool(value) else "0"
    raise EngineError(f"parameter '{key}' is of type {variable.type}, which the engine hosts do not set")


def _parameter_settings(
    info: _SystemInfo, parameters: Mapping[str, Any] | None
) -> list[tuple[str, Variable, str, str]]:
    """[(component, variable, type letter, value text)]: the bound parameter set overlaid by `parameters`."""
    merged = dict(info.bound)
    merged.update(parameters or {})
    settings = []
    for key, value in merged.items():
        component, variable = _split(key, info, "parameter")
        if variable.causality not in ("parameter", "input"):
            raise EngineError(
                f"parameter '{key}' is an {variable.causality} of the FMU, not a parameter or input"
            )
        letter, text = _typed(value, variable, key)
        settings.append((component, variable, letter, text))
    return settings


def _record_variables(info: _SystemInfo, record: Iterable[str]) -> list[tuple[str, str, Variable]]:
    selected = []
    for key in dict.fromkeys(record):
        component, variable = _split(key, info, "recorded variable")
        if variable.type != "Real":
            raise EngineError(
                f"recorded variable '{key}' is {variable.type}; only Real variables are recorded"
            )
        selected.append((key, component, variable))
    return selected


def _time_grid(stop_time: float, step: float) -> int:
    if not (step > 0 and math.isfinite(step)):
        raise EngineError(f"the communication step must be positive and finite, got {step}")
    n = round(stop_time / step)
    if n < 1 or abs(n * step - stop_time) > 1e-9 * max(1.0, abs(stop_time)):
        raise EngineError(f"stop time {stop_time} s is not a whole number of steps of {step} s")
    return n


def _run_host(
    command: list[str], what: str, timeout: float, cwd: Path, crash_retries: int = 0
) -> subprocess.CompletedProcess:
    """Run an engine process with the host environment; `crash_retries` reruns after death by a signal."""
    for attempt in range(crash_retries + 1):
        try:
            done = subprocess.run(
                command, capture_output=True, text=True, env=merged_environment(), timeout=timeout, cwd=cwd
            )
        except subprocess.TimeoutExpired as error:
            raise EngineError(f"{what} did not finish within {timeout} s") from error
        if done.returncode >= 0 or attempt == crash_retries:
            break
        warnings.warn(
            f"{what} died by signal {-done.returncode} (attempt {attempt + 1}); running it again",
            RuntimeWarning,
            stacklevel=3,
        )
    if done.returncode != 0:
        status = f"signal {-done.returncode}" if done.returncode < 0 else f"exit code {done.returncode}"
        output = "\n".join(s for s in (done.stderr.strip(), done.stdout.strip()) if s)
        raise EngineError(f"{what} failed ({status}):\n{output[-4000:]}")
    return done


def _read_table(path: Path, n_steps: int, keys: list[str]) -> dict[str, np.ndarray]:
    table = np.fromfile(path, dtype=np.float64)
    width = len(keys) + 1
    if table.size != (n_steps + 1) * width:
        raise EngineError(f"the engine wrote {table.size} values, expected {(n_steps + 1) * width}")
    table = table.reshape(n_steps + 1, width)
    result = {"time": table[:, 0].copy()}
    for i, key in enumerate(keys):
        result[key] = table[:, i + 1].copy()
    return result


@dataclass(frozen=True)
class EngineRun:
    """What an engine run gives back: the recorded table, and the wall time of its stepping
    phase as the host measured it (steps 1..n with their reads; None for the ecos CLI)."""

    table: dict[str, np.ndarray]
    stepping_s: float | None


#: Which engine each host program drives (the name in messages).
HOST_ENGINE = {"ecos_host": "Ecos", "libcosim_host": "libcosim"}


def _run_c_host(
    name: str, library: Path, ssp: Path, step_text: str, n_steps: int, spec, recorded, timeout, work
):
    """Run one of our C host programs on ``spec`` lines; returns the recorded table."""
    (work / "spec.txt").write_text("\n".join(spec) + "\n")
    command = [
        str(host_program(name)),
        str(library),
        str(ssp),
        step_text,
        str(n_steps),
        "spec.txt",
        "out.bin",
    ]
    # No rerun after a crash: Python is started before any FMU (start_python) and the host
    # leaves without exit handlers (leave), which removes both causes of pythonfmu's heap
    # corruption that used to kill it after its work was done (docs/THIRD_PARTY_TOOLS.md).
    done = _run_host(command, HOST_ENGINE[name], timeout, work)
    table = _read_table(work / "out.bin", n_steps, [key for key, _c, _v in recorded])
    return EngineRun(table, _stepping_seconds(done.stdout))


def _stepping_seconds(stdout: str) -> float | None:
    for line in stdout.splitlines():
        key, _, value = line.partition(" ")
        if key == "stepping_seconds":
            return float(value)
    return None


def _run_ecos(ssp: Path, step: float, n_steps: int, settings, recorded, timeout: float, work: Path):
    # Ecos ignores the status of fmi2DoStep: a failing FMU crashes it (SIGSEGV) or leaves the
    # outputs frozen without any error (see docs/THIRD_PARTY_TOOLS.md).
    spec = [f"set {letter} {component}::{v.name} {text}" for component, v, letter, text in settings]
    spec += [f"rec {component}::{v.name}" for _key, component, v in recorded]
    return _run_c_host(
        "ecos_host", libecosc_library(), ssp, repr(step), n_steps, spec, recorded, timeout, work
    )


def _run_libcosim(ssp: Path, step: float, n_steps: int, settings, recorded, timeout: float, work: Path):
    step_ns = round(step * 1e9)
    if step_ns < 1 or abs(step_ns * 1e-9 - step) > 1e-12 * step:
        raise EngineError(f"libcosim counts time in whole nanoseconds; the step {step} s is not one")
    spec = [f"set {letter} {component} {v.value_reference} {text}" for component, v, letter, text in settings]
    spec += [f"rec {component} {v.value_reference}" for _key, component, v in recorded]
    library = libcosimc_library()
    return _run_c_host("libcosim_host", library, ssp, str(step_ns), n_steps, spec, recorded, timeout, work)


def _differs_from_start(variable: Variable, letter: str, text: str) -> bool:
    """Whether a value to apply differs from the FMU's start value (Reals to 1e-12 relative)."""
    if variable.start is None:
        return True
    try:
        start = _typed(variable.start, variable, variable.name)[1]
    except (EngineError, ValueError):
        return True
    if letter == "R":
        return not math.isclose(float(start), float(text), rel_tol=1e-12, abs_tol=0.0)
    return start != text


def _run_ecos_cli(
    ssp: Path,
    step: float,
    n_steps: int,
    settings,
    recorded,
    timeout: float,
    work: Path,
    parameter_set: str | None = None,
):
    if n_steps < 10:  # its progress report divides by n_steps // 10 (SIGFPE)
        raise EngineError(f"the ecos CLI needs at least 10 steps, got {n_steps}")
    differing = [
        f"{component}.{variable.name} = {text} (FMU start {variable.start})"
        for component, variable, letter, text in settings
        if _differs_from_start(variable, letter, text)
    ]
    if differing:
        raise EngineError(
            "the ecos CLI ignores the SSD's parameter bindings and has no way to set parameters; "
            f"these differ from the FMUs' start values: {'; '.join(differing)}"
        )
    # It stops before writing the row at stopTime (time is summed in floating point), so ask
    # for one step more and keep the first n_steps + 1 rows.
    stop = (n_steps + 1) * step
    command = [
        str(ecos_cli_program()),
        "simulate",
        "--path",
        str(ssp),
        "--stopTime",
        repr(stop),
        "--stepSize",
        repr(step),
        "-l",
        "warn",
        *(["--parameterSet", parameter_set] if parameter_set is not None else []),
    ]
    # The stock CLI lets the FMUs start Python themselves, so it keeps pythonfmu's start/stop race
    # (see start_python in the C hosts): it died of heap corruption in about 1 run of 90 on a
    # busy machine. A rerun is a deterministic recomputation.
    _run_host(command, "the ecos CLI", timeout, work, crash_retries=1)
    csv = work / f"{ssp.stem}.csv"
    if not csv.is_file():
        raise EngineError(f"the ecos CLI wrote no {csv.name}")
    with csv.open() as f:
        header = [h.strip() for h in f.readline().split(",")]
    data = np.loadtxt(csv, delimiter=",", skiprows=1, ndmin=2)
    if data.shape[0] < n_steps + 1:
        raise EngineError(f"the ecos CLI wrote {data.shape[0]} rows, expected {n_steps + 1}")
    data = data[: n_steps + 1]
    columns = {name: i for i, name in enumerate(header)}
    if np.max(np.abs(data[:, columns["time"]] - step * np.arange(n_steps + 1))) > 1e-6:
        raise EngineError("the ecos CLI's CSV rows are not at t = 0, h, 2h, ...")
    result = {"time": data[:, columns["time"]].copy()}
    for key, component, variable in recorded:
        column = f"{component}::{variable.name}[REAL]"
        if column not in columns:
            raise EngineError(f"the ecos CLI's CSV has no column {column}")
        result[key] = data[:, columns[column]].copy()
    return EngineRun(result, None)


RUNNERS = {"ecos": _run_ecos, "libcosim": _run_libcosim, "ecos-cli": _run_ecos_cli}
