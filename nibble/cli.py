"""The ``nibble`` command: build the FMUs, run cases, studies, sweeps, reports and benchmarks.

One error convention for every sub-command (docs/USER_GUIDE.md, "Safety and failure behaviour"): a
bad option, parameter, input file or output path is reported with what is wrong and its limit and
exits with status 2; a run that failed or diverged, or results that could not be written (a full
disk), exit with 1; Ctrl-C and SIGTERM exit with 130 and 143 after a clean stop.
"""

from __future__ import annotations

import argparse
import importlib
import shlex
import sys
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from fmus.common.roles import ROLES

from .arguments import EXIT_BAD_INPUT, EXIT_RUN_FAILED, number, positive
from .cli_studies import add_cluster_arguments, add_study_commands, run_study
from .defaults import DIST, REPO, RESULTS, SSP_DIR
from .interrupts import StopOnSignals
from .outputs import OutputError, check_output_folder


def _cmd_build(args: argparse.Namespace) -> int:
    from fmus.build_stamp import write_stamp

    from .dist import build_all, build_all_native
    from .system import pack_front_corner, pack_native_front_corner

    dist = Path(args.dist)
    built = build_all(dist)
    native = build_all_native(dist / "native", dist)  # says so and builds none without a C compiler
    built += native
    if (SSP_DIR / "SystemStructure.ssd").exists():
        built.append(pack_front_corner(dist))
        native_ssp = pack_native_front_corner(dist / "native") if native else None  # never stale ones
        if native_ssp is not None:
            built.append(native_ssp)
    for path in built:
        print(f"built {path.relative_to(REPO) if path.is_relative_to(REPO) else path}")
    write_stamp(REPO, dist)  # the sources this was built from, for readers of dist/
    return 0


def _cmd_ssp(args: argparse.Namespace) -> int:
    from .system import write_front_corner

    for path in write_front_corner(Path(args.dir)):
        print(f"wrote {path}")
    return 0


STUDIES = ("steering", "tire", "suspension")


def _cmd_study(args: argparse.Namespace) -> int:
    unknown = sorted(set(args.units) - set(STUDIES))
    if unknown:
        raise ValueError(f"no study for {', '.join(unknown)}: the unit studies are {', '.join(STUDIES)}")
    for unit in args.units or STUDIES:
        study = importlib.import_module(f"nibble.studies.{unit}")
        out_dir = check_output_folder(Path(args.out) / unit)
        out_dir.mkdir(parents=True, exist_ok=True)
        print(f"{unit}: running study into {out_dir}")
        study.run(out_dir)
    return 0


def _cmd_demo(args: argparse.Namespace) -> int:
    from .demo import run_default_case

    return run_default_case(Path(args.out), supervise=args.own_process)


# `nibble bench --<flag>`: the module of nibble.bench and its function, imported when asked for.
SINGLE_BENCHMARKS = {
    "convergence": ("convergence", "run_convergence_benchmark"),
    "startup": ("commands", "run_startup_benchmark"),
    "memory": ("memory", "run_memory_benchmark"),
    "native": ("native", "run_native_benchmarks"),
}


def _cmd_bench(args: argparse.Namespace) -> int:
    from .bench import run_benchmarks

    for flag, (module, function) in SINGLE_BENCHMARKS.items():
        if getattr(args, flag):
            benchmark = getattr(importlib.import_module(f".bench.{module}", __package__), function)
            benchmark(check_output_folder(args.out))
            return 0
    return run_benchmarks(
        check_output_folder(args.out),
        steps=args.steps,
        system=not args.units_only,
        duration=args.duration,
        sweep_runs=args.sweep_runs,
        sweep_duration=args.sweep_duration,
        skip_sweep=args.sweep_runs == 0,
    )


def _cmd_run(args: argparse.Namespace) -> int:
    from .run import RunRequest, run_command

    return run_command(RunRequest.from_arguments(args), supervise=args.own_process)


def _cmd_report(args: argparse.Namespace, stop: StopOnSignals) -> int:
    from .report import build_report

    _, path = run_study(
        args, build_report, duration=args.duration, quick=args.quick, should_stop=stop,
        convergence_set=args.parameter_set or "F150",
    )  # fmt: skip
    print(f"wrote {path}")
    return 0


def _cmd_env(args: argparse.Namespace) -> int:
    from .hostenv import describe

    print(describe(), end="")
    return 0


