"""Defaults of the product, in one place: the default nibble case, paths, and the CLI's choices.

The default case is the thesis's Ch. 7 one, 28 g of imbalance at 75 mph; the communication step
is the convergence study's choice (results/REPORT.md); paths are relative to the checkout.
"""

from __future__ import annotations

from pathlib import Path

from fmus.common.tables import lbf, mph

__all__ = ["lbf", "mph"]

REPO = Path(__file__).resolve().parent.parent
DIST = REPO / "dist"
RESULTS = REPO / "results"
SSP_DIR = REPO / "ssp"
#: The front corner on the pythonfmu FMUs, the reference build (``--build pythonfmu``; what the
#: commands run when the native build is missing; built by ``nibble build``).
DEFAULT_SYSTEM = DIST / "FrontCorner.ssp"
#: The same SSD and parameter sets with the native C FMUs, what the commands run by default
#: (``nibble.arguments.selected_system``; built by ``nibble build`` when a C compiler is there).
NATIVE_SYSTEM = DIST / "FrontCorner-native.ssp"
#: Fig. 7.1 of the thesis: measured first-order SW acceleration of the truck at 28 g.
MEASURED_28G = SSP_DIR / "measured_28g_fig7_1.csv"

#: The default nibble case (thesis Ch. 7).
SPEED_MPH = 75.0
IMBALANCE_G = 28.0
DURATION_S = 5.0
#: Chosen from the convergence study in results/REPORT.md: the first-order SW acceleration of
#: Gauss-Seidel is within 1 % of the monolithic reference at 0.5 ms (1.5 % at 1 ms).
STEP_S = 5e-4

#: Choices offered on the command line.
ALGORITHMS = ("gauss-seidel", "jacobi", "iterative")
EXTRAPOLATIONS = ("constant", "linear", "quadratic")
