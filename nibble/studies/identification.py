"""The f150 set's steering and tie rod, identified on the truck's own tests.

Three tests of the truck fix what they measure; none of them is the 28 g road runs' response to
the imbalance, which the integrated corner then predicts with nothing fitted to it:

1. the shaker (App. D, eq. 5.6) fixes the column, ``Kmesh2`` and ``fsc``, for a given assist
   (:func:`nibble.studies.column.identify`);
2. the road (Figs. 7.1 and 7.5) fixes the assist: the steering alone, driven at the wheel order by
   the tie-rod force measured in the 28 g runs, must give the steering-wheel acceleration measured
   with it. The unknown is the on-centre boost ratio ``N`` (``B = N Ktbar / r_p``); the lag ``tau``
   is held at an assumed value (the data cannot tell it from ``N``: a longer lag and a larger ratio
   give the same response; :func:`lag_sensitivity` shows by how much). The column is identified
   again on the shaker at every trial ratio of a scan; the fit interpolates ln(SW) in ``N`` between
   the scanned ratios and is checked by a run at the fitted ratio. One unknown on four speeds, so
   the fit can fail, and :func:`leave_one_speed_out` predicts each speed from the other three;
3. the K&C rig (Fig. 5.10) fixes the tie rod, ``Ktr``, from the aligning-moment compliance with the
   assist on (:mod:`nibble.studies.kc`).

Figs. 7.1 and 7.5 are read the same way, as the level the traces reach (their axis ticks), so the
tie-rod force and the SW acceleration of one speed stay one consistent pair.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from .. import parameter_sets
from ..defaults import lbf, mph
from . import cases
from .column import IdentifiedColumn, Shaker, identify


@dataclass(frozen=True)
class Bound:
    """An unknown of the road fit: its physical bounds and where they come from."""

    name: str
    lower: float
    upper: float
    source: str

    def on_bound(self, value: float) -> bool:
        return min(value - self.lower, self.upper - value) <= 1e-3 * (self.upper - self.lower)


BOOST_RATIO = Bound(
    "boost ratio", 0.5, 4.0,
    "a center-open rotary valve assists at slight inputs (SAE 960929), far below its parking boost"
    " (Fig. 5.7: a secant ratio of ~13 at 4 deg on an 804 mm2 piston)",
)  # fmt: skip
#: The scan of the road fit: boost ratios across BOOST_RATIO's bounds.
SCAN_RATIOS = (0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 4.0)
#: The coarser scan of the lag sensitivity.
SENSITIVITY_RATIOS = (1.0, 2.0, 3.0)
#: The lag held in the fit [s]: the middle (on a log scale) of the steering unit's declared 1-20 ms.
LAG_S = 0.005
#: The column's search bounds on the shaker (wide: the eq. 5.6 fit decides).
COLUMN_BOUNDS = {"Kmesh2": (100.0, 5000.0), "fsc": (0.05, 5.0)}
COLUMN_START_KMESH2 = 700.0  # N.m/rad, near every identification seen (650-850)
COLUMN_START_PINION_TORQUE = 0.96  # N.m: fsc (1 + N) came out at 0.95-0.97 for N = 0.5-3


@dataclass(frozen=True)
class Assist:
    boost_ratio: float
    lag_s: float = LAG_S

    def parameters(self, steering: Mapping[str, float]) -> dict[str, float]:
        """The steering's assist parameters: ``B = N Ktbar / r_p`` and the lag."""
        return {
            "B": self.boost_ratio * float(steering["Ktbar"]) / float(steering["r_p"]),
            "assist_time_constant": self.lag_s,
        }


@dataclass(frozen=True)
class RoadFit:
    assist: Assist
    column: dict[str, float]
    eq56_rms_ln: float
    speeds_mph: tuple[float, ...]
    sw_model: tuple[float, ...]  # at the fitted ratio, computed (not interpolated)
    sw_measured: tuple[float, ...]
    on_bound: bool  # the ratio ended on a bound

    @property
    def rms_ln(self) -> float:
        ratios = [math.log(m / d) for m, d in zip(self.sw_model, self.sw_measured, strict=True)]
        return math.sqrt(float(np.mean(np.square(ratios))))


def wheel_order_hz(speed_mph: float, wheel_radius: float) -> float:
    return speed_mph * mph / (2.0 * math.pi * wheel_radius)


def measured_sw(speeds_mph: Sequence[float]) -> list[float]:
    return [cases.MEASURED_SW_ACC[cases.THESIS_SPEEDS_MPH.index(v)] for v in speeds_mph]


def f150_steering(declared: Mapping[str, float]) -> dict[str, float]:
    """The f150 set's steering values: the declared defaults with the set's own on top."""
    own = {k.split(".", 1)[1]: s.value for k, s in parameter_sets.F150.items() if k.startswith("steering.")}
    return {**declared, **own}


