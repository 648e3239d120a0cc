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
from typing import Any

import numpy as np

from .. import parameter_sets
from ..defaults import lbf, mph
from . import cases
from .column import IdentifiedColumn, Shaker, identify
from .kc import MEASURED_DEG_PER_NM, tie_rod_for, toe_compliance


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
    "a centre-open rotary valve gives little boost on centre (Gillespie, Fundamentals of Vehicle Dynamics,"
    " ch. 8), far below its parking boost"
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
#: The K&C fit's search bounds of the tie-rod stiffness [N/m] (wide: the compliance decides).
TIE_ROD_BOUNDS = (3.0e5, 6.0e6)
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


#: The lags of the lag sensitivity [s]: none, and twice the held one.
SENSITIVITY_LAGS_S = (0.0, 0.01)


def identify_f150(steering_fmu: Path, workers: int = 2, wheel_radius: float | None = None) -> dict[str, Any]:
    """The three identifications of the f150 set on ``steering_fmu`` (any steering FMU that honours
    the contract): the road fit with its leave-one-speed-out check and lag sensitivity, the column
    it implies, and the tie rod from the K&C rig. Returns a plain record (see :func:`write_json`)."""
    from fmus.steering.parameters import PARAMETERS as STEERING
    from fmus.tire.parameters import PARAMETERS as TIRE

    steering = f150_steering({p.name: p.default for p in STEERING})
    radius = wheel_radius or next(float(p.default) for p in TIRE if p.name == "R")
    with Shaker(steering_fmu, workers=workers) as shaker:
        steps = SteeringIdentification(shaker, steering, radius)
        scan = steps.scan()
        road = steps.result(steps.fit())
        held_out = leave_one_speed_out(steps)
        lags = lag_sensitivity(steps, SENSITIVITY_LAGS_S)
    identified = {**steering, **road.assist.parameters(steering), **road.column}
    tie_rod = tie_rod_for({}, identified, bounds=TIE_ROD_BOUNDS)
    return {
        "steering_fmu": Path(steering_fmu).name,
        "boost_ratio_bounds": BOOST_RATIO,
        "scan": {f"{n:g}": sw for n, sw in scan.items()},
        "road": road,
        "road_rms_ln": road.rms_ln,
        "leave_one_speed_out": held_out,
        "lag_sensitivity": lags,
        "values": {
            "steering.B": identified["B"],
            "steering.assist_time_constant": road.assist.lag_s,
            "steering.Kmesh2": road.column["Kmesh2"],
            "steering.fsc": road.column["fsc"],
            "suspension.Ktr": tie_rod,
        },
        "kc_deg_per_nm": toe_compliance({"Ktr": tie_rod}, identified).deg_per_nm,
    }


