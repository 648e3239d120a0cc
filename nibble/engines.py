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
  (``ecos simulate --path X.ssp``). It cannot set parameters and writes its CSV with 6 decimals:
  a check that a stock C++ tool runs the SSP, not a precision comparison.

None of the engines applies the system-level ``ssd:ParameterBindings`` (the ``.ssv``) of our
SSD, and the engines ignore the step-size annotation of the DefaultExperiment. So `run_ssp_with`
reads the bound parameter set itself (``master.ssp.load_system``), overlays `parameters`, and
sets every value through the engine's API before initialisation (libcosim
``cosim_execution_set_*_initial_value``; Ecos ``ecos_simulation_set_*`` before
``ecos_simulation_init``), each converted to the type the FMU declares. ``ecos-cli`` has no such
API: it refuses to run when a parameter to apply differs from the FMU's start value.

The non-Python hosts get `nibble.hostenv.merged_environment` (LD_PRELOAD libpython,
PYTHONHOME, PYTHONPATH), which pythonfmu FMUs need outside a Python process.
"""

from __future__ import annotations

import hashlib
import importlib.util
import math
import os
import shutil
import stat
import subprocess
import tempfile
import warnings
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .hostenv import merged_environment

ENGINES = ("libcosim", "ecos", "ecos-cli")

#: What each engine does with a fixed step: all three are Jacobi (every FMU steps from the
#: inputs of the previous communication point), none offers Gauss-Seidel.
ALGORITHM = {"libcosim": "jacobi", "ecos": "jacobi", "ecos-cli": "jacobi"}

#: Debian packages the engines need at run time (``libecosc.so`` and ``ecos`` link libtbb.so.12)
#: and the C compiler for the small host programs.
APT_PACKAGES = ("libtbb12", "gcc", "libc6-dev")
#: PyPI packages (exact versions checked here).
PIP_PACKAGES = ("libcosimpy==0.0.6", "ecospy==0.7.2")

DEFAULT_TIMEOUT_S = 900.0


class EngineError(RuntimeError):
    """A third-party engine is unavailable, refused the run or failed; the message says which."""


@dataclass(frozen=True)
class _Variable:
    name: str
    value_reference: int
    type: str  # Real | Integer | Enumeration | Boolean | String
    causality: str
    start: str | None


# --- the C host programs ------------------------------------------------------------------------

_COMMON_C = r"""
#include <dlfcn.h>
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static void* lib;
static const char* (*last_error)(void);

static void* sym(const char* name) {
    void* f = dlsym(lib, name);
    if (!f) { fprintf(stderr, "%s not found in the engine library: %s\n", name, dlerror()); exit(3); }
    return f;
}

static void fail(const char* what, const char* detail) {
    fprintf(stderr, "%s %s failed: %s\n", what, detail ? detail : "", last_error ? last_error() : "");
    exit(2);
}

/* Start the preloaded Python before any FMU is loaded. Every pythonfmu FMU binary has its own
 * static interpreter guard that calls Py_Initialize when Python is not running yet and
 * Py_Finalize when that FMU's library is unloaded; with several FMUs instantiated from engine
 * threads, two guards can initialise at once, or the first FMU unloaded finalises Python under
 * the others ("corrupted double-linked list"). Started here, Python is "already running" for
 * every FMU, as in a Python host, and is never finalised. The GIL is released for the engine's
 * threads (the FMUs take it with PyGILState_Ensure). */
static void start_python(void) {
    int (*is_initialized)(void) = dlsym(RTLD_DEFAULT, "Py_IsInitialized");
    void (*initialize)(int) = dlsym(RTLD_DEFAULT, "Py_InitializeEx");
    void* (*save_thread)(void) = dlsym(RTLD_DEFAULT, "PyEval_SaveThread");
    if (!is_initialized || !initialize || !save_thread) {
        fprintf(stderr, "libpython is not loaded: start the host with LD_PRELOAD=<libpython>\n");
        exit(4);
    }
    if (!is_initialized()) {
        initialize(0); /* 0: leave signal handling to the host */
        save_thread();
    }
}

