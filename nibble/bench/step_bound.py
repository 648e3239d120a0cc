"""``python -m nibble.bench.step_bound``: the wall time of one accepted fmi2DoStep is bounded.

Target: any step a unit accepts returns within 0.5 s on this machine, in both builds. The units
refuse a communication step beyond ``MAX_COMMUNICATION_STEP`` and one needing more than
``MAX_SUBSTEPS`` substeps of ``max_substep`` (fmus/common/contract.md, "Work per step"); this
times the steps at those bounds: the longest step at the default ``max_substep`` and a 1 ms step
at its declared minimum (each the most substeps a step may take), held inputs at rest and random
ones within their ranges (a unit far from rest iterates longer), and the refusals beyond. Writes
``STEP_BOUND.md`` and ``step_bound.json`` into the output folder (default results/). A benchmark,
not a test: the suite asserts the refusals, no wall time.
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from pathlib import Path
from typing import Any

import numpy as np
from fmpy.fmi1 import FMICallException

from fmus.registry import Unit, unit
from master.execution import open_fmu

from ..defaults import DIST, REPO
from ..native_build import NATIVE_DIST, native_units
from ..results_io import write_text_atomic

TARGET_S = 0.5
#: Random input vectors (within the declared ranges) per unit, case and build.
VECTORS = {"native": 40, "pythonfmu": 6}


def _minimum_substep(u: Unit) -> float | None:
    return next((p.minimum for p in u.model.PARAMETERS if p.name == "max_substep"), None)


def cases(u: Unit) -> list[tuple[str, dict[str, float], float]]:
    """(label, parameters, step) of the steps at the bounds of ``u``."""
    model = u.model
    out = [("longest step, default max_substep", {}, model.MAX_COMMUNICATION_STEP)]
    minimum = _minimum_substep(u)
    if minimum is not None:
        smallest = {"max_substep": minimum}
        out.append(("1 ms step, smallest max_substep", smallest, model.MAX_SUBSTEPS * minimum))
    return out


def _inputs(u: Unit, count: int, rng: np.random.Generator) -> tuple[list[str], np.ndarray]:
    """At rest (the start values) first, then ``count`` vectors uniform within the ranges."""
    inputs = u.model.INPUTS
    low, high = np.array([s.minimum for s in inputs]), np.array([s.maximum for s in inputs])
    rest = np.array([[s.start for s in inputs]])
    return [s.name for s in inputs], np.vstack([rest, low + (high - low) * rng.random((count, len(inputs)))])


def time_steps(fmu_path: Path, u: Unit, vectors: int, seed: int = 3) -> list[dict[str, Any]]:
    """Wall time of each accepted and refused step of every case (fresh state for each vector)."""
    rng = np.random.default_rng(seed)
    rows = []
    for label, parameters, step in cases(u):
        with open_fmu(fmu_path, log_limit=4) as fmu:
            fmu.initialize(0.0, None, parameters)
            start = fmu.get_state()
            names, values = _inputs(u, vectors, rng)
            references = [fmu.variable(n).value_reference for n in names]
            for k, vector in enumerate(values):
                fmu.set_state(start)
                fmu.fmu.setReal(references, list(vector))
                for length, what in ((step, "accepted"), (step * 1.01, "refused")):
                    began = time.perf_counter()
                    try:
                        fmu.fmu.doStep(0.0, length)
                        status = "accepted"
                    except FMICallException:
                        status = "refused"
                    wall = time.perf_counter() - began
                    rows.append(
                        {"case": label, "vector": k, "step_s": length, "status": status, "wall_s": wall}
                    )
                    if what == "accepted":
                        fmu.set_state(start)
                        fmu.fmu.setReal(references, list(vector))
            fmu.free_state(start)
    return rows


def measure() -> dict[str, Any]:
    builds = {"pythonfmu": lambda m: DIST / f"{m}.fmu", "native": lambda m: NATIVE_DIST / f"{m}.fmu"}
    results: dict[str, Any] = {"target_s": TARGET_S, "machine": platform.platform(), "units": {}}
    for u in native_units():
        model = u.model_identifier
        for build, path in builds.items():
            if not path(model).exists():
                continue
            rows = time_steps(path(model), unit(model), VECTORS[build])
            accepted = [r for r in rows if r["status"] == "accepted"]
            refused = [r for r in rows if r["status"] == "refused"]
            worst = max(accepted, key=lambda r: r["wall_s"])
            results["units"][f"{model}/{build}"] = {
                "accepted": len(accepted),
                "refused": len(refused),
                "worst_accepted_s": worst["wall_s"],
                "worst_case": f"{worst['case']} ({worst['step_s']:g} s)",
                "worst_refused_s": max((r["wall_s"] for r in refused), default=0.0),
            }
    results["worst_accepted_s"] = max(r["worst_accepted_s"] for r in results["units"].values())
    return results


def markdown(results: dict[str, Any]) -> str:
    lines = [
        "# Wall time of one fmi2DoStep at the bounds of its work",
        "",
        f"`python -m nibble.bench.step_bound` on {results['machine']}. Target: any accepted step within"
        f" {results['target_s']:g} s. Each unit's steps at its bounds (the longest communication step at"
        " the default max_substep; a 1 ms step at the smallest max_substep: 100 substeps each), from"
        " rest and with random inputs within their ranges, and the same steps 1 % longer, which the"
        " units refuse.",
        "",
        "| unit / build | accepted | worst accepted [s] | its case | refused | worst refused [s] |",
        "|---|---|---|---|---|---|",
    ]
    for key, r in results["units"].items():
        lines.append(
            f"| {key} | {r['accepted']} | {r['worst_accepted_s']:.4f} | {r['worst_case']} | {r['refused']}"
            f" | {r['worst_refused_s']:.4f} |"
        )
    verdict = "met" if results["worst_accepted_s"] <= results["target_s"] else "MISSED"
    lines += [
        "",
        f"Worst accepted step: **{results['worst_accepted_s']:.3f} s** (target {verdict}).",
        "",
        "A refused step costs what it computed: a step beyond the bounds is refused before any work,"
        " but one whose state would leave its physical range is refused at its end, after all its"
        " substeps. Driven far from its design point (random forces near 100 kN), the suspension"
        " evaluates its Newton matrix again at every substep, which the pythonfmu build does in"
        " ~15 ms: that is its worst refused step. An exit at the first substep beyond a range would"
        " bound those too; it belongs in the units' integrators (equations.py), not in the adapter.",
    ]
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=REPO / "results", help="output folder (default results/)")
    args = parser.parse_args(argv)
    results = measure()
    args.out.mkdir(parents=True, exist_ok=True)
    write_text_atomic(args.out / "step_bound.json", json.dumps(results, indent=1) + "\n")
    write_text_atomic(args.out / "STEP_BOUND.md", markdown(results))
    print(markdown(results))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
