"""The study commands of ``nibble``: ``sweep``, ``sensitivity`` and ``calibrate`` (Dask or in this
process, cached, stoppable), with their arguments; `nibble.cli` adds them to its parser."""

from __future__ import annotations

import argparse
import contextlib
import sys
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

from . import defaults
from .arguments import (
    EXIT_RUN_FAILED,
    MAX_IMBALANCE_G,
    SPEED_LIMITS_MPH,
    add_system_arguments,
    bounds,
    number,
    number_list,
    positive,
    runup,
    selected_system,
)
from .defaults import MEASURED_28G, REPO, RESULTS
from .interrupts import StopOnSignals
from .outputs import check_output_folder


def system_and_outputs(args: argparse.Namespace, *inputs: Path) -> tuple[Path, Path]:
    """The system a study runs (``--ssp`` or ``--build``: native when built, said otherwise)
    and its checked output folder."""
    ssp, note = selected_system(args.ssp, args.build)
    out = check_output_folder(args.out, inputs=[ssp, *inputs])
    if note:
        print(f"nibble {args.command}: note: {note}", file=sys.stderr)
    return ssp, out


@contextlib.contextmanager
def client_for(args: argparse.Namespace) -> Iterator[Any]:
    """A Dask client (``--scheduler`` or a local cluster of ``--workers`` processes), or None
    with ``--workers 0`` (runs one after the other in this process)."""
    from .sweep import dask_client

    if args.scheduler is None and args.workers == 0:
        yield None
        return
    with dask_client(args.scheduler, args.workers) as client:
        yield client


def run_study(args: argparse.Namespace, study: Callable[..., Any], *arguments: Any, **options: Any) -> Any:
    """``study(out, *arguments, ssp=..., client=..., **options)`` on the system, output folder
    and Dask client the command line selects (inputs named in ``arguments`` that are paths are
    checked not to be outputs)."""
    ssp, out = system_and_outputs(args, *(a for a in arguments if isinstance(a, Path)))
    with client_for(args) as client:
        return out, study(out, *arguments, ssp=ssp, client=client, **options)


def _cmd_sweep(args: argparse.Namespace, stop: StopOnSignals) -> int:
    from .sweep import run_sweep

    runup = None if args.runup is None else (*args.runup, args.runup_imbalance_g)
    out, summary = run_study(
        args, run_sweep, args.speeds_mph, args.imbalances_g, duration=args.duration, step=args.step,
        algorithm=args.algorithm, runup=runup, should_stop=stop, parameter_set=args.parameter_set,
    )  # fmt: skip
    print(
        f"parameter set {summary['parameter_set']}, imbalance as {summary['imbalance_parameter']}: "
        f"{summary['runs']} runs ({summary['computed']} computed, {summary['cached']} cached,"
        f" {summary['inaccurate']} inaccurate, {summary['failed']} failed or diverged) on the"
        f" {summary['build']} build in {summary['wall_s']:.0f} s; wrote {', '.join(summary['files'])}"
        f" and sweep.md in {out}"
    )
    return EXIT_RUN_FAILED if summary["failed"] else 0


def _cmd_sensitivity(args: argparse.Namespace, stop: StopOnSignals) -> int:
    from .studies.sensitivity import FACTORS, run_sensitivity

    unknown = [f for f in args.factors.split(",") if f not in FACTORS]
    if unknown:
        raise ValueError(f"--factors: unknown factor {unknown[0]!r}; the factors are {', '.join(FACTORS)}")

    out, results = run_study(
        args, run_sensitivity, speeds_mph=args.speeds_mph, imbalance_g=args.imbalance_g,
        duration=args.duration, step=args.step, factors=args.factors.split(","),
        parameter_set=args.parameter_set, should_stop=stop,
    )  # fmt: skip
    print(
        f"sensitivity on parameter set {results['parameter_set']} (imbalance as"
        f" {results['imbalance_parameter']}): {results['computed']} runs computed in"
        f" {results['wall_s']:.0f} s; see {out}"
    )
    return 0


def _calibration_options(args: argparse.Namespace) -> dict[str, Any]:
    from .studies.calibrate import DEFAULT_PARAMETERS

    lo, hi = args.bounds
    return {
        "measured_csv": Path(args.measured),
        "parameters": (args.parameters or ",".join(DEFAULT_PARAMETERS)).split(","),
        "imbalance_g": args.imbalance_g,
        "duration": args.duration,
        "step": args.step,
        "bounds": (lo, hi),
        "max_nfev": args.max_nfev,
        "parameter_set": args.parameter_set,
    }


def _cmd_identify_f150(args: argparse.Namespace) -> int:
    """The f150 set's identification on the truck's tests (nibble.studies.identification)."""
    from .studies.identification import run_identification

    ssp, out = system_and_outputs(args)
    record = run_identification(out, ssp, workers=max(1, args.workers))
    values = record["values"]
    print(
        f"f150 identified on the steering of {ssp.name}: boost ratio"
        f" {record['road']['assist']['boost_ratio']:.3f} (road RMS ln {record['road_rms_ln']:.3f}),"
        f" Kmesh2 {values['steering.Kmesh2']:.1f} N.m/rad, fsc {values['steering.fsc']:.4f} N.m,"
        f" Ktr {values['suspension.Ktr']:.4g} N/m; see {out / 'f150.md'}"
    )
    return 0


