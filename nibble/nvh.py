"""Nibble metrics of a run: wheel order, first-order amplitudes, the 400 deg/s2 verdict, and a
check that the run settled.

A forced nibble settles to a periodic response at the wheel order (plus the harmonics of the
stick-slip friction); a self-excited, shimmy-like oscillation of the toe mode grows at its own
frequency. The check removes the wheel-order harmonic and the mean from the SW acceleration over
each half of the steady-state window and compares what is left: when it grows by more than
``GROWTH_LIMIT`` from the first half to the second and is not negligible, the run is *unstable*
and its first-order amplitude is not a nibble amplitude (the verdict and the tables say so).

Columns are addressed by the SSD component names of the contract roles (``tire``,
``suspension``, ``steering``) and the contract's variable names, so the metrics work for any
unit that honours the contract. The wheel order is tracked from the tire's ``wheel_angle``,
not from a radius the metrics would have to know.
"""

from __future__ import annotations

import csv
import itertools
import math
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from .defaults import lbf
from .signals import harmonic_amplitude

#: What :func:`nibble_summary` reads; record these in every run that is summarised.
SUMMARY_VARIABLES = (
    "tire.wheel_angle",
    "tire.Fx_hub",
    "tire.Fz_hub",
    "suspension.F_tierod",
    "steering.y_rack",
    "steering.sw_angle",
    "steering.sw_rate",
    "steering.sw_acc",
)

#: SAE nibble rating 6 ("barely acceptable") in SW angular acceleration [deg/s2] (thesis Ch. 7).
NIBBLE_THRESHOLD_DEG_S2 = 400.0
#: Growth of the non-wheel-order SW acceleration (RMS, second half of the window over the first)
#: above which a run is unstable: an exponential growth of 20 % over half of the window (over
#: 1.25 s of a 5 s run: a negative damping ratio of ~0.2 % at 14 Hz).
GROWTH_LIMIT = 1.2
#: ... provided that what grows is not negligible: this fraction of the first-order amplitude, and
#: at least RESIDUAL_FLOOR_DEG_S2 (the 0 g cases, where only rounding is left).
RESIDUAL_FRACTION = 0.05
RESIDUAL_FLOOR_DEG_S2 = 1.0


@dataclass(frozen=True)
class NibbleSummary:
    wheel_order_hz: float
    sw_acc_deg_s2: float
    sw_angle_deg: float
    tie_rod_force_lbf: float
    rack_m: float
    fx_hub_n: float
    fz_hub_n: float
    window_s: tuple[float, float]
    growth: float = 1.0  # non-wheel-order SW acceleration RMS, second half of the window / first
    residual_deg_s2: float = 0.0  # that RMS over the second half

    @property
    def stable(self) -> bool:
        """False for a shimmy-like growth (module docstring): no nibble amplitude to report."""
        floor = max(RESIDUAL_FLOOR_DEG_S2, RESIDUAL_FRACTION * self.sw_acc_deg_s2)
        return not (self.growth > GROWTH_LIMIT and self.residual_deg_s2 > floor)

    @property
    def exceeds_threshold(self) -> bool | None:
        """Above 400 deg/s2; None when the run is unstable (no nibble amplitude)."""
        return self.sw_acc_deg_s2 > NIBBLE_THRESHOLD_DEG_S2 if self.stable else None

    @classmethod
    def from_dict(cls, d: Mapping[str, object]) -> NibbleSummary:
        """The summary of :meth:`as_dict` (e.g. from a sweep's cache record)."""
        names = {f for f in cls.__dataclass_fields__ if f != "window_s"}
        values = {k: float(d[k]) for k in names if k in d}  # type: ignore[arg-type]
        return cls(**values, window_s=(float(d["window_start_s"]), float(d["window_end_s"])))  # type: ignore[arg-type]

    def as_dict(self) -> dict[str, float | bool | None]:
        d = asdict(self)
        d["window_start_s"], d["window_end_s"] = d.pop("window_s")
        d["exceeds_400_deg_s2"] = self.exceeds_threshold
        d["stable"] = self.stable
        return d

    def instability(self) -> str:
        return (
            f"UNSTABLE: the non-wheel-order SW acceleration grows x{self.growth:.2f} over half of the"
            f" steady-state window (to {self.residual_deg_s2:.0f} deg/s2 RMS): a self-excited"
            " (shimmy-like) oscillation, not a nibble amplitude"
        )

    def text(self) -> str:
        if self.stable:
            verdict = "ABOVE" if self.exceeds_threshold else "below"
            acc = (
                f"SW acceleration (1st)   {self.sw_acc_deg_s2:8.0f} deg/s2  ({verdict} the"
                f" {NIBBLE_THRESHOLD_DEG_S2:.0f} deg/s2 nibble threshold)"
            )
        else:
            acc = f"SW acceleration (1st)   {self.instability()}"
        return "\n".join(
            [
                f"wheel-order frequency   {self.wheel_order_hz:8.2f} Hz",
                acc,
                f"SW angle (1st)          {self.sw_angle_deg:8.4f} deg",
                f"tie-rod force (1st)     {self.tie_rod_force_lbf:8.2f} lbf",
                f"rack displacement (1st) {self.rack_m:8.2e} m",
                f"hub force Fx (1st)      {self.fx_hub_n:8.1f} N",
                f"hub force Fz (1st)      {self.fz_hub_n:8.1f} N",
                f"steady-state window     {self.window_s[0]:.2f}-{self.window_s[1]:.2f} s",
            ]
        )


