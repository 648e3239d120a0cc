"""The truck's shaker test on the steering alone, and the column identified on it (eq. 5.6).

App. D (modal testing): the outer tie-rod ball joint, removed from the knuckle, was driven by an
inertial shaker with a sine "for various frequencies in the neighbourhood of the resonance zone";
eq. 5.6 fits the frequency of the largest steering-wheel response against the tie-rod force
amplitude TRF, f_n = 21.286 exp(-0.0281 TRF) Hz over 5-30 lbf (Fig. 5.4).

Here a steering FMU (ours or any that honours the contract; native or pythonfmu) is driven the
same way through FMPy: ``F_rack = A sin(2 pi f t)``, held over each communication step at its
mean over the step, from rest; the steering-wheel angle's half peak-to-peak over whole periods
after a settling time is the response, and the peak frequency is found on a 1 Hz grid refined to
0.2 Hz with a parabola through the three highest points. :func:`identify` fits column parameters
(by default the sticking stiffness ``Kmesh2`` and break-away torque ``fsc`` of the stick-slip
column) so that these peaks follow eq. 5.6: least squares on ln(f_model / f_eq5.6), in the
logarithms of the unknowns.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..defaults import lbf

#: Fig. 5.4's tie-rod force amplitudes [lbf]: eq. 5.6's fitted range in 5 lbf steps.
SHAKER_FORCES_LBF = (5.0, 10.0, 15.0, 20.0, 25.0, 30.0)
#: Eq. 5.6 (Fig. 5.4, the truck's shaker tests): f_n = 21.286 exp(-0.0281 TRF) Hz, TRF in lbf.
EQ56_ZERO_FORCE_HZ = 21.286
EQ56_SOFTENING_PER_LBF = 0.0281
#: The search grid: a coarse 1 Hz grid over the column's range, then +-1 Hz around its peak in 0.2 Hz.
COARSE_HZ = tuple(float(f) for f in np.arange(4.0, 26.0, 1.0))
FINE_SPAN_HZ, FINE_STEP_HZ = 1.0, 0.2
SETTLE_S, PERIODS, STEP_S = 1.0, 6, 1e-3


def eq56_hz(force_lbf: float) -> float:
    """The truck's steering-wheel resonance for a tie-rod force amplitude (eq. 5.6) [Hz]."""
    return EQ56_ZERO_FORCE_HZ * math.exp(-EQ56_SOFTENING_PER_LBF * force_lbf)


@dataclass(frozen=True)
class ShakerPoint:
    force_lbf: float
    eq56_hz: float
    model_hz: float  # the peak of the steering-wheel angle response
    sw_acc_deg_s2: float  # first-order steering-wheel acceleration amplitude at the peak
    at_grid_edge: bool  # the peak lies on the search grid's edge: a bound, not a resonance


@dataclass(frozen=True)
class ShakerCurve:
    parameters: dict[str, float]
    points: tuple[ShakerPoint, ...]

    @property
    def rms_ln(self) -> float:
        """RMS of ln(model / eq. 5.6) over the forces."""
        return math.sqrt(sum(math.log(p.model_hz / p.eq56_hz) ** 2 for p in self.points) / len(self.points))


class SteeringRig:
    """One instance of a steering FMU, reset and driven by a sine for each response."""

    def __init__(self, fmu: Path | str) -> None:
        from fmpy import extract, read_model_description
        from fmpy.fmi2 import FMU2Slave

        self.description = read_model_description(str(fmu))
        self.variables = {v.name: v for v in self.description.modelVariables}
        self.instance = FMU2Slave(
            guid=self.description.guid,
            unzipDirectory=extract(str(fmu)),
            modelIdentifier=self.description.coSimulation.modelIdentifier,
            instanceName="shaker",
        )
        self.instance.instantiate()

    def _reference(self, name: str) -> int:
        if name not in self.variables:
            raise KeyError(f"the steering FMU has no variable '{name}'")
        return self.variables[name].valueReference

    def _set_parameters(self, parameters: Mapping[str, float | int | bool]) -> None:
        by_type: dict[str, tuple[list[int], list]] = {
            "Real": ([], []),
            "Integer": ([], []),
            "Boolean": ([], []),
        }
        for name, value in parameters.items():
            kind = self.variables[name].type if name in self.variables else None
            if kind not in by_type:
                raise KeyError(f"the steering FMU has no Real, Integer or Boolean parameter '{name}'")
            refs, values = by_type[kind]
            refs.append(self._reference(name))
            values.append({"Real": float, "Integer": int, "Boolean": bool}[kind](value))
        f = self.instance
        for kind, setter in (("Real", f.setReal), ("Integer", f.setInteger), ("Boolean", f.setBoolean)):
            if by_type[kind][0]:
                setter(*by_type[kind])

    def response(
        self, parameters: Mapping[str, float | int | bool], amplitude_n: float, frequency_hz: float
    ) -> tuple[float, float]:
        """Half peak-to-peak steering-wheel angle [rad] and acceleration [rad/s2] in steady state."""
        f = self.instance
        f.reset()
        f.setupExperiment(startTime=0.0)
        f.enterInitializationMode()
        self._set_parameters(parameters)
        force = [self._reference("F_rack")]
        f.setReal(force, [0.0])
        f.exitInitializationMode()
        omega, h = 2.0 * math.pi * frequency_hz, STEP_S
        n_settle, n_measure = round(SETTLE_S / h), round(PERIODS / frequency_hz / h)
        outputs = [self._reference("sw_angle"), self._reference("sw_acc")]
        recorded = np.empty((n_measure, 2))
        t = 0.0
        for i in range(n_settle + n_measure):
            # the sine's mean over the step: what an FMI 2.0 CS input held over it carries
            f.setReal(force, [amplitude_n * (math.cos(omega * t) - math.cos(omega * (t + h))) / (omega * h)])
            f.doStep(t, h)
            t += h
            if i >= n_settle:
                recorded[i - n_settle] = f.getReal(outputs)
        half_range = 0.5 * (recorded.max(axis=0) - recorded.min(axis=0))
        return float(half_range[0]), float(half_range[1])