def _cmd_calibrate(args: argparse.Namespace, stop: StopOnSignals) -> int:
    from .studies.calibrate import run_calibration

    if args.parameters is None and (args.parameter_set or "").lower() == "f150":
        return _cmd_identify_f150(args)
    options = _calibration_options(args)
    measured = options.pop("measured_csv")
    out, c = run_study(args, run_calibration, measured, should_stop=stop, **options)
    print(f"parameter set {c.parameter_set}, imbalance as {c.imbalance_parameter}")
    for name, kind, before, after in zip(c.parameters, c.kinds, c.before, c.after, strict=True):
        print(f"{name}: {'factor ' if kind == 'factor' else ''}{before:.4g} -> {after:.4g}")
    print(f"RMS ln(model/measured): {c.residual_rms_before:.3f} -> {c.residual_rms_after:.3f}; see {out}")
    return 0


def add_parameter_set_argument(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--parameter-set",
        default=None,
        metavar="NAME",
        help="parameter set of the SSD to use (case-insensitive; default: its first, F150;"
        " also Thesis); the imbalance goes where the set puts it",
    )


def add_cluster_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--scheduler", default=None, help="address of an existing Dask scheduler")
    p.add_argument(
        "--workers",
        type=number("--workers", minimum=0, integer=True),
        default=None,
        help="local worker processes (default: the machine's cores; 0 = no Dask, run in this process)",
    )
    add_system_arguments(p)
    add_parameter_set_argument(p)


def _add_case_arguments(p: argparse.ArgumentParser, duration: float, step: float, out: Path) -> None:
    p.add_argument(
        "--duration",
        type=positive("--duration"),
        default=duration,
        help=f"simulated seconds per run (default {duration:g})",
    )
    p.add_argument(
        "--step", type=positive("--step"), default=step, help=f"communication step [s] (default {step:g})"
    )
    p.add_argument("--out", default=str(out), help=f"output folder (default: {out.relative_to(REPO)}/)")
    add_cluster_arguments(p)


def _speeds_argument(p: argparse.ArgumentParser, default: str, help: str) -> None:
    speeds = number_list("--speeds-mph", SPEED_LIMITS_MPH[0], "mph", SPEED_LIMITS_MPH[1])
    p.add_argument("--speeds-mph", type=speeds, default=default, help=help)


def _imbalance_argument(
    p: argparse.ArgumentParser, option: str = "--imbalance-g", what: str = "imbalance"
) -> None:
    limited = number(option, minimum=0.0, maximum=MAX_IMBALANCE_G, unit="g")
    default = defaults.IMBALANCE_G
    p.add_argument(option, type=limited, default=default, help=f"{what} [g] (default {default:g})")


def add_study_commands(command: Callable[..., argparse.ArgumentParser]) -> None:
    """``sweep``, ``sensitivity`` and ``calibrate``, through the parser's ``command`` helper."""
    p = command(
        "sweep",
        _cmd_sweep,
        "speed x imbalance grid on Dask (cached), table, plots and a run-up",
        stoppable=True,
    )
    _speeds_argument(p, "55:90:1", "start:stop:step or a list (default 55:90:1)")
    p.add_argument(
        "--imbalances-g",
        type=number_list("--imbalances-g", 0.0, "g", MAX_IMBALANCE_G),
        default="0,15,28,36",
        help="imbalance masses [g] (default 0,15,28,36)",
    )
    p.add_argument(
        "--algorithm",
        default=defaults.ALGORITHM,
        choices=list(defaults.ALGORITHMS),
        help="coupling scheme (default %(default)s; see nibble run --help)",
    )
    p.add_argument(
        "--runup",
        type=runup,
        default="55:90:24",
        help="run-up start_mph:end_mph:duration_s for the Campbell plot, or 'none'",
    )
    _imbalance_argument(p, "--runup-imbalance-g", "imbalance of the run-up")
    _add_case_arguments(p, defaults.SWEEP_DURATION_S, defaults.SWEEP_STEP_S, RESULTS / "sweep")

    figures = "thesis Figs. 7.7-7.10: Cb2, Isw, friction stiffness, Ktbar"
    p = command("sensitivity", _cmd_sensitivity, figures, stoppable=True)
    _speeds_argument(p, "65,70,75,80", "speeds (default 65,70,75,80)")
    _imbalance_argument(p)
    p.add_argument(
        "--factors",
        default="steering.Cb2,steering.Isw,friction_stiffness,steering.Ktbar",
        help="comma-separated factors of nibble.studies.sensitivity.FACTORS",
    )
    _add_case_arguments(
        p, defaults.SENSITIVITY_DURATION_S, defaults.SENSITIVITY_STEP_S, RESULTS / "sensitivity"
    )

    fit = "fit parameter factors to measured SW acceleration vs speed"
    p = command("calibrate", _cmd_calibrate, fit, stoppable=True)
    p.add_argument(
        "--measured", default=str(MEASURED_28G), help="CSV speed_mph,sw_acc_deg_s2 (default: thesis Fig. 7.1)"
    )
    p.add_argument(
        "--parameters",
        default=None,
        help="factors to fit: keys of nibble.studies.sensitivity.FACTORS or component.variable"
        " (default steering.Cb2,friction_stiffness; with --parameter-set f150 and no --parameters:"
        " the f150 set's identification on the truck's shaker, road and K&C tests, ~20 min)",
    )
    _imbalance_argument(p)
    p.add_argument(
        "--bounds", type=bounds, default="0.1:10", help="bounds of every factor lo:hi (default 0.1:10)"
    )
    p.add_argument(
        "--max-nfev",
        type=number("--max-nfev", minimum=1, integer=True),
        default=20,
        help="most residual evaluations (default 20)",
    )
    _add_case_arguments(
        p, defaults.CALIBRATION_DURATION_S, defaults.CALIBRATION_STEP_S, RESULTS / "calibration"
    )