def wheel_order_frequency(time: np.ndarray, wheel_angle: np.ndarray) -> float:
    """Mean spin frequency [Hz] from the wheel angle (least-squares slope)."""
    slope = np.polyfit(time, wheel_angle, 1)[0]
    return abs(slope) / (2.0 * math.pi)


def steady_state_window(time: np.ndarray, frequency: float, fraction: float = 0.5) -> np.ndarray:
    """The last ``fraction`` of the run, trimmed to whole periods of ``frequency``."""
    span = (time[-1] - time[0]) * fraction
    periods = max(1, math.floor(span * frequency))
    return time >= time[-1] - periods / frequency - 1e-12


def nibble_summary(
    time: np.ndarray, columns: Mapping[str, np.ndarray], fraction: float = 0.5
) -> NibbleSummary:
    """First-order amplitudes over the steady-state part of a run."""
    f = wheel_order_frequency(time, columns["tire.wheel_angle"])
    window = steady_state_window(time, f, fraction)
    t = time[window]

    def first_order(key: str) -> float:
        return harmonic_amplitude(t, np.asarray(columns[key])[window], f)

    acc = np.degrees(np.asarray(columns["steering.sw_acc"])[window])
    halves = t < 0.5 * (t[0] + t[-1])
    first, second = (_residual_rms(t[h], acc[h], f) for h in (halves, ~halves))
    return NibbleSummary(
        wheel_order_hz=f,
        sw_acc_deg_s2=math.degrees(first_order("steering.sw_acc")),
        sw_angle_deg=math.degrees(first_order("steering.sw_angle")),
        tie_rod_force_lbf=first_order("suspension.F_tierod") / lbf,
        rack_m=first_order("steering.y_rack"),
        fx_hub_n=first_order("tire.Fx_hub"),
        fz_hub_n=first_order("tire.Fz_hub"),
        window_s=(float(t[0]), float(t[-1])),
        growth=_growth(first, second),
        residual_deg_s2=second,
    )


def _residual_rms(time: np.ndarray, signal: np.ndarray, frequency: float) -> float:
    """RMS of ``signal`` with its mean and its ``frequency`` harmonic removed (least squares)."""
    w = 2.0 * np.pi * frequency * time
    basis = np.column_stack([np.cos(w), np.sin(w), np.ones_like(time)])
    coefficients, *_ = np.linalg.lstsq(basis, signal, rcond=None)
    return float(np.sqrt(np.mean((signal - basis @ coefficients) ** 2)))


def _growth(first: float, second: float) -> float:
    return second / first if first > 0.0 else (1.0 if second == 0.0 else math.inf)


#: A chunk of rows: the times and a table of the summary variables (columns in SUMMARY_VARIABLES order).
Chunk = tuple[np.ndarray, np.ndarray]


def _csv_chunks(path: Path, names: Sequence[str], size: int = 4096) -> Iterator[Chunk]:
    """The rows of a CSV written by the master, ``size`` at a time: (times, values of ``names``)."""
    with open(path, newline="") as f:
        reader = csv.reader(line for line in f if not line.startswith("#"))
        header = next(reader)
        try:
            index = [header.index("time"), *(header.index(n) for n in names)]
        except ValueError as error:
            raise KeyError(f"{path} has no column {error}") from None
        while rows := [[float(fields[i]) for i in index] for fields in itertools.islice(reader, size)]:
            table = np.array(rows)
            yield table[:, 0], table[:, 1:]


