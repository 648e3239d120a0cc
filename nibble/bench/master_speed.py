"""Our master's own time per communication step against Ecos and libcosim, on the same SSP.

The SSP is the front corner with trivial C FMUs of the real interface (`native_floor`), so a
step costs what the co-simulation engine and its FMI calls cost, and almost nothing inside the
FMUs. Per scheme (Jacobi; Gauss-Seidel, which the engines do not offer) and per recording
(nothing recorded, or every connected variable, our master's default):

* **ours, total**: wall time per step of ``master.run`` between its first and its last progress
  callback (instantiation and initialisation are not in it);
* **ours, own**: the total minus the time inside FMI calls, which a second run times through
  the master's call hook (``master.execution.CallHook``: each C call, with its ctypes argument
  passing, between two clock reads);
* **Ecos, libcosim**: the stepping phase as our C hosts measure it (``stepping_seconds``, see
  ``nibble.engines.timed_run_ssp_with``), recording the same variables through their APIs.
  Their FMI calls into trivial C functions cost tens of nanoseconds, so their total is their
  own time.

Every figure is the minimum over `repeats` runs taken in turn (ours, Ecos, libcosim, ...), the
usual estimate of a cost on a shared machine: the load of other work only adds time.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from ..defaults import ALGORITHM
from ..engines import SCHEME as ENGINE_SCHEME
from .system import FmuCallTimer

#: The schemes compared: the engines' (Jacobi) and our default.
SCHEMES = tuple(dict.fromkeys((ENGINE_SCHEME, ALGORITHM)))


def connected_variables(ssp: Path) -> list[str]:
    """Every 'component.variable' of the SSD's connections (what our master records by default)."""
    import tempfile

    from master.ssp import load_system

    with tempfile.TemporaryDirectory(prefix="nibble-bench-ssd-") as tmp:
        system = load_system(ssp, extract_dir=Path(tmp) / "ssp")
        keys = []
        for c in system.connections:
            keys += [f"{c.start_element}.{c.start_connector}", f"{c.end_element}.{c.end_connector}"]
    return list(dict.fromkeys(keys))


def ours_per_step(
    ssp: Path, algorithm: str, step: float, steps: int, record: bool, hook: FmuCallTimer | None = None
) -> dict[str, float]:
    """One run of our master: wall time per step between the first and the last progress
    callback, and (with `hook`) the time per step inside the FMI calls it timed."""
    from master.simulation import run as master_run

    marks: list[tuple[int, float, float, int]] = []

    def progress(done: int, _total: int, _time: float) -> None:
        seconds, calls = (hook.seconds, hook.calls) if hook is not None else (0.0, 0)
        marks.append((done, time.perf_counter(), seconds, calls))

    master_run(
        ssp,
        stop_time=steps * step,
        step=step,
        algorithm=algorithm,
        record_connected=record,
        progress=progress,
        call_hook=hook,
    )
    (d0, w0, f0, c0), (d1, w1, f1, c1) = marks[0], marks[-1]
    return {
        "total_us": (w1 - w0) / (d1 - d0) * 1e6,
        "fmi_us": (f1 - f0) / (d1 - d0) * 1e6,
        "calls": (c1 - c0) / (d1 - d0),
    }


def engine_per_step(engine: str, ssp: Path, step: float, steps: int, record: list[str]) -> float:
    """Microseconds per step of a third-party engine's stepping phase."""
    from ..engines import timed_run_ssp_with

    run = timed_run_ssp_with(engine, ssp, steps * step, step, record=record)
    assert run.stepping_s is not None
    return run.stepping_s / steps * 1e6


def compare_masters(
    ssp: Path,
    step: float = 1e-3,
    steps: int = 5000,
    repeats: int = 5,
    engines: tuple[str, ...] = ("ecos", "libcosim"),
    say: Callable[[str], None] = print,
) -> dict[str, Any]:
    """Own time per step of our master and the engines, per scheme and recording (see the
    module docstring). Engines that cannot run here are left out with the reason."""
    from ..engines import engine_problems

    problems = {e: p for e, p in engine_problems().items() if e in engines and p}
    available = [e for e in engines if e not in problems]
    connected = connected_variables(ssp)
    rows = []
    for record in (False, True):
        best: dict[str, float] = {}
        for _ in range(repeats):
            for algorithm in SCHEMES:
                plain = ours_per_step(ssp, algorithm, step, steps, record)
                timer = FmuCallTimer()
                timed = ours_per_step(ssp, algorithm, step, steps, record, timer)
                for key, value in (
                    (f"{algorithm}.total", plain["total_us"]),
                    (f"{algorithm}.fmi", timed["fmi_us"]),
                    (f"{algorithm}.calls", timed["calls"]),
                ):
                    best[key] = min(best.get(key, value), value)
            for engine in available:
                value = engine_per_step(engine, ssp, step, steps, connected if record else [])
                best[engine] = min(best.get(engine, value), value)
        for algorithm in SCHEMES:
            total, fmi = best[f"{algorithm}.total"], best[f"{algorithm}.fmi"]
            row = {
                "algorithm": algorithm,
                "recorded": len(connected) if record else 0,
                "ours_total_us": total,
                "ours_fmi_us": fmi,
                "ours_own_us": max(0.0, total - fmi),
                "calls_per_step": best[f"{algorithm}.calls"],
                **{f"{e}_us": best[e] for e in available},
            }
            rows.append(row)
            say(
                f"{algorithm:13s} {row['recorded']:2d} recorded: ours {total:6.2f} us/step total,"
                f" {row['ours_own_us']:6.2f} own; " + ", ".join(f"{e} {best[e]:6.2f}" for e in available)
            )
    return {"rows": rows, "problems": problems, "step_s": step, "steps": steps, "repeats": repeats}
