"""Microseconds per communication step of each built FMU through FMPy (``nibble bench``).

A benchmark, not a test: it prints figures and writes ``results/unit_benchmarks.md``. Each
FMU is stepped at 1 ms with a representative excitation: setReal(inputs) + doStep + getReal.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import time
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from .fmu_run import LoadedFmu
from .results_io import write_text_atomic
from .signals import LBF

REPO = Path(__file__).resolve().parent.parent
STEP = 1e-3


def _sine(amplitude: float, frequency: float) -> Callable[[float], float]:
    return lambda t: amplitude * math.sin(2.0 * math.pi * frequency * t)


#: Representative excitation per unit: what the unit sees in the nibble case near 75 mph.
EXCITATIONS: dict[str, tuple[dict[str, float], Callable[[float], Mapping[str, float]]]] = {
    "Steering": ({}, lambda t: {"F_rack": _sine(15.0 * LBF, 13.8)(t)}),
    "Tire": ({"imbalance_mass": 0.028}, lambda t: {}),
    "Suspension": ({}, lambda t: {"Fx_hub": _sine(200.0, 14.0)(t), "Fz_hub": 6500.0 + _sine(200.0, 14.0)(t)}),
}


def time_fmu(path: Path, parameters: Mapping[str, float], inputs: Callable, steps: int) -> float:
    """Mean wall time per communication step [us]."""
    with LoadedFmu(path) as fmu:
        fmu.initialize(0.0, steps * STEP, parameters)
        outputs = [v.valueReference for v in fmu.model_description.modelVariables if v.causality == "output"]
        names = list(inputs(0.0))
        vrs = [fmu.vr(n) for n in names]
        start = time.perf_counter()
        for i in range(steps):
            t = i * STEP
            if vrs:
                u = inputs(t)
                fmu.slave.setReal(vrs, [u[n] for n in names])
            fmu.slave.doStep(t, STEP)
            fmu.slave.getReal(outputs)
        return (time.perf_counter() - start) / steps * 1e6


def run_benchmarks(
    out_dir: Path,
    steps: int = 2000,
    system: bool = True,
    duration: float = 5.0,
    sweep_runs: int = 32,
    sweep_duration: float = 1.0,
    skip_sweep: bool = False,
) -> int:
    """Unit FMU timings (``unit_benchmarks.md``) and, with ``system``, the system benchmarks
    (``BENCHMARKS.md``, ``benchmarks.json``)."""
    rows = []
    for model, (parameters, inputs) in EXCITATIONS.items():
        path = REPO / "dist" / f"{model}.fmu"
        if not path.exists():
            continue
        us = time_fmu(path, parameters, inputs, steps)
        rows.append((model, us))
        print(f"{model:12s} {us:9.1f} us per 1 ms communication step ({steps} steps)")
    lines = [
        "# Unit FMU benchmarks",
        "",
        f"setReal(inputs) + doStep({STEP * 1e3:g} ms) + getReal(outputs) through FMPy, {steps} steps,",
        "mean wall time on this machine (2 cores). Produced by `nibble bench`.",
        "",
        "| FMU | us per step | real-time factor |",
        "|---|---|---|",
        *[f"| {m} | {us:.1f} | {us * 1e-6 / STEP:.3f} |" for m, us in rows],
        "",
    ]
    write_text_atomic(out_dir / "unit_benchmarks.md", "\n".join(lines))
    if system:
        run_system_benchmarks(
            out_dir,
            duration=duration,
            sweep_runs=sweep_runs,
            sweep_duration=sweep_duration,
            unit_rows=rows,
            skip_sweep=skip_sweep,
        )
        print(f"wrote {out_dir / 'BENCHMARKS.md'}")
    return 0


# --- system benchmarks (results/BENCHMARKS.md) ---------------------------------------------------
#
# Measured in one run, side by side, so the ratios compare like with like on a loaded machine:
# 1. the full three-FMU system through master.run, 2. the same master stepping trivial pythonfmu
# FMUs with the same variables (the floor: everything but the unit equations), 3. the share of
# wall time outside FMU calls (FMPy methods timed by wrapping FMU2Slave), 4. a sweep of N runs on
# 2 Dask workers vs 1.

FLOOR_SCRIPT = '''"""Trivial {model} for the nibble benchmark floor: the real FMU's variables only."""

