"""Microseconds per communication step of each built FMU through FMPy (``nibble bench``).

A benchmark, not a test: it prints figures and writes ``results/unit_benchmarks.md``. Each
FMU is stepped at 1 ms with a representative excitation: setReal(inputs) + doStep + getReal.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping
from pathlib import Path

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


def run_benchmarks(out_dir: Path, steps: int = 2000) -> int:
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
    return 0