def identification_markdown(record: Mapping[str, Any]) -> str:
    """The identification's record as a report section."""
    road = record["road"]
    ratio = road["assist"]["boost_ratio"]
    rows = zip(road["speeds_mph"], road["sw_measured"], road["sw_model"], strict=True)
    worst = max(abs(r["ln_error"]) for r in record["leave_one_speed_out"])
    values = record["values"]
    return "\n".join(
        [
            "## Identification of the f150 steering and tie rod",
            "",
            "Each test of the truck fixes what it measures; the 28 g road runs' response to the imbalance"
            " is not among them, so the integrated corner predicts it with nothing fitted to it.",
            "",
            f"1. **Road, steering alone** (`{record['steering_fmu']}` driven by Fig. 7.5's tie-rod force at"
            f" the wheel order; Fig. 7.1's SW acceleration as the target): boost ratio N = **{ratio:.2f}**"
            f" ({'ON ITS BOUND' if road['on_bound'] else 'inside its bounds'}), lag held"
            f" at {road['assist']['lag_s'] * 1e3:g} ms. One unknown on four speeds: RMS ln"
            f" {record['road_rms_ln']:.3f}.",
            f"2. **Shaker** (eq. 5.6 over 5-30 lbf) at that assist: `Kmesh2` ="
            f" {values['steering.Kmesh2']:.1f} N.m/rad, `fsc` = {values['steering.fsc']:.4f} N.m,"
            f" RMS ln(f/eq. 5.6) {road['eq56_rms_ln']:.3f}.",
            "3. **K&C rig** (Fig. 5.10, assist on, both wheels): `Ktr` ="
            f" {values['suspension.Ktr'] / 1e6:.3f} MN/m gives {record['kc_deg_per_nm']:.5f} deg/N.m"
            f" (measured {MEASURED_DEG_PER_NM:g}).",
            "",
            "| fitted | value | bounds | source of the bounds | on a bound |",
            "|---|---|---|---|---|",
            *[
                f"| {name} | {value:.4g} | {lo:g}-{hi:g} | {source} | {'**yes**' if on else 'no'} |"
                for name, value, (lo, hi), source, on in _fitted(record)
            ],
            "",
            "| speed [mph] | measured SW [deg/s2] | steering alone [deg/s2] |",
            "|---|---|---|",
            *[f"| {v:g} | {m:.0f} | {s:.0f} |" for v, m, s in rows],
            "",
            "The scan the fit interpolates (steering alone, column identified at each N) [deg/s2]:",
            "",
            "| N | " + " | ".join(f"{v:g} mph" for v in road["speeds_mph"]) + " |",
            "|---|" + "---|" * len(road["speeds_mph"]),
            *[f"| {n} | " + " | ".join(f"{x:.0f}" for x in sw) + " |" for n, sw in record["scan"].items()],
            "",
            "Leave one speed out (fit on three, predict the fourth): "
            + ", ".join(
                f"{r['left_out_mph']:g} mph N {r['boost_ratio']:.2f}, ln error {r['ln_error']:+.3f}"
                for r in record["leave_one_speed_out"]
            )
            + f"; worst |ln| {worst:.3f}.",
            "",
            "The lag cannot be told from the ratio on these data: "
            + ", ".join(
                f"{r['lag_s'] * 1e3:g} ms gives N {r['boost_ratio']:.2f} (RMS ln {r['rms_ln']:.3f})"
                for r in record["lag_sensitivity"]
            )
            + ".",
            "",
        ]
    )


def _fitted(record: Mapping[str, Any]) -> list[tuple[str, float, tuple[float, float], str, bool]]:
    """Each identified value with its bounds, their source and whether it ended on one."""
    values = record["values"]

    def on(value: float, lo: float, hi: float) -> bool:
        return Bound("", lo, hi, "").on_bound(value)

    ratio = record["road"]["assist"]["boost_ratio"]
    rows = [("boost ratio N (road)", ratio, (BOOST_RATIO.lower, BOOST_RATIO.upper), BOOST_RATIO.source)]
    rows += [
        (f"steering.{k} (shaker)", values[f"steering.{k}"], b, "wide: eq. 5.6 decides")
        for k, b in COLUMN_BOUNDS.items()
    ]
    rows.append(
        ("suspension.Ktr (K&C) [N/m]", values["suspension.Ktr"], TIE_ROD_BOUNDS, "wide: Fig. 5.10 decides")
    )
    return [(n, v, b, src, on(v, *b)) for n, v, b, src in rows]


def run_identification(out_dir: Path, ssp: Path, workers: int = 2) -> dict[str, Any]:
    """:func:`identify_f150` on the steering of the system ``ssp`` (its component ``steering``: the
    archive's own FMU, ours or a supplier's), the record (``f150.json``) and the report section
    (``f150.md``) written to ``out_dir``."""
    from master.ssp import open_system

    from ..results_io import write_text_atomic

    with open_system(ssp) as system:
        steering = next((c for c in system.components if c.name == "steering"), None)
        if steering is None:
            raise ValueError(f"{ssp}: no component named 'steering' to identify")
        record = identify_f150(system.root / steering.source, workers)
    record = json.loads(json.dumps(record, default=_plain))
    out_dir.mkdir(parents=True, exist_ok=True)
    write_json(out_dir / "f150.json", record)
    write_text_atomic(out_dir / "f150.md", identification_markdown(record))
    return record
