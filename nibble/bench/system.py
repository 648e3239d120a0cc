"""System benchmarks: the full system against the floor, the master's own share, a profile and
the sweep speed-up, measured in one run side by side so the ratios compare like with like.

FMI calls are timed through the master's call hook (``master.execution.CallHook``).
"""

from __future__ import annotations

import json
import os
import time
from pathlib import Path
from typing import Any

import numpy as np

from ..defaults import DEFAULT_SYSTEM, IMBALANCE_G
from ..results_io import write_text_atomic
from .floor import build_floor_system
from .markdown import benchmarks_markdown
from .units import STEP


class FmuCallTimer:
    """A master call hook that sums the wall time and counts the calls of each FMI function."""

    def __init__(self) -> None:
        self.seconds = 0.0
        self.calls = 0
        self.counts: dict[str, int] = {}

    def __call__(self, function: str, seconds: float) -> None:
        self.seconds += seconds
        self.calls += 1
        self.counts[function] = self.counts.get(function, 0) + 1

    @staticmethod
    def cost_s(n: int = 200_000) -> float:
        """Wall time the hook adds per call (spent outside the timed interval, counted as master)."""
        timer = FmuCallTimer()
        clock = time.perf_counter
        start = clock()
        for _ in range(n):
            t0 = clock()
            timer("fmi2DoStep", clock() - t0)
        return (clock() - start) / n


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
    """Share of the stepping phase's wall time spent outside FMU calls (every FMI call goes
    through the master's call hook), between the first and the last progress callback; the
    hook's own cost per call is measured and removed from the outside time."""
    from master.simulation import run as master_run

    per_call = FmuCallTimer.cost_s()
    marks: list[tuple[int, float, float, int]] = []
    timer = FmuCallTimer()

    def progress(done: int, _total: int, _time: float) -> None:
        marks.append((done, time.perf_counter(), timer.seconds, timer.calls))

    start = time.perf_counter()
    master_run(system_path, stop_time=duration, step=step, progress=progress, call_hook=timer)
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


def check_timed_runs(records: list[dict[str, Any]]) -> None:
    """Every run of a timed sweep took all its steps, afresh. A run flagged ``inaccurate`` (its
    coupling error over the threshold: at 1 ms, some f150 speeds with the assist) took them too,
    so it times as any other; a failed or cached one would not."""
    from ..sweep.cache import RESULT_STATUSES

    untimed = [r for r in records if r["status"] not in RESULT_STATUSES or r["cached"]]
    if untimed:
        cases = ", ".join(
            f"{r['speed_mph']:g} mph: {'cached' if r['cached'] else r['status']}" for r in untimed
        )
        raise RuntimeError(
            f"the timed sweep has {len(untimed)} run(s) that did not run afresh to the end: {cases}"
        )


def sweep_speedup(
    ssp: Path, runs: int, duration: float, step: float, worker_counts: tuple[int, ...] = (1, 2)
) -> list[dict[str, float]]:
    """Wall time of the same ``runs`` runs (fresh caches) on each number of local workers."""
    import tempfile

    from ..sweep import dask_client, run_specs, sweep_specs

    speeds = list(np.linspace(60.0, 85.0, runs))
    specs = sweep_specs(speeds, [IMBALANCE_G], duration, step, ssp=ssp)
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
        check_timed_runs(records)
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

    ssp = DEFAULT_SYSTEM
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
    write_text_atomic(out_dir / "benchmarks-pythonfmu.json", json.dumps(results, indent=1))
    write_text_atomic(out_dir / "BENCHMARKS-pythonfmu.md", benchmarks_markdown(results, unit_rows or []))
    return results
