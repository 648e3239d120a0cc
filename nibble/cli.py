"""The ``nibble`` command: build the FMUs, run the default case, unit studies and benchmarks."""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
RESULTS = REPO / "results"


def _cmd_build(args: argparse.Namespace) -> int:
    from .build import build_all
    from .system import SSP_DIR, pack_front_corner

    dist = Path(args.dist)
    built = build_all(dist)
    if (SSP_DIR / "SystemStructure.ssd").exists():
        built.append(pack_front_corner(dist))
    for path in built:
        print(f"built {path.relative_to(REPO) if path.is_relative_to(REPO) else path}")
    return 0


def _cmd_ssp(args: argparse.Namespace) -> int:
    from .system import write_front_corner

    for path in write_front_corner(Path(args.dir)):
        print(f"wrote {path}")
    return 0


def _cmd_study(args: argparse.Namespace) -> int:
    units = args.units or ["steering", "tire", "suspension"]
    for unit in units:
        try:
            study = importlib.import_module(f"fmus.{unit}.study")
        except ModuleNotFoundError:
            print(f"no study for unit {unit!r} (fmus/{unit}/study.py)", file=sys.stderr)
            return 2
        out_dir = Path(args.out) / unit
        out_dir.mkdir(parents=True, exist_ok=True)
        print(f"{unit}: running study into {out_dir}")
        study.run(out_dir)
    return 0


def _cmd_demo(args: argparse.Namespace) -> int:
    from .demo import run_default_case

    return run_default_case(Path(args.out))


def _cmd_bench(args: argparse.Namespace) -> int:
    from .bench import run_benchmarks

    return run_benchmarks(Path(args.out), steps=args.steps)


def _cmd_run(args: argparse.Namespace) -> int:
    from .run import run_command

    return run_command(args)


def _cmd_report(args: argparse.Namespace) -> int:
    from .report import build_report

    print(f"wrote {build_report(Path(args.out), duration=args.duration, quick=args.quick)}")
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
    parser = argparse.ArgumentParser(prog="nibble", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("build", help="build every unit into dist/<Model>.fmu")
    p.add_argument("--dist", default=str(REPO / "dist"), help="output folder (default: dist/)")
    p.set_defaults(func=_cmd_build)

    p = sub.add_parser("ssp", help="regenerate ssp/SystemStructure.ssd and ssp/F150.ssv from the units")
    p.add_argument("--dir", default=str(REPO / "ssp"), help="folder to write (default: ssp/)")
    p.set_defaults(func=_cmd_ssp)

    p = sub.add_parser("study", help="run unit studies (acceptance figures) into results/<unit>/")
    p.add_argument("units", nargs="*", help="steering, tire, suspension (default: all)")
    p.add_argument("--out", default=str(RESULTS), help="results folder (default: results/)")
    p.set_defaults(func=_cmd_study)

    p = sub.add_parser("demo", help="run the default case and write results/")
    p.add_argument("--out", default=str(RESULTS), help="results folder (default: results/)")
    p.set_defaults(func=_cmd_demo)

    from .run import add_arguments

    p = sub.add_parser("run", help="run one nibble case (co-simulation or --monolithic) with a summary")
    add_arguments(p)
    p.set_defaults(func=_cmd_run)

    p = sub.add_parser("report", help="thesis ch. 6-7 validation and step convergence: results/REPORT.md")
    p.add_argument("--out", default=str(RESULTS), help="results folder (default: results/)")
    p.add_argument("--duration", type=float, default=5.0, help="simulated seconds per case (default 5)")
    p.add_argument(
        "--quick", action="store_true", help="coarser sweep and fewer steps in the convergence study"
    )
    p.set_defaults(func=_cmd_report)

    p = sub.add_parser("check", help="check an FMU (e.g. an OEM's) against the interface contract")
    p.add_argument("fmu", help="path of the .fmu")
    p.add_argument("--role", required=True, choices=["tire", "suspension", "steering"])
    p.set_defaults(func=_cmd_check)

    p = sub.add_parser("env", help="environment a non-Python FMI host needs for these FMUs on this machine")
    p.set_defaults(func=_cmd_env)

    p = sub.add_parser("bench", help="microseconds per doStep of each FMU at a 1 ms step")
    p.add_argument("--out", default=str(RESULTS), help="results folder (default: results/)")
    p.add_argument("--steps", type=int, default=2000, help="communication steps per measurement")
    p.set_defaults(func=_cmd_bench)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    return int(args.func(args) or 0)


if __name__ == "__main__":
    raise SystemExit(main())