static void open_library(const char* path, const char* error_function) {
    start_python();
    lib = dlopen(path, RTLD_NOW | RTLD_GLOBAL);
    if (!lib) { fprintf(stderr, "cannot load %s: %s\n", path, dlerror()); exit(3); }
    last_error = (const char* (*)(void))sym(error_function);
}
"""

# Spec file lines: "set R|I|B <identifier> <value>" then "rec <identifier>"; the output file gets
# float64 rows [time, recorded...] for t = 0, h, ..., n*h.
_ECOS_HOST_C = (
    _COMMON_C
    + r"""
int main(int argc, char** argv) {
    if (argc != 7) { fprintf(stderr, "usage: %s LIBECOSC SSP STEP N_STEPS SPEC OUT\n", argv[0]); return 1; }
    open_library(argv[1], "ecos_last_error_msg");
    ((void (*)(const char*))sym("ecos_set_log_level"))("warn");
    double step = strtod(argv[3], NULL);
    long n_steps = strtol(argv[4], NULL, 10);
    void* sim = ((void* (*)(const char*, double))sym("ecos_simulation_create_from_ssp"))(argv[2], step);
    if (!sim) fail("loading", argv[2]);
    bool (*set_real)(void*, const char*, double) = sym("ecos_simulation_set_real");
    bool (*set_int)(void*, const char*, int) = sym("ecos_simulation_set_integer");
    bool (*set_bool)(void*, const char*, bool) = sym("ecos_simulation_set_bool");
    bool (*get_real)(void*, const char*, double*) = sym("ecos_simulation_get_real");
    double (*do_step)(void*, size_t) = sym("ecos_simulation_step");

    FILE* spec = fopen(argv[5], "r");
    if (!spec) { perror(argv[5]); return 1; }
    char kind[8], type[8], id[2048], value[256];
    char** record = NULL;
    size_t n_record = 0;
    while (fscanf(spec, "%7s", kind) == 1) {
        if (strcmp(kind, "set") == 0 && fscanf(spec, "%7s %2047s %255s", type, id, value) == 3) {
            bool ok = type[0] == 'R' ? set_real(sim, id, strtod(value, NULL))
                    : type[0] == 'I' ? set_int(sim, id, (int)strtol(value, NULL, 10))
                    : set_bool(sim, id, strcmp(value, "1") == 0);
            if (!ok) fail("setting", id);
        } else if (strcmp(kind, "rec") == 0 && fscanf(spec, "%2047s", id) == 1) {
            record = realloc(record, (n_record + 1) * sizeof(char*));
            record[n_record++] = strdup(id);
        } else { fprintf(stderr, "malformed spec file %s\n", argv[5]); return 1; }
    }
    fclose(spec);

    FILE* out = fopen(argv[6], "wb");
    if (!out) { perror(argv[6]); return 1; }
    double* row = malloc((n_record + 1) * sizeof(double));
    if (!((bool (*)(void*, double, const char*))sym("ecos_simulation_init"))(sim, 0.0, NULL))
        fail("initialising", argv[2]);
    for (long k = 0; k <= n_steps; ++k) {
        row[0] = k == 0 ? 0.0 : do_step(sim, 1);
        for (size_t i = 0; i < n_record; ++i)
            if (!get_real(sim, record[i], &row[i + 1])) fail("reading", record[i]);
        if (fwrite(row, sizeof(double), n_record + 1, out) != n_record + 1) { perror(argv[6]); return 1; }
    }
    if (fclose(out) != 0) { perror(argv[6]); return 1; }
    if (!((bool (*)(void*))sym("ecos_simulation_terminate"))(sim)) fail("terminating", argv[2]);
    ((void (*)(void*))sym("ecos_simulation_destroy"))(sim);
    return 0;
}
"""
)

# Spec file lines: "set R|I|B <component> <value reference> <value>" then
# "rec <component> <value reference>"; output as for Ecos, times from libcosim's observer.
_LIBCOSIM_HOST_C = (
    _COMMON_C
    + r"""
typedef struct { char name[1024]; int index; } slave_info;

