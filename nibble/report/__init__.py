"""``nibble report``: results/REPORT.md, thesis chapters 6-7 with our numbers beside the thesis's.

Both parameter sets side by side with the measurements and the thesis's model (``validation``),
the departures of f150 with their measured effects and what drives the tie-rod force
(``drivers``), the 400 deg/s2 crossing and the stability grid (``grid``), the communication-step
convergence (``convergence``), the thesis set at the thesis's 4 ms step (``thesis_step``), then
the sections of the studies that run from their own commands (sweep, sensitivity, calibration)
when their results exist; the f150 identification (``nibble calibrate --parameter-set f150``) and
the scan of the corner across the assist and the tie rod follow section 2. Every acceptance
figure is listed as met or missed. Runs
go through the sweep's run cache (``out/report_cache``) and, with a Dask client, in parallel. A
long study: it runs from its own command, not from the test suite.
"""

from __future__ import annotations

import dataclasses
import time as wallclock
from collections.abc import Callable
from pathlib import Path
from typing import Any

from ..defaults import DEFAULT_SYSTEM, IMBALANCE_G, NATIVE_SYSTEM, RESULTS, SPEED_MPH, STEP_S
from ..nvh import nibble_summary
from ..results_io import write_text_atomic
from ..studies import cases as studies
from ..studies.identification import identification_markdown
from .assist_scan import SCAN_TIE_RODS, assist_scan_section
from .convergence import convergence_section
from .drivers import departures_section, drivers_section
from .figures import integrated_case_figures
from .grid import stability_section, threshold_section
from .runs import Runner
from .thesis_step import thesis_step_section
from .validation import (
    acceptance_section,
    crossing_acceptance,
    identification_acceptance,
    integrated_section,
    speed_results,
    speed_section,
)

__all__ = ["build_report", "study_sections"]


def study_sections(out: Path) -> list[str]:
    """Sections of the studies that run from their own commands (sweep, sensitivity, calibrate).

    A record this version cannot read (an older format, a damaged file) becomes a line saying so
    and which command writes it again, never a failed report (the report's runs are done by then).
    """
    from .. import sweep
    from ..studies import calibrate, sensitivity

    studies_ = (
        ("sweep", "sweep.json", "nibble sweep", sweep.sweep_section),
        (
            "sensitivity",
            "sensitivity.json",
            "nibble sensitivity",
            lambda d: sensitivity.sensitivity_section(sensitivity.load_results(d), "sensitivity/"),
        ),
        ("calibration", "calibration.json", "nibble calibrate", calibrate.calibration_section),
    )
    sections = []
    for folder, record, command, section in studies_:
        if not (out / folder / record).exists():
            continue
        try:
            sections += [section(out / folder), ""]
        except (KeyError, TypeError, ValueError, OSError) as error:  # json errors are ValueErrors
            sections += [
                f"## {folder.capitalize()}",
                "",
                f"`{folder}/{record}` cannot be read by this version ({type(error).__name__}: {error});"
                f" `{command}` writes it again.",
                "",
            ]
    return sections


def build_report(
    out: Path = RESULTS,
    duration: float = 5.0,
    quick: bool = False,
    ssp: Path = DEFAULT_SYSTEM,
    client: Any | None = None,
    progress: bool = True,
    should_stop: Callable[[], str | None] | None = None,
    convergence_set: str = "F150",
) -> Path:
    """Run every study and write ``out/REPORT.md`` with its figures and tables (both parameter
    sets; the step convergence on ``convergence_set``)."""
    from master.ssp import open_system

    out.mkdir(parents=True, exist_ok=True)
    started = wallclock.perf_counter()
    with open_system(ssp) as system:
        step = float(system.default_experiment.step_size or STEP_S)
        runner = Runner(
            Path(ssp), system, duration, step, out / "report_cache", client, progress, should_stop
        )
        native = Path(ssp).resolve() == NATIVE_SYSTEM.resolve()
        sections, acceptance = _sections(runner, out, quick, convergence_set, native)
    elapsed = wallclock.perf_counter() - started
    header = [
        "# Validation report: nibble vs the thesis (Mangun 2006, chapters 6-7) and the test truck",
        "",
        f"Produced by `nibble report` in {elapsed / 60:.1f} min on this machine. Each case runs"
        f" {duration:g} s of the front corner (`{Path(ssp).name}`) with Gauss-Seidel coupling at the SSD's"
        f" default step ({step * 1e3:g} ms), on the parameter set named (`thesis`: the thesis's model as"
        " published; `f150`: our best prediction of the truck; PARAMETER_SETS.md). Amplitudes are"
        " first-order (wheel-order) amplitudes over the second half of a run.",
        "",
        acceptance_section(acceptance),
    ]
    if runner.failures:
        header += ["Runs that failed (reported as failed in the tables):", ""]
        header += [f"- {f}" for f in runner.failures] + [""]
    path = out / "REPORT.md"
    write_text_atomic(path, "\n".join(header + sections))
    return path


