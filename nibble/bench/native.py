"""``nibble bench --native``: the speed targets of the native build, measured in one run.

1. our master's own time per step against Ecos (and libcosim) on the same SSP with trivial C
   FMUs of the real interface, Jacobi and Gauss-Seidel, 1 ms (`master_speed`, `native_floor`);
2. each native unit's time per step against its pythonfmu FMU in the same C host
   (`native_speed`);
3. the front corner on native FMUs, our master against Ecos on the same SSP, per step;
4. its real-time factor at the default step with our master (Gauss-Seidel, every connected
   variable recorded, as ``nibble run``);
5. the 144-run sweep (55:90:1 mph x 0, 15, 28, 36 g, 3 s each) on a local cluster of 2 workers,
   as ``nibble sweep`` runs it by default;
6. ``nibble run`` recording every contract signal at every step (CSV; every 4th step; NPY),
   wall time per simulated second against Ecos's command-line program (`commands.recording`).

Only native FMUs of this checkout are timed (`native_check`): a missing or stale one leaves its
figures unmeasured, reported as missed with what is missing. Writes ``BENCHMARKS.md`` and
``benchmarks-native.json`` into the output folder.
"""

from __future__ import annotations

import json
import os
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from ..defaults import DEFAULT_SYSTEM, DIST, NATIVE_DIST, STEP_S
from ..results_io import write_text_atomic
from .commands import recording
from .native_check import NativeStatus, native_status
from .native_markdown import native_markdown

#: The grid of target 5: ``nibble sweep``'s defaults.
SWEEP_SPEEDS = tuple(float(v) for v in range(55, 91))
SWEEP_IMBALANCES = (0.0, 15.0, 28.0, 36.0)


def unit_speeds(
    status: NativeStatus, reference_dist: Path, say: Callable[[str], None]
) -> list[dict[str, Any]]:
    """Target 2: CPU time per step of each current native unit and its pythonfmu FMU."""
    from .native_speed import CASES, compare

    cases = tuple(c for c in CASES if c.model in status.units)
    if not cases:
        return []
    native_dist = next(iter(status.units.values())).parent
    rows = compare(cases, reference_dist, native_dist)
    for r in rows:
        python, native = r["pythonfmu_cpu_us"], r["native_cpu_us"]
        say(f"{r['model']:12s} pythonfmu {python:8.1f} us, native {native:6.2f} us: {r['cpu_speedup']:.0f}x")
    return rows


def real_time_factor(ssp: Path, duration: float, step: float, repeats: int = 3) -> dict[str, float]:
    """Target 4: ``nibble run``'s way (Gauss-Seidel, connected variables recorded in memory), the
    best of `repeats` runs: per step between the first and the last progress callback, and the
    whole run with loading, instantiating and freeing the FMUs."""
    from .system import time_system

    runs = [time_system(ssp, duration, step) for _ in range(repeats)]
    best = min(runs, key=lambda r: r["us_per_step"])
    return {
        **best,
        "real_time_factor": min(r["real_time_factor"] for r in runs),
        "stepping_rtf": best["us_per_step"] * 1e-6 / step,
        "duration_s": duration,
        "step_s": step,
        "repeats": repeats,
    }


def sweep_wall_time(workers: int = 2) -> dict[str, Any]:
    """Target 5: ``nibble sweep --runup none --workers 2`` with its defaults otherwise (the native
    build when built, the 144-run grid, 3 s each, Gauss-Seidel, 1 ms) on a fresh cache, timed
    from outside as a user waits for it, with what its ``sweep.json`` says."""
    from .commands import time_command

    with tempfile.TemporaryDirectory(prefix="nibble-bench-sweep-") as folder:
        out = Path(folder) / "sweep"
        argv = [sys.executable, "-m", "nibble.cli", "sweep", "--runup", "none", "--workers", str(workers)]
        timed = time_command([*argv, "--out", str(out)], Path(folder))
        summary = json.loads((out / "sweep.json").read_text())
    runs = max(1, summary["runs"])
    return {
        "runs": summary["runs"],
        "failed": summary["failed"],
        "inaccurate": summary["inaccurate"],
        "build": summary["build"],
        "workers": workers,
        "duration_s": summary["duration_s"],
        "step_s": summary["step_s"],
        "algorithm": summary["algorithm"],
        "wall_s": timed["wall_s"],
        "sweep_wall_s": summary["wall_s"],
        "compute_s": summary["compute_s"],
        "per_run_s": summary["compute_s"] / runs,
    }


def run_native_benchmarks(
    out_dir: Path,
    native_dist: Path = NATIVE_DIST,
    reference_dist: Path = DIST,
    reference_ssp: Path = DEFAULT_SYSTEM,
    steps: int = 5000,
    repeats: int = 5,
    rtf_duration: float = 5.0,
    say: Callable[[str], None] = print,
) -> dict[str, Any]:
    """Measure every target (see the module docstring) and write ``BENCHMARKS.md``."""
    from .master_speed import compare_masters
    from .native_floor import build_native_floor_system

    started, load_before = time.perf_counter(), os.getloadavg()
    status = native_status(native_dist, reference_dist, reference_ssp=reference_ssp)
    if status.problems:
        say("not measured with native FMUs: " + status.summary())
    results: dict[str, Any] = {"native": {"units": sorted(status.units), "problems": status.problems}}
    if not reference_ssp.exists():
        results["problems"] = {"floor": f"{reference_ssp} is missing: run `nibble build`"}
    else:
        with tempfile.TemporaryDirectory(prefix="nibble-bench-native-") as tmp:
            floor = build_native_floor_system(reference_ssp, Path(tmp))
            say(
                f"target 1: our master's own time per step, trivial C FMUs ({steps} steps, best of {repeats})"
            )
            results["floor"] = compare_masters(floor, 1e-3, steps, repeats, say=say)
    results["units"] = unit_speeds(status, reference_dist, say)
    if status.ssp is not None:
        say(f"target 3: the front corner on native FMUs at {STEP_S * 1e3:g} ms, ours against Ecos")
        results["system"] = compare_masters(status.ssp, STEP_S, steps, repeats, say=say)
        results["rtf"] = real_time_factor(status.ssp, rtf_duration, STEP_S, min(repeats, 3))
        rtf = results["rtf"]
        say(f"target 4: real-time factor {rtf['stepping_rtf']:.3f} ({rtf['real_time_factor']:.3f} whole run)")
        results["sweep"] = sweep_wall_time()
        say(f"target 5: {results['sweep']['runs']} runs in {results['sweep']['wall_s']:.1f} s")
        say("target 6: nibble run recording every contract signal, against Ecos's command line")
        results["recording"] = recording(status.ssp, STEP_S, repeats, say=say)
    results.update(
        cpus=os.cpu_count(),
        loadavg_before=load_before,
        loadavg_after=os.getloadavg(),
        wall_s=time.perf_counter() - started,
        sweep_grid=[len(SWEEP_SPEEDS), len(SWEEP_IMBALANCES)],
    )
    out_dir.mkdir(parents=True, exist_ok=True)
    write_text_atomic(out_dir / "benchmarks-native.json", json.dumps(results, indent=1, default=str))
    write_text_atomic(out_dir / "BENCHMARKS.md", native_markdown(results))
    say(f"wrote {out_dir / 'BENCHMARKS.md'}")
    return results