static int slave_index(slave_info* infos, int n, const char* name) {
    for (int i = 0; i < n; ++i)
        if (strcmp(infos[i].name, name) == 0) return infos[i].index;
    fprintf(stderr, "the SSP has no component named %s\n", name);
    exit(2);
}

int main(int argc, char** argv) {
    if (argc != 7) {
        fprintf(stderr, "usage: %s LIBCOSIMC SSP STEP_NS N_STEPS SPEC OUT\n", argv[0]);
        return 1;
    }
    open_library(argv[1], "cosim_last_error_message");
    ((int (*)(void))sym("cosim_log_setup_simple_console_logging"))();
    ((void (*)(int))sym("cosim_log_set_output_level"))(3); /* warning */
    int64_t step_ns = strtoll(argv[3], NULL, 10);
    long n_steps = strtol(argv[4], NULL, 10);
    void* ex = ((void* (*)(const char*, bool, int64_t, int64_t))sym("cosim_ssp_fixed_step_execution_create"))(
        argv[2], true, 0, step_ns);
    if (!ex) fail("loading", argv[2]);
    int n_slaves = (int)((size_t (*)(void*))sym("cosim_execution_get_num_slaves"))(ex);
    slave_info* infos = calloc(n_slaves, sizeof(slave_info));
    int (*get_infos)(void*, slave_info*, size_t) = sym("cosim_execution_get_slave_infos");
    if (get_infos(ex, infos, n_slaves) < 0) fail("listing components of", argv[2]);
    int (*set_real)(void*, int, uint32_t, double) = sym("cosim_execution_set_real_initial_value");
    int (*set_int)(void*, int, uint32_t, int) = sym("cosim_execution_set_integer_initial_value");
    int (*set_bool)(void*, int, uint32_t, bool) = sym("cosim_execution_set_boolean_initial_value");
    void* observer = ((void* (*)(size_t))sym("cosim_buffered_time_series_observer_create"))(n_steps + 1);
    if (!observer || ((int (*)(void*, void*))sym("cosim_execution_add_observer"))(ex, observer) < 0)
        fail("creating the observer for", argv[2]);
    int (*observe)(void*, int, int, uint32_t) = sym("cosim_observer_start_observing");

    FILE* spec = fopen(argv[5], "r");
    if (!spec) { perror(argv[5]); return 1; }
    char kind[8], type[8], component[1024], value[256];
    unsigned vr;
    int* rec_slave = NULL;
    uint32_t* rec_vr = NULL;
    size_t n_record = 0;
    while (fscanf(spec, "%7s", kind) == 1) {
        if (strcmp(kind, "set") == 0
            && fscanf(spec, "%7s %1023s %u %255s", type, component, &vr, value) == 4) {
            int s = slave_index(infos, n_slaves, component);
            int rc = type[0] == 'R' ? set_real(ex, s, vr, strtod(value, NULL))
                   : type[0] == 'I' ? set_int(ex, s, vr, (int)strtol(value, NULL, 10))
                   : set_bool(ex, s, vr, strcmp(value, "1") == 0);
            if (rc < 0) fail("setting a parameter of", component);
        } else if (strcmp(kind, "rec") == 0 && fscanf(spec, "%1023s %u", component, &vr) == 2) {
            rec_slave = realloc(rec_slave, (n_record + 1) * sizeof(int));
            rec_vr = realloc(rec_vr, (n_record + 1) * sizeof(uint32_t));
            rec_slave[n_record] = slave_index(infos, n_slaves, component);
            rec_vr[n_record] = vr;
            if (observe(observer, rec_slave[n_record], 0 /* real */, vr) < 0) fail("observing", component);
            ++n_record;
        } else { fprintf(stderr, "malformed spec file %s\n", argv[5]); return 1; }
    }
    fclose(spec);

    if (((int (*)(void*, size_t))sym("cosim_execution_step"))(ex, n_steps) < 0) fail("stepping", argv[2]);

    size_t n_rows = n_steps + 1;
    double* table = calloc(n_rows * (n_record + 1), sizeof(double));
    double* values = calloc(n_rows, sizeof(double));
    int64_t* steps = calloc(n_rows, sizeof(int64_t));
    int64_t* times = calloc(n_rows, sizeof(int64_t));
    int64_t (*samples)(void*, int, uint32_t, int64_t, size_t, double*, int64_t*, int64_t*) =
        sym("cosim_observer_slave_get_real_samples");
    for (size_t i = 0; i < n_record; ++i) {
        int64_t got = samples(observer, rec_slave[i], rec_vr[i], 0, n_rows, values, steps, times);
        if (got != (int64_t)n_rows) {
            fprintf(stderr, "libcosim returned %lld of %zu samples\n", (long long)got, n_rows);
            return 2;
        }
        for (size_t k = 0; k < n_rows; ++k) {
            if (steps[k] != (int64_t)k) {
                fprintf(stderr, "sample %zu is of step %lld\n", k, (long long)steps[k]);
                return 2;
            }
            table[k * (n_record + 1)] = times[k] * 1e-9;
            table[k * (n_record + 1) + i + 1] = values[k];
        }
    }
    if (n_record == 0)
        for (size_t k = 0; k < n_rows; ++k) table[k] = k * step_ns * 1e-9;
    FILE* out = fopen(argv[6], "wb");
    if (!out || fwrite(table, sizeof(double), n_rows * (n_record + 1), out) != n_rows * (n_record + 1)
        || fclose(out) != 0) { perror(argv[6]); return 1; }
    ((int (*)(void*))sym("cosim_observer_destroy"))(observer);
    ((int (*)(void*))sym("cosim_execution_destroy"))(ex);
    return 0;
}
"""
)


def _cache_dir() -> Path:
    """Host programs go to $NIBBLE_CACHE_DIR, else $XDG_CACHE_HOME/nibble, else ~/.cache/nibble."""
    if os.environ.get("NIBBLE_CACHE_DIR"):
        return Path(os.environ["NIBBLE_CACHE_DIR"]) / "engine-hosts"
    base = Path(os.environ["XDG_CACHE_HOME"]) if os.environ.get("XDG_CACHE_HOME") else Path.home() / ".cache"
    return base / "nibble" / "engine-hosts"


def _c_compiler() -> str:
    for name in (os.environ.get("CC"), "cc", "gcc", "clang"):
        if name and shutil.which(name):
            return shutil.which(name)  # type: ignore[return-value]
    raise EngineError(
        "no C compiler (cc/gcc) to build the engine host program: apt-get install gcc libc6-dev"
    )


def _host_program(name: str, source: str) -> Path:
    """The compiled host program for `source`, built once into the cache (keyed by its hash)."""
    digest = hashlib.sha256(source.encode()).hexdigest()[:16]
    directory = _cache_dir()
    program = directory / f"{name}-{digest}"
    if program.is_file() and os.access(program, os.X_OK):
        return program
    directory.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=directory, prefix=f".{name}-") as tmp:
        c_file = Path(tmp) / f"{name}.c"
        c_file.write_text(source)
        built = Path(tmp) / name
        command = [_c_compiler(), "-O2", "-std=gnu11", "-Wall", "-o", str(built), str(c_file), "-ldl"]
        done = subprocess.run(command, capture_output=True, text=True)
        if done.returncode != 0:
            raise EngineError(f"building the {name} host program failed:\n{done.stderr}")
        os.replace(built, program)
    return program


# --- engine files in the installed wheels ----------------------------------------------------------


def _package_dir(package: str, pip_name: str) -> Path:
    spec = importlib.util.find_spec(package)
    if spec is None or not spec.submodule_search_locations:
        raise EngineError(f"{package} is not installed: pip install {pip_name}")
    return Path(next(iter(spec.submodule_search_locations)))


def libcosimc_library() -> Path:
    """``libcosimc.so`` (libcosim's C API) of the libcosimpy wheel."""
    path = _package_dir("libcosimpy", "libcosimpy==0.0.6") / "libcosimc" / "libcosimc.so"
    if not path.is_file():
        raise EngineError(f"libcosimpy has no {path.name} at {path}")
    return path


def libecosc_library() -> Path:
    """``libecosc.so`` (Ecos's C API) of the ecospy wheel."""
    path = _package_dir("ecospy", "ecospy==0.7.2") / "binaries" / "libecosc.so"
    if not path.is_file():
        raise EngineError(f"ecospy has no {path.name} at {path}")
    return path


def ecos_cli_program() -> Path:
    """An executable copy of the ``ecos`` CLI of the ecospy wheel.

    The wheel installs its binaries without the execute bit, so the program is copied into the
    cache and made executable there (the installed package is left as pip wrote it).
    """
    shipped = _package_dir("ecospy", "ecospy==0.7.2") / "binaries" / "ecos"
    if not shipped.is_file():
        raise EngineError(f"ecospy has no ecos CLI at {shipped}")
    data = shipped.read_bytes()
    directory = _cache_dir()
    program = directory / f"ecos-{hashlib.sha256(data).hexdigest()[:16]}"
    if not (program.is_file() and os.access(program, os.X_OK)):
        directory.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=directory, prefix=".ecos-")
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        os.chmod(tmp, os.stat(tmp).st_mode | stat.S_IXUSR | stat.S_IXGRP | stat.S_IXOTH)
        os.replace(tmp, program)
    return program