def _cmd_check(args: argparse.Namespace) -> int:
    from .contract import check_fmu

    report = check_fmu(args.fmu, args.role)
    print(report.text())
    return 0 if report.ok else 1


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="nibble", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)

    def command(name: str, func: Any, help: str, out: Path | None = None, stoppable: bool = False) -> Any:
        p = sub.add_parser(name, help=help)
        p.set_defaults(func=func, stoppable=stoppable)
        if out is not None:
            p.add_argument(
                "--out", default=str(out), help=f"results folder (default: {out.relative_to(REPO)}/)"
            )
        return p

    p = command(
        "build",
        _cmd_build,
        "build every unit into dist/<Model>.fmu (with a C compiler also dist/native/), pack the SSPs",
    )
    p.add_argument("--dist", default=str(DIST), help="output folder (default: dist/)")
    p = command(
        "ssp",
        _cmd_ssp,
        "regenerate ssp/SystemStructure.ssd and the parameter sets in ssp/resources/ from the units",
    )
    p.add_argument("--dir", default=str(SSP_DIR), help="folder to write (default: ssp/)")
    p = command("study", _cmd_study, "unit studies (acceptance figures) into results/<unit>/", RESULTS)
    p.add_argument("units", nargs="*", help=f"some of {', '.join(STUDIES)} (default: all)")
    command("demo", _cmd_demo, "run the default case and write results/", RESULTS)

    from .run import add_arguments

    add_arguments(
        command("run", _cmd_run, "run one nibble case (co-simulation or --monolithic) with a summary")
    )

    p = command(
        "report",
        _cmd_report,
        "both parameter sets against the thesis and the truck, step convergence: results/REPORT.md",
        RESULTS,
        stoppable=True,
    )
    p.add_argument(
        "--duration", type=positive("--duration"), default=5.0, help="simulated seconds per case (default 5)"
    )
    p.add_argument(
        "--quick", action="store_true", help="coarser sweep and fewer steps in the convergence study"
    )
    add_cluster_arguments(p)  # --parameter-set: the set of the convergence study (default F150)

    p = command("check", _cmd_check, "check an FMU (e.g. an OEM's) against the interface contract")
    p.add_argument("fmu", help="path of the .fmu")
    p.add_argument("--role", required=True, choices=list(ROLES))
    command("env", _cmd_env, "environment a non-Python FMI host needs for these FMUs on this machine")

    add_study_commands(command)

    p = command(
        "bench",
        _cmd_bench,
        "unit FMU timings; full system vs trivial-FMU floor, master overhead, sweep speed-up",
        RESULTS,
    )
    p.add_argument(
        "--steps",
        type=number("--steps", minimum=1, integer=True),
        default=2000,
        help="communication steps per unit measurement",
    )
    p.add_argument("--units-only", action="store_true", help="only the unit FMU timings")
    p.add_argument(
        "--native",
        action="store_true",
        help="the native build's targets: master vs Ecos, native vs pythonfmu units, RTF, 144-run sweep,"
        " nibble run's recording vs Ecos's command line",
    )
    p.add_argument(
        "--convergence",
        action="store_true",
        help="the step-convergence table on both builds, timed: CONVERGENCE-TIME.md",
    )
    p.add_argument(
        "--startup",
        action="store_true",
        help="`nibble --help` and `nibble run --duration 0.1` against importing numpy and fmpy: STARTUP.md",
    )
    p.add_argument(
        "--memory",
        action="store_true",
        help="peak RSS of `nibble run` for 2 s and 60 s at the default step, against 1.5x: MEMORY.md",
    )
    p.add_argument("--duration", type=positive("--duration"), default=5.0, help="seconds of each system run")
    p.add_argument(
        "--sweep-runs",
        type=number("--sweep-runs", minimum=0, integer=True),
        default=32,
        help="runs of the speed-up sweep (0 = skip)",
    )
    p.add_argument("--sweep-duration", type=positive("--sweep-duration"), default=1.0, help="s per sweep run")
    return parser


def _dispatch(args: argparse.Namespace) -> int:
    """Run the sub-command under the one error convention (module docstring)."""
    from master.errors import MasterError, RunInterruptedError, SimulationError

    name = f"nibble {args.command}"

    def show_warning(message: Warning | str, *_where: Any, **_ignored: Any) -> None:
        print(f"{name}: warning: {message}", file=sys.stderr)  # one line: what, not where in the code

    warnings.showwarning = show_warning
    with StopOnSignals() as stop:
        try:
            return int((args.func(args, stop) if args.stoppable else args.func(args)) or 0)
        except RunInterruptedError as error:
            print(f"{name}: {error}; what was finished is kept", file=sys.stderr)
            return stop.exit_code
        except KeyboardInterrupt:
            print(f"{name}: interrupted", file=sys.stderr)
            return stop.exit_code
        except SimulationError as error:
            print(f"{name}: {error}", file=sys.stderr)
            return EXIT_RUN_FAILED
        except (MasterError, OutputError, ValueError, KeyError, FileNotFoundError) as error:
            shown = error.args[0] if isinstance(error, KeyError) and error.args else error  # not its repr
            print(f"{name}: {shown}", file=sys.stderr)
            return EXIT_BAD_INPUT
        except OSError as error:  # the machine's, not the input's: a full disk, an I/O error
            where = f" {error.filename}" if error.filename else ""
            print(f"{name}: cannot write{where}: {error.strerror or error}", file=sys.stderr)
            return EXIT_RUN_FAILED


def main(argv: Sequence[str] | None = None) -> int:
    """The command (``argv`` None: this process is the ``nibble`` command; a run is then
    supervised from a parent, nibble.isolation) or a call from Python with its arguments."""
    args = build_parser().parse_args(argv)
    args.own_process = argv is None
    args.command_line = shlex.join(["nibble", *(sys.argv[1:] if argv is None else argv)])
    code = _dispatch(args)
    if argv is None:  # the `nibble` command itself, not a call from Python
        from .fmu_run import exit_process

        exit_process(code)
    return code


if __name__ == "__main__":
    raise SystemExit(main())
