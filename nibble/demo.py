"""The default case of ``make demo``: the F-150 front corner, 28 g on the tread ring at 75 mph.

Runs ``dist/FrontCorner.ssp`` through the master (Gauss-Seidel at the SSD's default step) and
writes ``results/run.csv`` (time series), ``results/run.png`` (time histories and the
SW-acceleration PSD) and ``results/run.summary.json`` with the first-order amplitudes and the
verdict against the 400 deg/s2 nibble threshold.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from .run import DEFAULT_SYSTEM, add_arguments, run_command


def run_default_case(out_dir: Path) -> int:
    if not DEFAULT_SYSTEM.exists():
        print(f"{DEFAULT_SYSTEM} is missing: run `nibble build` first")
        return 2
    parser = argparse.ArgumentParser()
    add_arguments(parser)
    args = parser.parse_args(
        [
            "--speed-mph",
            "75",
            "--imbalance-g",
            "28",
            "--duration",
            "5",
            "--plot",
            "--out",
            str(out_dir / "run.csv"),
        ]
    )
    return run_command(args)
