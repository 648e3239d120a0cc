"""Communication step: convergence of every coupling scheme to the monolithic reference."""

from __future__ import annotations

import dataclasses
import json
import time
from pathlib import Path

from ..defaults import ALGORITHM, ALGORITHMS
from ..results_io import write_text_atomic
from ..studies import cases as studies
from .figures import convergence_figure


def _error(rows: list[dict], algorithm: str, extrapolation: str, step: float) -> float | None:
    for r in rows:
        if (r["algorithm"], r["extrapolation"], r["step_s"]) == (algorithm, extrapolation, step):
            return r["sw_acc_error"] if r["status"] == "ok" else None
    return None


def _pct(x: float | None) -> str:
    return "diverged" if x is None else f"{100 * x:.2f} %"


def convergence_notes(rows: list[dict], default_step: float) -> list[str]:
    """What the table shows, read off the table itself."""
    steps = sorted({r["step_s"] for r in rows})
    gs = {h: _error(rows, ALGORITHM, "constant", h) for h in steps}
    within = [h for h in steps if gs[h] is not None and gs[h] <= 0.01]
    largest = max(within) if within else None
    h = 1e-3 if 1e-3 in steps else steps[len(steps) // 2]
    notes = [
        "- Gauss-Seidel with constant hold: "
        + ", ".join(f"{_pct(gs[x])} at {x * 1e3:g} ms" for x in steps)
        + (f"; the largest step within 1 % is {largest * 1e3:g} ms" if largest else "; none within 1 %")
        + f" (the SSD's default step: {default_step * 1e3:g} ms). FMI 2.0 CS holds inputs over a step,"
        " so every scheme is first order in the step.",
    ]
    linear, jacobi = _error(rows, ALGORITHM, "linear", h), _error(rows, "jacobi", "constant", h)
    if linear is not None and gs[h] is not None:
        worse = linear > gs[h]
        notes.append(
            f"- Linear extrapolation at {h * 1e3:g} ms: {_pct(linear)} against {_pct(gs[h])} with constant"
            " hold"
            + (
                ": larger, because the tire unit already moves the hub along the path its held position,"
                " velocity and acceleration define, so an extrapolated mean held over the step leads the"
                " hub by half a step."
                if worse
                else "."
            )
        )
    if jacobi is not None and gs[h] is not None:
        notes.append(
            f"- Jacobi at {h * 1e3:g} ms: {_pct(jacobi)} against Gauss-Seidel's {_pct(gs[h])}"
            + (
                " (smaller here: its errors in the hub and rack exchanges partly cancel in the SW"
                " amplitude, while its energy residual is larger, so the run's energy check flags it"
                " sooner)."
                if jacobi < gs[h]
                else "."
            )
        )
    plain = [r for r in rows if r["algorithm"] == ALGORITHM and r["step_s"] == h]
    iterating = [
        r
        for r in rows
        if r["algorithm"] in ALGORITHMS and ALGORITHMS[r["algorithm"]].iterates
        and (r["extrapolation"], r["status"], r["step_s"]) == ("constant", "ok", h)
    ]  # fmt: skip
    for r in iterating if plain else []:
        ratio = r["wall_s"] / max(plain[0]["wall_s"], 1e-9)
        notes.append(
            f"- The {ALGORITHMS[r['algorithm']].title} scheme at {h * 1e3:g} ms: {_pct(r['sw_acc_error'])} at"
            f" {ratio:.0f}x the wall time of {ALGORITHMS[ALGORITHM].title} (it converges each step to"
            " end-of-step inputs held over the step: implicit, still first order)."
        )
    return notes


#: Steps of the table; the native FMUs (``native``) go on to 0.125 ms, where the pythonfmu ones
#: would take hours.
STEPS = (4e-3, 2e-3, 1e-3, 5e-4, 2.5e-4)
NATIVE_STEPS = (*STEPS, 1.25e-4)
QUICK_STEPS = (4e-3, 2e-3, 1e-3)


def convergence_section(
    system, case: studies.Case, out: Path, quick: bool, default_step: float, native: bool = False
) -> str:
    """Section 7 on ``case`` (28 g at 75 mph of the set it names): table, figure, notes."""
    steps = QUICK_STEPS if quick else NATIVE_STEPS if native else STEPS
    case = dataclasses.replace(case, duration=3.0 if quick else 4.0)
    started = time.perf_counter()
    reference, rows = studies.convergence_study(system, case, steps=steps)
    wall = time.perf_counter() - started
    convergence_figure(reference, rows, out / "convergence.png")
    coarse = sum(float(r["wall_s"]) for r in rows if float(r["step_s"]) >= 5e-4)
    record = {
        "parameter_set": case.parameter_set,
        "native": native,
        "wall_s": wall,
        "wall_to_0_5_ms_s": coarse,
        "reference": reference.as_dict(),
        "runs": rows,
    }
    write_text_atomic(out / "convergence.json", json.dumps(record, indent=2))
    table = [
        "| algorithm | extrapolation | step [ms] | SW acc. [deg/s2] | error | tie rod [lbf] | error"
        " | wall [s] |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        scheme = f"| {r['algorithm']} | {r['extrapolation']} | {r['step_s'] * 1e3:g}"
        if r["status"] == "ok":
            table.append(
                f"{scheme} | {r['sw_acc_deg_s2']:.1f} | {r['sw_acc_error'] * 100:.2f} %"
                f" | {r['tie_rod_force_lbf']:.2f} | {r['tie_rod_error'] * 100:.2f} % | {r['wall_s']:.1f} |"
            )
        else:
            table.append(f"{scheme} | diverged | - | - | - | {r['wall_s']:.1f} |")
    return "\n".join(
        [
            f"## 7. Communication step: convergence to the monolithic reference, {case.parameter_set} set,"
            f" {case.imbalance_g:g} g at {case.speed_mph:g} mph",
            "",
            "Monolithic reference (the units' equations as one stiff ODE, Radau, rtol 1e-8): SW acc."
            f" {reference.sw_acc_deg_s2:.1f} deg/s2, tie rod {reference.tie_rod_force_lbf:.2f} lbf."
            f" Co-simulations on the {'native' if native else 'pythonfmu'} FMUs; the table took"
            f" {wall:.0f} s with the reference ({sum(float(r['wall_s']) for r in rows):.0f} s of runs,"
            f" {coarse:.0f} s of them at steps of 0.5 ms and more).",
            "",
            *table,
            "",
            "![convergence](convergence.png)",
            "",
            *convergence_notes(rows, default_step),
            "",
        ]
    )
