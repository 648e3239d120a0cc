"""Speed x imbalance sweeps on Dask, a per-run result cache, and the Campbell run-up.

* ``specs``: what a run is (:class:`RunSpec`) and its cache key;
* ``cache``: the records the client keeps, checked on every read;
* ``worker``: one run on a worker, from the spec and the system archive sent with it;
* ``cluster``: the Dask client and :func:`run_specs`, which schedules, caches and resumes;
* ``tables``, ``figures``: the table, the threshold crossings, the plots and the report section.

:func:`run_sweep` is the ``nibble sweep`` command's library entry.
"""

from __future__ import annotations

import json
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from ..arguments import build_of_archive
from ..defaults import ALGORITHM, DEFAULT_SYSTEM, SWEEP_DURATION_S, SWEEP_STEP_S
from ..outputs import invalidate
from ..results_io import write_text_atomic
from .cache import RESULT_STATUSES, computed_log, read_cached
from .cluster import dask_client, run_specs
from .figures import plot_campbell, plot_speed_sweep, runup_spectrogram
from .specs import (
    Ramp,
    RunSpec,
    Value,
    case_spec,
    make_spec,
    parse_range,
    runup_spec,
    ssp_digest,
    sweep_specs,
)
from .tables import crossings, sweep_markdown, sweep_section, table_rows, write_table

__all__ = [
    "RESULT_STATUSES",
    "Ramp",
    "RunSpec",
    "Value",
    "case_spec",
    "computed_log",
    "dask_client",
    "make_spec",
    "parse_range",
    "plot_campbell",
    "read_cached",
    "run_specs",
    "run_sweep",
    "runup_spec",
    "runup_spectrogram",
    "ssp_digest",
    "sweep_section",
    "sweep_specs",
]


#: What a sweep writes into its folder (besides the cache).
SWEEP_OUTPUTS = ("sweep_table.csv", "sw_acc_vs_speed.png", "campbell.png", "sweep.md", "sweep.json")


def _imbalance_parameter(specs: Sequence[RunSpec]) -> str | None:
    """The tire mass the grid's imbalance went to (the parameter that changes with imbalance_g)."""
    from ..parameter_sets import IMBALANCE_LOCATIONS

    names = {k for spec in specs for k, _ in spec.parameters if k in IMBALANCE_LOCATIONS}
    return names.pop() if len(names) == 1 else None


def run_sweep(
    out_dir: Path,
    speeds_mph: Sequence[float],
    imbalances_g: Sequence[float],
    duration: float = SWEEP_DURATION_S,
    step: float = SWEEP_STEP_S,
    algorithm: str = ALGORITHM,
    ssp: Path | str = DEFAULT_SYSTEM,
    client: Any | None = None,
    runup: tuple[float, float, float, float] | None = None,
    progress: bool = True,
    plots: bool = True,
    should_stop: Any | None = None,
    parameter_set: str | None = None,
) -> dict[str, Any]:
    """Run the grid (and the run-up ``(start_mph, end_mph, duration_s, imbalance_g)``), write
    ``sweep_table.csv``, ``sw_acc_vs_speed.png``, ``campbell.png`` and ``sweep.md`` into
    ``out_dir``; the cache is ``out_dir/cache``."""
    started = time.perf_counter()
    digest = ssp_digest(ssp)
    invalidate(out_dir / name for name in SWEEP_OUTPUTS)  # a stopped sweep leaves none of them
    specs = sweep_specs(speeds_mph, imbalances_g, duration, step, algorithm, ssp, parameter_set=parameter_set)
    chosen = specs[0].parameter_set if specs else parameter_set
    extra = (
        []
        if runup is None
        else [
            runup_spec(*runup, step=step, algorithm=algorithm, ssp=ssp, digest=digest, parameter_set=chosen)
        ]
    )
    # The run-up is the longest task: submit it first so it overlaps the grid.
    records = run_specs([*extra, *specs], out_dir / "cache", client, progress, "sweep", should_stop)
    runup_record = records[0] if extra else None
    rows = table_rows(records[len(extra) :])
    header = (
        f"nibble sweep: first-order amplitudes over the second half of {duration:g} s runs at a"
        f" {step * 1e3:g} ms step ({algorithm}); SSP {Path(ssp).name} sha256 {digest[:16]},"
        f" parameter set {chosen}"
    )
    write_table(rows, out_dir / "sweep_table.csv", header)
    files = ["sweep_table.csv"]
    if plots and rows:
        plot_speed_sweep(rows, out_dir / "sw_acc_vs_speed.png")
        files.append("sw_acc_vs_speed.png")
    if plots and runup_record is not None and runup_record["status"] in RESULT_STATUSES:
        v0, v1, t_ramp, g = runup
        title = f"Run-up {v0:g}-{v1:g} mph in {t_ramp:g} s, {g:g} g imbalance (tire.speed ramped via inputs=)"
        plot_campbell(runup_record["runup"], out_dir / "campbell.png", title)
        files.append("campbell.png")
    computed = sum(not r["cached"] for r in records)
    summary = {
        "build": build_of_archive(ssp),
        "ssp": str(ssp),
        "runs": len(records),
        "computed": computed,
        "cached": len(records) - computed,
        "inaccurate": sum(r["status"] == "inaccurate" for r in records),
        "failed": sum(r["status"] not in RESULT_STATUSES for r in records),
        "wall_s": time.perf_counter() - started,
        "compute_s": sum(r.get("wall_s", 0.0) for r in records if not r["cached"]),
        "compute_s_all_runs": sum(r.get("wall_s", 0.0) for r in records),
        "crossings_mph": crossings(rows, imbalances_g),
        "files": files,
        "duration_s": duration,
        "step_s": step,
        "algorithm": algorithm,
        "parameter_set": chosen,
        "imbalance_parameter": _imbalance_parameter(specs),
        "runup": runup,
    }
    write_text_atomic(out_dir / "sweep.md", sweep_markdown(rows, summary))
    summary["rows"] = rows
    write_text_atomic(out_dir / "sweep.json", json.dumps(summary, indent=1))
    return summary