def engine_problems() -> dict[str, str | None]:
    """For each engine, why it cannot run here (missing package, library or compiler), or None."""
    import ctypes.util

    def problem(*checks) -> str | None:
        for check in checks:
            try:
                check()
            except (EngineError, OSError) as error:
                return str(error)
        return None

    def tbb() -> None:
        if ctypes.util.find_library("tbb") is None:
            raise EngineError("libtbb.so.12 is missing: apt-get install libtbb12")

    return {
        "libcosim": problem(libcosimc_library, _c_compiler),
        "ecos": problem(libecosc_library, tbb, _c_compiler),
        "ecos-cli": problem(ecos_cli_program, tbb),
    }


def engine_versions() -> dict[str, str]:
    """Versions of the installed engine packages (as pip reports them)."""
    from importlib.metadata import PackageNotFoundError, version

    versions = {}
    for engine, package in (("libcosim", "libcosimpy"), ("ecos", "ecospy")):
        try:
            versions[engine] = f"{package} {version(package)}"
        except PackageNotFoundError:
            versions[engine] = f"{package} not installed"
    return versions


# --- the system: parameters, variables -------------------------------------------------------------


@dataclass
class _SystemInfo:
    components: list[str]
    variables: dict[str, dict[str, _Variable]]  # component -> name -> variable
    bound: dict[str, Any]  # "component.variable" -> value from the SSD's parameter bindings