import builtins

from pythonfmu import Boolean, Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real
from pythonfmu.enums import Fmi2Initial

# pythonfmu 0.7.0 releases a reference to this module's globals it does not own on every
# instantiation (see fmus/common/slave.py): keep one more.
builtins.__dict__.setdefault("_nibble_floor_globals", []).append(globals())

VARIABLES = {variables!r}  # (name, type, causality, variability, start)
TYPES = {{"Real": Real, "Integer": Integer, "Boolean": Boolean}}


class {identifier}(Fmi2Slave):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.values = {{}}
        for name, kind, causality, variability, start in VARIABLES:
            self.values[name] = start
            options = dict(
                causality=getattr(Fmi2Causality, causality),
                variability=getattr(Fmi2Variability, variability),
                getter=lambda n=name: self.values[n],
            )
            if causality == "output":
                options["initial"] = Fmi2Initial.exact
            else:
                options["setter"] = lambda v, n=name: self.values.__setitem__(n, v)
            self.register_variable(TYPES[kind](name, **options))

    def do_step(self, current_time, step_size):
        return True
'''


def _floor_variables(fmu: Path) -> list[tuple[str, str, str, str, float | int | bool]]:
    from fmpy import read_model_description

    out = []
    for v in read_model_description(str(fmu)).modelVariables:
        if v.causality not in ("parameter", "input", "output") or v.type not in (
            "Real",
            "Integer",
            "Boolean",
        ):
            continue
        convert = {"Real": float, "Integer": int, "Boolean": bool}[v.type]
        start = convert(v.start) if v.start not in (None, "") else convert(0)
        if v.type == "Boolean" and isinstance(v.start, str):
            start = v.start.lower() == "true"
        variability = v.variability or ("continuous" if v.type == "Real" else "discrete")
        if v.causality in ("input", "output"):
            variability = "continuous" if v.type == "Real" else "discrete"
        out.append((v.name, v.type, v.causality, variability, start))
    return out


def build_floor_system(ssp: Path, work: Path) -> Path:
    """A directory SSP with the same SSD and SSV as ``ssp`` whose FMUs are trivial pythonfmu FMUs
    with the real FMUs' parameters, inputs and outputs (same names, causalities, types).

    The FMUs are built by ``python -m pythonfmu build`` in a fresh interpreter: once a pythonfmu
    FMU has run in this process, ``import pythonfmu`` resolves to the copy inside that FMU's
    resources (which has no binaries) and the builder would pack an FMU without its library."""
    import subprocess
    import sys

    from master.ssp import load_system

    system = load_system(ssp, extract_dir=work / "real")
    floor = work / "floor"
    (floor / "resources").mkdir(parents=True)
    for name in (p.name for p in system.root.iterdir() if p.suffix in (".ssd", ".ssv")):
        shutil.copy2(system.root / name, floor / name)
    for component in system.components:
        real = system.fmu_path(component)
        identifier = f"NibbleFloor{component.name.capitalize()}"
        script = work / "src" / f"{identifier}.py"
        script.parent.mkdir(exist_ok=True)
        script.write_text(
            FLOOR_SCRIPT.format(model=real.stem, identifier=identifier, variables=_floor_variables(real))
        )
        subprocess.run(
            [sys.executable, "-m", "pythonfmu", "build", "-f", str(script), "-d", str(work / "built")],
            check=True,
            capture_output=True,
            cwd=work,
        )
        target = floor / component.source
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(work / "built" / f"{identifier}.fmu", target)
    return floor


class FmuCallTimer:
    """Wraps the FMPy ``FMU2Slave`` methods a master calls per step and sums their wall time."""

    METHODS = (
        "setReal",
        "getReal",
        "setInteger",
        "getInteger",
        "setBoolean",
        "getBoolean",
        "doStep",
        "getFMUstate",
        "setFMUstate",
        "freeFMUstate",
    )

    def __init__(self) -> None:
        self.seconds = 0.0
        self.calls = 0
        self.counts: dict[str, int] = {}
        self._saved: dict[str, Callable] = {}

    def __enter__(self) -> FmuCallTimer:
        from fmpy.fmi2 import FMU2Slave

        for name in self.METHODS:
            original = getattr(FMU2Slave, name)
            self._saved[name] = original
            setattr(FMU2Slave, name, self._wrap(original, name))
        return self

    def __exit__(self, *exc: object) -> None:
        from fmpy.fmi2 import FMU2Slave

        for name, original in self._saved.items():
            setattr(FMU2Slave, name, original)

    def _wrap(self, method: Callable, name: str = "") -> Callable:
        clock = time.perf_counter
        counts = self.counts
        counts.setdefault(name, 0)

        def timed(*args, **kwargs):
            start = clock()
            try:
                return method(*args, **kwargs)
            finally:
                self.seconds += clock() - start
                self.calls += 1
                counts[name] += 1

        return timed

    @staticmethod
    def wrapper_cost_s(n: int = 200_000) -> float:
        """Wall time the wrapper adds per call (outside the timed interval counted as master)."""
        timer = FmuCallTimer()

        def noop(*_a, **_k):
            return None

        wrapped = timer._wrap(noop)
        start = time.perf_counter()
        for _ in range(n):
            noop(1, 2)
        bare = time.perf_counter() - start
        start = time.perf_counter()
        for _ in range(n):
            wrapped(1, 2)
        return max(0.0, (time.perf_counter() - start - bare) / n - timer.seconds / n)


def time_system(system_path: Path, duration: float, step: float, parameters=None) -> dict[str, float]:
    """Wall time of ``master.run``; the time per step is taken between the first and the last
    progress callback, so extracting, instantiating and freeing the FMUs are not in it."""
    from master.simulation import run as master_run

    marks: list[tuple[int, float]] = []

    def progress(done: int, _total: int, _time: float) -> None:
        marks.append((done, time.perf_counter()))

    start = time.perf_counter()
    master_run(system_path, stop_time=duration, step=step, parameters=parameters, progress=progress)
    wall = time.perf_counter() - start
    (first, t_first), (last, t_last) = marks[0], marks[-1]
    us_per_step = (t_last - t_first) / (last - first) * 1e6
    steps = round(duration / step)
    return {
        "wall_s": wall,
        "setup_s": wall - us_per_step * 1e-6 * steps,  # instantiate, initialise, free
        "real_time_factor": wall / duration,
        "us_per_step": us_per_step,
        "steps": steps,
    }


def master_overhead(system_path: Path, duration: float, step: float) -> dict[str, float]:
    """Share of the stepping phase's wall time spent outside FMU calls (FMPy ``FMU2Slave``
    methods), between the first and the last progress callback; the timer's own cost per call
    is measured and removed from the outside time."""
    from master.simulation import run as master_run

    per_call = FmuCallTimer.wrapper_cost_s()
    marks: list[tuple[int, float, float, int]] = []
    with FmuCallTimer() as timer:

        def progress(done: int, _total: int, _time: float) -> None:
            marks.append((done, time.perf_counter(), timer.seconds, timer.calls))

        start = time.perf_counter()
        master_run(system_path, stop_time=duration, step=step, progress=progress)
        wall = time.perf_counter() - start
    (d0, w0, f0, c0), (d1, w1, f1, c1) = marks[0], marks[-1]
    stepping, in_fmu, calls = w1 - w0, f1 - f0, c1 - c0
    outside = stepping - in_fmu
    corrected = max(0.0, outside - calls * per_call)
    return {
        "wall_s": wall,
        "stepping_s": stepping,
        "fmu_s": in_fmu,
        "calls_per_step": calls / (d1 - d0),
        "outside_fraction": outside / stepping,
        "outside_fraction_corrected": corrected / stepping,
        "outside_us_per_step": corrected / (d1 - d0) * 1e6,
        "whole_run_outside_fraction": 1.0 - timer.seconds / wall,  # includes FMU extraction and loading
        "wrapper_us_per_call": per_call * 1e6,
    }


UNIT_PATHS = ("fmus/tire/", "fmus/suspension/", "fmus/steering/", "/tire/", "/suspension/", "/steering/")
PROFILE_GROUPS = (
    ("unit integrator + adapter (fmus/common/)", ("fmus/common/", "/common/")),
    ("unit equations (fmus/<unit>/)", UNIT_PATHS),
    ("pythonfmu (Python side)", ("pythonfmu/",)),
    ("FMPy wrappers", ("fmpy/",)),
    ("master/", ("master/",)),
    ("numpy / scipy", ("numpy/", "scipy/")),
)  # fmt: skip


def profile_groups(system_path: Path, duration: float, step: float, top: int = 12) -> dict[str, Any]:
    """cProfile of one run: own (tottime) seconds per code group, and the top functions."""
    import cProfile
    import pstats

    from master.simulation import run as master_run

    profiler = cProfile.Profile()
    profiler.enable()
    master_run(system_path, stop_time=duration, step=step)
    profiler.disable()
    stats = pstats.Stats(profiler)
    groups: dict[str, float] = {name: 0.0 for name, _ in PROFILE_GROUPS}
    groups["builtins / ctypes / other"] = 0.0
    rows = []
    for (filename, line, function), (_cc, _nc, tottime, _ct, _callers) in stats.stats.items():
        path = filename.replace("\\", "/")
        group = next((name for name, keys in PROFILE_GROUPS if any(k in path for k in keys)), None)
        groups[group or "builtins / ctypes / other"] += tottime
        rows.append((tottime, f"{Path(path).name}:{line} {function}"))
    total = sum(groups.values())
    rows.sort(reverse=True)
    return {
        "total_s": total,
        "groups": {k: v / total for k, v in groups.items()},
        "top": [(name, t / total) for t, name in rows[:top]],
    }


def _warm(client) -> None:
    def load() -> int:
        import master.simulation  # noqa: F401
        import nibble.sweep  # noqa: F401

        return os.getpid()

    client.run(load)


def sweep_speedup(
    ssp: Path, runs: int, duration: float, step: float, worker_counts: tuple[int, ...] = (1, 2)
) -> list[dict[str, float]]:
    """Wall time of the same ``runs`` runs (fresh caches) on each number of local workers."""
    import tempfile

    from .sweep import dask_client, run_specs, sweep_specs

    speeds = list(np.linspace(60.0, 85.0, runs))
    specs = sweep_specs(speeds, [28.0], duration, step, ssp=ssp)
    out = []
    for n in worker_counts:
        with tempfile.TemporaryDirectory(prefix="nibble-bench-sweep-") as cache:
            start = time.perf_counter()
            with dask_client(workers=n) as client:
                _warm(client)
                ready = time.perf_counter()
                records = run_specs(specs, cache, client, progress=False)
                done = time.perf_counter()
            closed = time.perf_counter()
        assert all(r["status"] == "complete" and not r["cached"] for r in records)
        out.append(
            {
                "workers": n,
                "sweep_s": done - ready,
                "startup_s": ready - start,
                "total_s": closed - start,
                "compute_s": sum(r["wall_s"] for r in records),
                "loadavg_1min": os.getloadavg()[0],
            }
        )
    return out


def run_system_benchmarks(
    out_dir: Path,
    duration: float = 5.0,
    step: float = STEP,
    sweep_runs: int = 32,
    sweep_duration: float = 1.0,
    unit_rows: list[tuple[str, float]] | None = None,
    skip_sweep: bool = False,
) -> dict[str, Any]:
    import tempfile

    ssp = REPO / "dist" / "FrontCorner.ssp"
    load_before = os.getloadavg()
    started = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="nibble-bench-") as tmp:
        work = Path(tmp)
        floor = build_floor_system(ssp, work)
        print("built the floor system (trivial pythonfmu FMUs)")
        full = time_system(ssp, duration, step)
        print(f"full system: {full['wall_s']:.2f} s for {duration:g} s, {full['us_per_step']:.0f} us/step")
        trivial = time_system(floor, duration, step)
        print(f"floor:       {trivial['wall_s']:.2f} s, {trivial['us_per_step']:.0f} us/step")
        overhead = master_overhead(ssp, duration, step)
        floor_overhead = master_overhead(floor, duration, step)
        print(f"outside FMU calls: {overhead['outside_fraction_corrected'] * 100:.1f} % (full system)")
        profile = profile_groups(ssp, min(duration, 1.0), step)
        floor_profile = profile_groups(floor, min(duration, 1.0), step)
    sweep = [] if skip_sweep else sweep_speedup(ssp, sweep_runs, sweep_duration, step)
    for s in sweep:
        print(f"sweep {sweep_runs} runs on {s['workers']} worker(s): {s['sweep_s']:.1f} s")
    results = {
        "duration_s": duration,
        "step_s": step,
        "full": full,
        "floor": trivial,
        "overhead": overhead,
        "floor_overhead": floor_overhead,
        "profile": profile,
        "floor_profile": floor_profile,
        "sweep": sweep,
        "sweep_runs": sweep_runs,
        "sweep_duration_s": sweep_duration,
        "loadavg_before": load_before,
        "loadavg_after": os.getloadavg(),
        "cpus": os.cpu_count(),
        "wall_s": time.perf_counter() - started,
        "unit_rows": unit_rows or [],
    }
    write_text_atomic(out_dir / "benchmarks.json", json.dumps(results, indent=1))
    write_text_atomic(out_dir / "BENCHMARKS.md", benchmarks_markdown(results, unit_rows or []))
    return results


def benchmarks_markdown(r: Mapping[str, Any], unit_rows: list[tuple[str, float]]) -> str:
    full, floor, ov = r["full"], r["floor"], r["overhead"]
    ratio = full["us_per_step"] / floor["us_per_step"]
    outside = ov["outside_fraction_corrected"]
    floor_outside = r["floor_overhead"]["outside_fraction_corrected"]
    groups = r["profile"]["groups"]
    eq_share = groups["unit equations (fmus/<unit>/)"] + groups["unit integrator + adapter (fmus/common/)"]
    lines = [
        "# Performance benchmarks",
        "",
        f"Produced by `nibble bench` in {r['wall_s']:.0f} s on this machine ({r['cpus']} cores, shared:"
        f" 1-min load average {r['loadavg_before'][0]:.1f} before, {r['loadavg_after'][0]:.1f} after)."
        " Gauss-Seidel,"
        f" {r['step_s'] * 1e3:g} ms communication step, {r['duration_s']:g} s simulated, all connected"
        " variables recorded (the default of `master.run`).",
        "",
        "| measurement | value | target | met |",
        "|---|---|---|---|",
        f"| 1. full system: wall time for {r['duration_s']:g} s | {full['wall_s']:.2f} s (setup"
        f" {full['setup_s']:.2f} s) | - | - |",
        f"| 1. full system: real-time factor (wall / simulated) | {full['real_time_factor']:.2f} | - | - |",
        f"| 1. full system: per communication step | {full['us_per_step']:.0f} us | - | - |",
        f"| 2. floor (trivial FMUs, same master): per step | {floor['us_per_step']:.0f} us"
        f" (RTF {floor['real_time_factor']:.2f}) | - | - |",
        f"| 2. full / floor | **{ratio:.1f}x** | <= 4x | {'yes' if ratio <= 4 else 'no'} |",
        f"| 3. wall time outside FMU calls (master overhead), full system | **{outside * 100:.1f} %**"
        f" ({ov['outside_fraction'] * 100:.1f} % before removing the timer's own"
        f" {ov['wrapper_us_per_call']:.2f} us x {ov['calls_per_step']:.0f} calls/step) | <= 10 % |"
        f" {'yes' if outside <= 0.10 else 'no'} |",
        f"| 3. the same on the floor system | {floor_outside * 100:.1f} % | - | - |",
    ]
    if r["sweep"]:
        one = next(s for s in r["sweep"] if s["workers"] == 1)
        for s in r["sweep"]:
            if s["workers"] == 1:
                continue
            speedup = one["sweep_s"] / s["sweep_s"]
            lines.append(
                f"| 4. sweep of {r['sweep_runs']} runs ({r['sweep_duration_s']:g} s each),"
                f" {s['workers']} workers vs 1 | **{speedup:.2f}x** ({one['sweep_s']:.1f} s ->"
                f" {s['sweep_s']:.1f} s; with cluster"
                f" start-up {one['total_s']:.1f} s -> {s['total_s']:.1f} s) | >= 1.8 |"
                f" {'yes' if speedup >= 1.8 else 'no'} |"
            )
    lines += [
        "",
        "## Where the time goes (cProfile of a 1 s run, own time per code group)",
        "",
        "| code | full system | floor |",
        "|---|---|---|",
        *[
            f"| {name} | {share * 100:.1f} % | {r['floor_profile']['groups'].get(name, 0.0) * 100:.1f} % |"
            for name, share in groups.items()
        ],
        "",
        "Top functions of the full system (own time, share of the profiled run):",
        "",
        *[f"- {share * 100:.1f} % `{name}`" for name, share in r["profile"]["top"]],
        "",
        "## What bounds each target",
        "",
        f"- **Full vs floor ({ratio:.1f}x)**: the floor costs {floor['us_per_step']:.0f} us per step: three"
        " pythonfmu FMUs driven through FMPy (ctypes marshalling, pythonfmu's C-to-Python call per"
        " getReal/setReal/doStep and per variable getter) plus the master. The difference,"
        f" {full['us_per_step'] - floor['us_per_step']:.0f} us per step, is the units' own work:"
        f" {eq_share * 100:.0f} % of the profiled full run is in the unit equations, their TR-BDF2"
        " integrator and the adapter (pure-Python float arithmetic and small numpy linear solves per"
        " Newton iteration). "
        + (
            "The target is met."
            if ratio <= 4
            else "The target is missed because of that numerical work, which this issue may not change;"
            " options for the unit owners: fewer Newton iterations per substep (reuse the factorised"
            " Jacobian across substeps), a larger max_substep where stability allows, numba or a"
            " generated C kernel for derivatives/Jacobian, or one FMU step covering several"
            " communication steps of a slow unit."
        ),
        f"- **Master overhead ({outside * 100:.1f} %)**: per step the master makes"
        f" {ov['calls_per_step']:.0f} FMPy calls and spends"
        f" {ov.get('outside_us_per_step', float('nan')):.0f} us outside them (floor system:"
        f" {r['floor_overhead'].get('outside_us_per_step', float('nan')):.0f} us,"
        f" {floor_outside * 100:.0f} % of its wall time): resolving and holding the exchanged values,"
        " divergence checks, extrapolation and recording one row of every connected variable. "
        + (
            "Within the target because the FMU calls dominate."
            if outside <= 0.10
            else "Above target. The largest master items in the profile are `Execution.get_values` and"
            " `set_values`, which regroup the variables by FMI type on every call; caching that grouping"
            " per variable list, and recording only the variables a study needs"
            " (`record_connected=False`, as `nibble sweep` does), are small, safe changes for the master's"
            " owner. The remaining cost is per-step Python bookkeeping that a pure-Python master pays."
        ),
    ]
    if r["sweep"]:
        two = next((s for s in r["sweep"] if s["workers"] == 2), None)
        one = next(s for s in r["sweep"] if s["workers"] == 1)
        if two is not None:
            speedup = one["sweep_s"] / two["sweep_s"]
            per_run_1 = one["compute_s"] / r["sweep_runs"]
            per_run_2 = two["compute_s"] / r["sweep_runs"]
            lines.append(
                f"- **Sweep speed-up ({speedup:.2f}x)**: the runs are independent processes (one thread each,"
                " no shared state), so the ideal is 2.0 on 2 cores. A run took"
                f" {per_run_1:.2f} s on average with 1 worker and {per_run_2:.2f} s with 2: CPU contention"
                f" alone bounds the speed-up at 2 x {per_run_1:.2f} / {per_run_2:.2f} ="
                f" {2 * per_run_1 / per_run_2:.2f}; the rest is scheduling and the tail. "
                + (
                    "Met."
                    if speedup >= 1.8
                    else f"Missed: the machine has {r['cpus']} cores and was shared with other work"
                    f" (load average {r['loadavg_before'][0]:.1f} -> {r['loadavg_after'][0]:.1f}), so the"
                    " second worker competes for a core that is not free; the Dask scheduler and the client"
                    " also need some CPU, and the last runs leave one worker idle (tail effect)."
                )
            )
    if unit_rows:
        lines += [
            "",
            "## Unit FMUs alone (setReal + doStep + getReal through FMPy, 1 ms)",
            "",
            "| FMU | us per step |",
            "|---|---|",
            *[f"| {m} | {us:.1f} |" for m, us in unit_rows],
        ]
    lines.append("")
    return "\n".join(lines)
