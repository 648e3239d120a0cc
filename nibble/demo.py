"""The default case of ``make demo``: the F-150 front corner, 28 g at 75 mph.

Runs the native build, ``dist/FrontCorner-native.ssp`` (the pythonfmu build when the native one
is not built: it says so), through the master (Gauss-Seidel at the SSD's default step) and
writes ``results/run.csv`` (time series), ``results/run.png`` (time histories and the
SW-acceleration PSD) and ``results/run.summary.json`` with the first-order amplitudes and the
verdict against the 400 deg/s2 nibble threshold.
"""

from __future__ import annotations

from pathlib import Path

from . import defaults
from .run import RunRequest, run_command


def default_case_request(out_dir: Path) -> RunRequest:
    """The run ``make demo`` makes, its files in ``out_dir``."""
    return RunRequest(
        speed_mph=defaults.SPEED_MPH,
        imbalance_g=defaults.IMBALANCE_G,
        duration=defaults.DURATION_S,
        plot=True,
        out=Path(out_dir) / "run.csv",
        command_line="nibble demo",
    )


def run_default_case(out_dir: Path, supervise: bool = False) -> int:
    if not defaults.DEFAULT_SYSTEM.exists():
        print(f"{defaults.DEFAULT_SYSTEM} is missing: run `nibble build` first")
        return 2
    return run_command(default_case_request(out_dir), supervise=supervise)