def _read_system(ssp_path: Path) -> _SystemInfo:
    from fmpy import read_model_description

    from master.ssp import load_system

    with tempfile.TemporaryDirectory(prefix="nibble-engine-ssp-") as tmp:
        extract_dir = Path(tmp) / "ssp" if ssp_path.is_file() else None
        system = load_system(ssp_path, extract_dir=extract_dir)
        variables = {}
        for component in system.components:
            description = read_model_description(str(system.fmu_path(component)), validate=False)
            variables[component.name] = {
                v.name: _Variable(v.name, v.valueReference, v.type, v.causality, v.start)
                for v in description.modelVariables
            }
        bound = {key: p.value for key, p in system.parameters.items()}
        return _SystemInfo([c.name for c in system.components], variables, bound)


def _split(key: str, info: _SystemInfo, what: str) -> tuple[str, _Variable]:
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


def _typed(value: Any, variable: _Variable, key: str) -> tuple[str, str]:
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
) -> list[tuple[str, _Variable, str, str]]:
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


def _record_variables(info: _SystemInfo, record: Iterable[str]) -> list[tuple[str, str, _Variable]]:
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


# --- running ---------------------------------------------------------------------------------------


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


def _run_ecos(ssp: Path, step: float, n_steps: int, settings, recorded, timeout: float, work: Path):
    spec = [
        f"set {letter} {component}::{variable.name} {text}" for component, variable, letter, text in settings
    ]
    spec += [f"rec {component}::{variable.name}" for _key, component, variable in recorded]
    (work / "spec.txt").write_text("\n".join(spec) + "\n")
    program = _host_program("nibble-ecos-host", _ECOS_HOST_C)
    command = [
        str(program),
        str(libecosc_library()),
        str(ssp),
        repr(step),
        str(n_steps),
        "spec.txt",
        "out.bin",
    ]
    # Ecos ignores the status of fmi2DoStep: a failing FMU crashes it (SIGSEGV) or leaves the
    # outputs frozen without any error (see docs/THIRD_PARTY_TOOLS.md).
    # Even with Python started first, a pythonfmu FMU set now and then dies of heap corruption
    # under load (seen once in a full test run): a rerun is a deterministic recomputation.
    _run_host(command, "Ecos", timeout, work, crash_retries=1)
    return _read_table(work / "out.bin", n_steps, [key for key, _c, _v in recorded])