def summary_from_csv(path: Path | str, fraction: float = 0.5) -> NibbleSummary:
    """:func:`summary_from_chunks` of a run's CSV, read a chunk at a time."""
    path = Path(path)
    return summary_from_chunks(lambda: _csv_chunks(path, SUMMARY_VARIABLES), fraction, what=str(path))


def summary_from_chunks(
    chunks: Callable[[], Iterable[Chunk]], fraction: float = 0.5, what: str = "the run"
) -> NibbleSummary:
    """:func:`nibble_summary` of a run whose rows come in chunks (``chunks()`` gives them from the
    start, once per pass; memory does not grow with the run's length): the wheel order from the
    wheel angle's least-squares slope, then the first harmonics over the whole periods of the last
    ``fraction``, from normal equations summed chunk by chunk."""
    angle_column = SUMMARY_VARIABLES.index("tire.wheel_angle")
    sums = np.zeros(5)  # regression of the wheel angle on time: n, t, angle, t^2, t * angle
    first_time = last_time = None
    for t, table in chunks():
        if not len(t):
            continue
        first_time = float(t[0]) if first_time is None else first_time
        last_time = float(t[-1])
        angle = table[:, angle_column]
        sums += (len(t), t.sum(), angle.sum(), (t * t).sum(), (t * angle).sum())
    if first_time is None or last_time <= first_time:
        raise ValueError(f"{what}: too few rows for a nibble summary")
    n, st, sa, stt, sta = sums
    frequency = abs((n * sta - st * sa) / (n * stt - st * st)) / (2.0 * math.pi)
    periods = max(1, math.floor((last_time - first_time) * fraction * frequency))
    start = last_time - periods / frequency - 1e-12
    omega = 2.0 * math.pi * frequency
    keys = [k for k in SUMMARY_VARIABLES if k != "tire.wheel_angle"]
    columns = [SUMMARY_VARIABLES.index(k) for k in keys]
    acc = keys.index("steering.sw_acc")
    middle = 0.5 * (start + last_time)
    normal = np.zeros((3, 3))
    right = np.zeros((3, len(keys)))
    halves = [_RunningFit(), _RunningFit()]  # the SW acceleration [deg/s2] per half of the window
    window_start = None
    for t, table in chunks():
        keep = t >= start
        if not keep.any():
            continue
        tw, values = t[keep], table[keep][:, columns]
        window_start = float(tw[0]) if window_start is None else window_start
        basis = np.column_stack([np.cos(omega * tw), np.sin(omega * tw), np.ones_like(tw)])
        normal += basis.T @ basis
        right += basis.T @ values
        second = tw >= middle
        for half, rows in zip(halves, (~second, second), strict=True):
            half.add(basis[rows], np.degrees(values[rows, acc]))
    coefficients = np.linalg.solve(normal, right)
    amplitude = dict(zip(keys, np.hypot(coefficients[0], coefficients[1]), strict=True))
    first, second = (h.residual_rms() for h in halves)
    return NibbleSummary(
        wheel_order_hz=frequency,
        sw_acc_deg_s2=math.degrees(amplitude["steering.sw_acc"]),
        sw_angle_deg=math.degrees(amplitude["steering.sw_angle"]),
        tie_rod_force_lbf=amplitude["suspension.F_tierod"] / lbf,
        rack_m=amplitude["steering.y_rack"],
        fx_hub_n=amplitude["tire.Fx_hub"],
        fz_hub_n=amplitude["tire.Fz_hub"],
        window_s=(float(window_start), float(last_time)),
        growth=_growth(first, second),
        residual_deg_s2=second,
    )


class _RunningFit:
    """Least squares of one signal on (cos, sin, 1) from running sums, and its residual RMS."""

    def __init__(self) -> None:
        self.normal, self.right, self.squares, self.n = np.zeros((3, 3)), np.zeros(3), 0.0, 0

    def add(self, basis: np.ndarray, values: np.ndarray) -> None:
        """Rows of the basis (cos, sin, 1) and the signal's values there."""
        self.normal += basis.T @ basis
        self.right += basis.T @ values
        self.squares += float(values @ values)
        self.n += len(values)

    def residual_rms(self) -> float:
        if self.n < 3:
            return 0.0
        coefficients = np.linalg.lstsq(self.normal, self.right, rcond=None)[0]
        return math.sqrt(max(self.squares - float(self.right @ coefficients), 0.0) / self.n)