def _sections(
    runner: Runner, out: Path, quick: bool, convergence_set: str, native: bool
) -> tuple[list[str], list]:
    acceptance: list = []
    record = [*studies.RECORDED, "suspension.x_hub", "suspension.z_hub", "suspension.toe"]

    # 1. 30 g at 70 mph, both sets (time histories of f150 for the figures).
    f150_30 = runner.case("F150", 70.0, 30.0)
    result = studies.run_case(runner.system, f150_30, record=record, out_csv=out / "integrated_30g_70mph.csv")
    figures = integrated_case_figures(result, nibble_summary(result.time, result.columns), out)
    (thesis_30,) = runner.summaries([runner.case("Thesis", 70.0, 30.0)])
    text, items = integrated_section(
        {"Thesis": thesis_30, "F150": nibble_summary(result.time, result.columns)}, figures
    )
    sections, acceptance = [text], acceptance + items

    # 2. 28 g at 65-80 mph, both sets.
    speeds = studies.THESIS_SPEEDS_MPH
    by_set = {
        name: runner.summaries(
            [runner.case(name, v, IMBALANCE_G) for v in speeds], f"{name} {IMBALANCE_G:g} g"
        )
        for name in ("Thesis", "F150")
    }
    text, items = speed_section(speed_results(by_set), out)
    sections.append(text)
    acceptance += items
    identified = _identification(out)
    if identified is not None:
        sections.append(identification_markdown(identified))
    acceptance += identification_acceptance(identified)
    sections.append(assist_scan_section(runner, *_scan_inputs()))

    # 3-4. Departures of f150; what drives the tie rod.
    sections += [departures_section(runner), drivers_section(runner)]

    # 5-6. The 400 deg/s2 crossing; stability.
    text, crossing = threshold_section(runner, out, quick)
    sections.append(text)
    acceptance.append(crossing_acceptance(crossing))
    text, item = stability_section(runner, quick)
    sections.append(text)
    acceptance.append(item)

    # 7. Convergence, 28 g at 75 mph.
    case = dataclasses.replace(runner.case(convergence_set, SPEED_MPH, IMBALANCE_G), step=None)
    sections.append(convergence_section(runner.system, case, out, quick, runner.step, native))

    # 8. The thesis set at the thesis's 4 ms step.
    text, items = thesis_step_section(runner, thesis_30)
    sections.append(text)
    acceptance += items
    sections += study_sections(out)
    return sections, acceptance


def _identification(out: Path) -> dict | None:
    """The f150 identification's record (``out/calibration/f150.json``), None when not run."""
    import json

    path = out / "calibration" / "f150.json"
    return json.loads(path.read_text()) if path.exists() else None


def _scan_inputs() -> tuple[dict[str, float], dict[float, float]]:
    """The f150 steering (the declared defaults) and the K&C compliance of each scanned tie rod."""
    from fmus.steering.parameters import PARAMETERS

    from ..studies.kc import toe_compliance

    steering = {p.name: float(p.default) for p in PARAMETERS if isinstance(p.default, int | float)}
    return steering, {k: toe_compliance({"Ktr": k}, {}).deg_per_nm for k in SCAN_TIE_RODS}