def _run_libcosim(ssp: Path, step: float, n_steps: int, settings, recorded, timeout: float, work: Path):
    step_ns = round(step * 1e9)
    if step_ns < 1 or abs(step_ns * 1e-9 - step) > 1e-12 * step:
        raise EngineError(f"libcosim counts time in whole nanoseconds; the step {step} s is not one")
    spec = [
        f"set {letter} {component} {variable.value_reference} {text}"
        for component, variable, letter, text in settings
    ]
    spec += [f"rec {component} {variable.value_reference}" for _key, component, variable in recorded]
    (work / "spec.txt").write_text("\n".join(spec) + "\n")
    program = _host_program("nibble-libcosim-host", _LIBCOSIM_HOST_C)
    command = [
        str(program),
        str(libcosimc_library()),
        str(ssp),
        str(step_ns),
        str(n_steps),
        "spec.txt",
        "out.bin",
    ]
    _run_host(command, "libcosim", timeout, work, crash_retries=1)  # see run in Ecos above
    return _read_table(work / "out.bin", n_steps, [key for key, _c, _v in recorded])


def _differs_from_start(variable: _Variable, letter: str, text: str) -> bool:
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


def _run_ecos_cli(ssp: Path, step: float, n_steps: int, settings, recorded, timeout: float, work: Path):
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
    return result


_RUNNERS = {"ecos": _run_ecos, "libcosim": _run_libcosim, "ecos-cli": _run_ecos_cli}


def run_ssp_with(
    engine: str,
    ssp_path: str | Path,
    stop_time: float,
    step: float,
    parameters: Mapping[str, float | int | bool] | None = None,
    record: Iterable[str] = (),
    *,
    timeout: float = DEFAULT_TIMEOUT_S,
) -> dict[str, np.ndarray]:
    """Simulate the SSP (archive or directory, passed to the engine unchanged) from 0 to `stop_time`.

    engine: "libcosim", "ecos" or "ecos-cli" (see the module docstring); all couple with a
        fixed-step Jacobi scheme.
    parameters: {"component.variable": value} applied over the SSD's bound parameter set, all
        set through the engine's API before initialisation (the engines ignore the .ssv).
    record: "component.variable" Real variables to return.

    Returns {"time": t, key: values...} with rows at t = 0, step, ..., stop_time (the first row
    is the state after initialisation). libcosim reads like our master (end of step, before the
    exchange); Ecos reads after the exchange, so its inputs are the next step's and its outputs
    with direct feed-through are re-evaluated with them: compare those through the receiving
    input (docs/THIRD_PARTY_TOOLS.md). Raises EngineError naming the engine and its message.
    """
    if engine not in _RUNNERS:
        raise EngineError(f"unknown engine '{engine}'; choose one of {', '.join(ENGINES)}")
    ssp = Path(ssp_path).resolve()
    if not ssp.exists():
        raise EngineError(f"{ssp} does not exist")
    n_steps = _time_grid(float(stop_time), float(step))
    info = _read_system(ssp)
    settings = _parameter_settings(info, parameters)
    recorded = _record_variables(info, record)
    with tempfile.TemporaryDirectory(prefix=f"nibble-{engine}-") as work:
        return _RUNNERS[engine](ssp, float(step), n_steps, settings, recorded, float(timeout), Path(work))
