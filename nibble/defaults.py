"""Defaults of the product, in one place, each with its reason: the default nibble case, the
coupling, the communication steps and durations of runs and studies, paths, the CLI's choices.

The default case is the thesis's Ch. 7 one, 28 g of imbalance at 75 mph; the communication steps
come from the convergence study (results/REPORT.md section 7); paths are relative to the checkout.
"""

from __future__ import annotations

from pathlib import Path

from fmus.common.tables import lbf, mph
from master.algorithms import ALGORITHMS, DEFAULT_ALGORITHM
from master.extrapolation import EXTRAPOLATIONS as _EXTRAPOLATIONS

__all__ = ["ALGORITHMS", "lbf", "mph"]

REPO = Path(__file__).resolve().parent.parent
DIST = REPO / "dist"
#: The native C FMUs (``nibble build`` with a C compiler).
NATIVE_DIST = DIST / "native"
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

#: The default nibble case (thesis Ch. 7): the 28 g imbalance of the measurements (Fig. 7.1) at
#: 75 mph, where the thesis's model peaks (Fig. 7.2), for 5 s of simulated time (the summary reads
#: the second half: 2.5 s, 35 wheel revolutions at 75 mph).
SPEED_MPH = 75.0
IMBALANCE_G = 28.0
DURATION_S = 5.0

#: The coupling scheme and input extrapolation of every run unless told otherwise: the master's
#: default scheme (Gauss-Seidel in SSD order) with constant hold, whose step convergence
#: results/REPORT.md section 7 measures and `STEP_S` rests on.
ALGORITHM = DEFAULT_ALGORITHM
EXTRAPOLATION = "constant"

#: The communication step of a single run (``nibble run``, the SSD's DefaultExperiment, ``make
#: demo``). From the step-convergence study (results/REPORT.md section 7: the F150 set, 28 g at
#: 75 mph, Gauss-Seidel, constant hold, against the monolithic reference): 0.5 ms is the largest
#: step whose first-order SW acceleration is within 1 % (0.93 %; tie rod 1.50 %).
STEP_S = 5e-4
#: Studies of many runs take coarser steps: a run's time is in proportion to its steps, and the
#: same table gives the accuracy given up. The sweep (144 runs by default) and the sensitivity
#: study at 1 ms: half the steps of `STEP_S`, SW acceleration 1.85 % and tie rod 3.03 % from the
#: reference (twice the error at 0.5 ms); the sensitivity study compares variants at one step, so
#: the common coupling error largely cancels in its effects.
SWEEP_STEP_S = 1e-3
SENSITIVITY_STEP_S = 1e-3
#: The calibration, which evaluates its residual (the 4 measured speeds) up to 20 times by
#: default, at 2 ms: a quarter of the steps of `STEP_S`, SW acceleration 2.98 % and tie rod 5.51 %
#: from the reference.
CALIBRATION_STEP_S = 2e-3
#: The monolithic reference's output step unless told otherwise (``nibble run --monolithic`` when
#: neither --step nor the SSD gives one): 1 kHz, 72 samples per wheel revolution at 75 mph (its
#: integrator, Radau, chooses its own steps).
MONOLITHIC_OUTPUT_STEP_S = 1e-3
#: Simulated seconds per run of each study; the summary reads the second half, which holds at the
#: study's lowest speed (wheel order 13.97 Hz at 75 mph, in proportion to speed) 15 wheel
#: revolutions for the sweep (3 s from 55 mph), 24 for the sensitivity study (4 s from 65 mph) and
#: 15 for the calibration (2.5 s from 65 mph).
SWEEP_DURATION_S = 3.0
SENSITIVITY_DURATION_S = 4.0
CALIBRATION_DURATION_S = 2.5

#: The choices the command line offers come from the master: the coupling schemes are
#: ``ALGORITHMS`` (name -> class, each with its one-line ``description``), the extrapolations these.
EXTRAPOLATIONS = tuple(_EXTRAPOLATIONS)
