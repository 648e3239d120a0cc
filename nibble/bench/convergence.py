"""``nibble bench --convergence``: the report's step-convergence table, timed on both builds.

Target: with native units the table is re-run down to 0.125 ms in less wall time than
the pythonfmu table to 0.5 ms. Both tables run the schemes of the report (`nibble.studies.cases.
SCHEMES`) on the f150 set, 28 g at 75 mph, 4 s per run, the pythonfmu one at 4, 2, 1 and 0.5 ms
and the native one at those and 0.25 and 0.125 ms, one run after the other in this process. The
wall time is that of the co-simulation runs (the monolithic reference is the same Python solver
for both and is computed once, at 0.125 ms, for the errors). Writes ``CONVERGENCE-TIME.md`` and
``convergence-time.json`` into the output folder.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from ..defaults import DEFAULT_SYSTEM, NATIVE_SYSTEM
from ..results_io import write_text_atomic
from ..studies import cases

PYTHONFMU_STEPS = (4e-3, 2e-3, 1e-3, 5e-4)
NATIVE_STEPS = (*PYTHONFMU_STEPS, 2.5e-4, 1.25e-4)


def _case(system: Any) -> cases.Case:
    """The report's convergence case: f150, 28 g at 75 mph, 4 s."""
    return cases.resolve(cases.Case(parameter_set="F150", duration=4.0), system)


def timed_table(ssp: Path, steps: tuple[float, ...], reference: Any) -> dict[str, Any]:
    """The convergence rows of ``ssp`` at ``steps`` and the wall time they took."""
    from master.ssp import open_system

    with open_system(ssp) as system:
        case = _case(system)
        started = time.perf_counter()
        _, rows = cases.convergence_study(system, case, steps=steps, reference=reference)
        wall = time.perf_counter() - started
    return {"ssp": ssp.name, "steps_s": list(steps), "wall_s": wall, "runs": rows}


def run_convergence_benchmark(out_dir: Path, say: Callable[[str], None] = print) -> dict[str, Any]:
    """Both tables, the comparison and the verdict; writes the markdown and the JSON."""
    from master.ssp import open_system

    from ..nvh import nibble_summary

    with open_system(NATIVE_SYSTEM) as system:
        monolithic = cases.run_monolithic_case(system, _case(system), output_step=min(NATIVE_STEPS))
        reference = nibble_summary(monolithic.time, monolithic.columns)
    say(f"reference: SW {reference.sw_acc_deg_s2:.1f} deg/s2")
    native = timed_table(NATIVE_SYSTEM, NATIVE_STEPS, reference)
    say(f"native to 0.125 ms: {native['wall_s']:.1f} s")
    python = timed_table(DEFAULT_SYSTEM, PYTHONFMU_STEPS, reference)
    say(f"pythonfmu to 0.5 ms: {python['wall_s']:.1f} s")
    met = native["wall_s"] < python["wall_s"]
    results = {"pythonfmu": python, "native": native, "met": met}
    write_text_atomic(out_dir / "convergence-time.json", json.dumps(results, indent=1, default=str))
    lines = [
        "# Step-convergence table: wall time on the two builds",
        "",
        "Produced by `nibble bench --convergence`. The report's schemes on the f150 set, 28 g at 75 mph,"
        " 4 s per run, one run after the other; the wall time of the co-simulation runs.",
        "",
        "| build | steps [ms] | runs | wall [s] |",
        "|---|---|---:|---:|",
        *(
            f"| {name} | {', '.join(f'{h * 1e3:g}' for h in t['steps_s'])} | {len(t['runs'])}"
            f" | {t['wall_s']:.1f} |"
            for name, t in (("pythonfmu", python), ("native", native))
        ),
        "",
        f"Target: the native table to 0.125 ms in less wall time than the pythonfmu table to 0.5 ms:"
        f" {native['wall_s']:.1f} s against {python['wall_s']:.1f} s, **{'met' if met else 'missed'}**"
        f" ({python['wall_s'] / native['wall_s']:.0f}x less).",
        "",
    ]
    write_text_atomic(out_dir / "CONVERGENCE-TIME.md", "\n".join(lines))
    say(f"wrote {out_dir / 'CONVERGENCE-TIME.md'}")
    return results