_RIG: SteeringRig | None = None


def _start_rig(fmu: str) -> None:
    global _RIG
    _RIG = SteeringRig(fmu)


def _response(task: tuple[dict, float, float]) -> tuple[float, float]:
    assert _RIG is not None, "the worker's rig is started by its initializer"
    return _RIG.response(*task)


@dataclass
class Shaker:
    """The shaker test of one steering FMU, its responses computed on ``workers`` processes."""

    fmu: Path
    workers: int = 2
    _pool: ProcessPoolExecutor | None = field(default=None, init=False, repr=False)

    def __enter__(self) -> Shaker:
        self._pool = ProcessPoolExecutor(
            max(1, self.workers), initializer=_start_rig, initargs=(str(self.fmu),)
        )
        return self

    def __exit__(self, *exc: object) -> None:
        if self._pool is not None:
            self._pool.shutdown(cancel_futures=True)
            self._pool = None

    def responses(
        self, parameters: Mapping[str, float | int | bool], drives: Sequence[tuple[float, float]]
    ) -> list[tuple[float, float]]:
        """Steering-wheel angle [rad] and acceleration [rad/s2] amplitudes for each (force amplitude
        [N], frequency [Hz]) of ``drives``."""
        if self._pool is None:
            raise RuntimeError("use the Shaker in a with block")
        return list(self._pool.map(_response, [(dict(parameters), float(a), float(f)) for a, f in drives]))

    def _peak(self, parameters: dict, force_lbf: float, grid: Sequence[float]) -> tuple[float, float, bool]:
        responses = self.responses(parameters, [(force_lbf * lbf, f) for f in grid])
        angles = np.array([r[0] for r in responses])
        i = int(np.argmax(angles))
        edge = i in (0, len(grid) - 1)
        peak = float(grid[i])
        if not edge:  # the vertex of the parabola through the three highest points
            y0, y1, y2 = angles[i - 1 : i + 2]
            curvature = y0 - 2.0 * y1 + y2
            if curvature < 0.0:
                peak += 0.5 * (y0 - y2) / curvature * (grid[i + 1] - grid[i])
        return float(peak), math.degrees(responses[i][1]), edge

    def curve(
        self, parameters: Mapping[str, float | int | bool], forces_lbf: Sequence[float] = SHAKER_FORCES_LBF
    ) -> ShakerCurve:
        """The steering-wheel resonance at each tie-rod force amplitude, beside eq. 5.6."""
        values = dict(parameters)
        points = []
        for force in forces_lbf:
            coarse, _, _ = self._peak(values, force, COARSE_HZ)
            fine = np.arange(coarse - FINE_SPAN_HZ, coarse + FINE_SPAN_HZ + 1e-9, FINE_STEP_HZ)
            peak, acc, edge = self._peak(values, force, fine)
            points.append(
                ShakerPoint(force, eq56_hz(force), peak, acc, edge or coarse in (COARSE_HZ[0], COARSE_HZ[-1]))
            )
        return ShakerCurve(values, tuple(points))


@dataclass(frozen=True)
class IdentifiedColumn:
    values: dict[str, float]  # the identified parameters
    curve: ShakerCurve  # the shaker test with them
    evaluations: int


def identify(
    shaker: Shaker,
    parameters: Mapping[str, float | int | bool],
    start: Mapping[str, float],
    bounds: Mapping[str, tuple[float, float]],
    tolerance: float = 1e-3,
    max_evaluations: int = 30,
) -> IdentifiedColumn:
    """Column parameters (the keys of ``start``) that make the shaker test follow eq. 5.6.

    ``parameters`` are the steering's other values (the assist among them); the unknowns are
    fitted in their logarithms within ``bounds``, from ``start``.
    """
    from scipy.optimize import least_squares

    names = list(start)
    for name in names:
        low, high = bounds[name]
        if not 0.0 < low <= start[name] <= high:
            raise ValueError(f"{name}: start {start[name]:g} outside its bounds [{low:g}, {high:g}] (> 0)")
    curves: dict[tuple[float, ...], ShakerCurve] = {}

    def values_of(x: np.ndarray) -> dict[str, float]:
        return {n: float(math.exp(v)) for n, v in zip(names, x, strict=True)}

    def residuals(x: np.ndarray) -> np.ndarray:
        key = tuple(float(v) for v in x)
        if key not in curves:
            curves[key] = shaker.curve({**parameters, **values_of(x)})
        return np.array([math.log(p.model_hz / p.eq56_hz) for p in curves[key].points])

    x0 = np.log([start[n] for n in names])
    lower = np.log([bounds[n][0] for n in names])
    upper = np.log([bounds[n][1] for n in names])
    least_squares(
        residuals, x0, bounds=(lower, upper), diff_step=0.05, xtol=tolerance, ftol=tolerance,
        max_nfev=max_evaluations,
    )  # fmt: skip
    # the best curve evaluated (the peak search makes the residuals piecewise smooth, so the
    # optimiser's last point need not be the best one it saw)
    key, curve = min(curves.items(), key=lambda item: item[1].rms_ln)
    return IdentifiedColumn(values_of(np.array(key)), curve, len(curves))