class SteeringIdentification:
    """The shaker and road tests of one steering FMU, with the column identified per trial assist."""

    def __init__(self, shaker: Shaker, steering: Mapping[str, float], wheel_radius: float) -> None:
        self.shaker = shaker
        self.steering = dict(steering)
        self.wheel_radius = wheel_radius
        self.columns: dict[Assist, IdentifiedColumn] = {}
        self.road: dict[Assist, list[float]] = {}  # SW at every speed of Figs. 7.1/7.5

    def column(self, assist: Assist) -> IdentifiedColumn:
        if assist not in self.columns:
            start = {
                "Kmesh2": COLUMN_START_KMESH2,
                "fsc": COLUMN_START_PINION_TORQUE / (1.0 + assist.boost_ratio),
            }
            base = {**self.steering, **assist.parameters(self.steering)}
            self.columns[assist] = identify(self.shaker, base, start, COLUMN_BOUNDS)
        return self.columns[assist]

    def road_sw(self, assist: Assist) -> list[float]:
        """SW acceleration [deg/s2] of the steering alone under the measured tie-rod force, at each of
        the measured speeds, with the column identified for the assist."""
        if assist not in self.road:
            column = self.column(assist)
            parameters = {**self.steering, **assist.parameters(self.steering), **column.values}
            drives = [
                (tie_rod * lbf, wheel_order_hz(v, self.wheel_radius))
                for v, tie_rod in zip(cases.THESIS_SPEEDS_MPH, cases.MEASURED_TIE_ROD_LBF, strict=True)
            ]
            self.road[assist] = [math.degrees(acc) for _, acc in self.shaker.responses(parameters, drives)]
        return self.road[assist]

    def scan(self, ratios: Sequence[float] = SCAN_RATIOS, lag_s: float = LAG_S) -> dict[float, list[float]]:
        return {n: self.road_sw(Assist(n, lag_s)) for n in ratios}

    def fit(
        self,
        speeds_mph: Sequence[float] = cases.THESIS_SPEEDS_MPH,
        lag_s: float = LAG_S,
        ratios: Sequence[float] = SCAN_RATIOS,
    ) -> float:
        """The boost ratio whose steering gives the measured SW at ``speeds_mph`` (least squares on
        ln(model / measured), ln SW interpolated in the ratio between the scanned ratios)."""
        from scipy.interpolate import CubicSpline
        from scipy.optimize import minimize_scalar

        scanned = self.scan(ratios, lag_s)
        ratios = np.array(sorted(scanned))
        index = [cases.THESIS_SPEEDS_MPH.index(v) for v in speeds_mph]
        splines = [CubicSpline(ratios, [math.log(scanned[n][i]) for n in ratios]) for i in index]
        target = np.log(measured_sw(speeds_mph))

        def cost(n: float) -> float:
            return float(sum((float(s(n)) - t) ** 2 for s, t in zip(splines, target, strict=True)))

        return float(minimize_scalar(cost, bounds=(BOOST_RATIO.lower, BOOST_RATIO.upper), method="bounded").x)

    def result(self, ratio: float, speeds_mph: Sequence[float] = cases.THESIS_SPEEDS_MPH) -> RoadFit:
        """The fit at ``ratio``, computed (column identified, road run)."""
        assist = Assist(round(ratio, 3), LAG_S)
        column = self.column(assist)
        sw = self.road_sw(assist)
        chosen = [sw[cases.THESIS_SPEEDS_MPH.index(v)] for v in speeds_mph]
        return RoadFit(
            assist, column.values, column.curve.rms_ln, tuple(speeds_mph), tuple(chosen),
            tuple(measured_sw(speeds_mph)), BOOST_RATIO.on_bound(assist.boost_ratio),
        )  # fmt: skip


def leave_one_speed_out(identification: SteeringIdentification) -> list[dict[str, float]]:
    """Fit on three speeds, predict the fourth (computed at the three-speed ratio)."""
    rows = []
    for v in cases.THESIS_SPEEDS_MPH:
        ratio = identification.fit([s for s in cases.THESIS_SPEEDS_MPH if s != v])
        predicted = identification.result(ratio, [v]).sw_model[0]
        (measured,) = measured_sw([v])
        rows.append(
            {
                "left_out_mph": v,
                "boost_ratio": round(ratio, 3),
                "predicted_deg_s2": predicted,
                "measured_deg_s2": measured,
                "ln_error": math.log(predicted / measured),
            }
        )
    return rows


def lag_sensitivity(
    identification: SteeringIdentification, lags_s: Sequence[float]
) -> list[dict[str, float]]:
    """The fitted ratio and its fit for other lags: how much the held lag matters."""
    rows = []
    for lag in lags_s:
        ratio = identification.fit(lag_s=lag, ratios=SENSITIVITY_RATIOS)
        assist = Assist(round(ratio, 3), lag)
        sw = identification.road_sw(assist)
        rms = math.sqrt(
            float(np.mean(np.square(np.log(np.array(sw) / measured_sw(cases.THESIS_SPEEDS_MPH)))))
        )
        rows.append({"lag_s": lag, "boost_ratio": assist.boost_ratio, "rms_ln": rms})
    return rows


def write_json(path: Path, record: Mapping[str, object]) -> None:
    from ..results_io import write_text_atomic

    write_text_atomic(path, json.dumps(record, indent=2, default=_plain) + "\n")


def _plain(value: object) -> object:
    if isinstance(value, Assist | RoadFit | Bound):
        return asdict(value)
    return float(value)  # numpy scalars
