"""``nibble calibrate``: fit parameters to measured first-order SW acceleration vs speed.

Each unknown is a bounded quantity mapped onto [0, 1]: either a multiplicative *factor* on a
named property (a :data:`nibble.studies.sensitivity.FACTORS` key such as ``friction_stiffness``,
or any ``component.variable`` of the parameter set), log-scaled between its bounds so a factor of
2 weighs as much as one of 1/2, or a parameter's *value* between physical bounds. The residual of
speed i is ``ln(model_i / measured_i)``, a relative misfit that does not let the loudest speed
dominate. ``scipy.optimize.least_squares`` (trust-region reflective, bounds [0, 1]) drives it with
a forward-difference Jacobian whose perturbed runs are evaluated together, so on a Dask client
they run in parallel (steps inward at an upper bound, as scipy's own ``2-point`` scheme does).

The default runs are cheap (``nibble.defaults.CALIBRATION_DURATION_S`` at
``CALIBRATION_STEP_S``): a calibration of the cheap model, whose factors should be checked with a
full run. All runs go through the run cache of :mod:`nibble.sweep`, so a repeated or resumed fit
costs nothing for the points already evaluated. ``nibble calibrate --parameter-set f150`` without
``--parameters`` is no fit of the road response: it repeats the f150 set's identification on the
truck's tests (:mod:`nibble.studies.identification`).
"""

from __future__ import annotations

import csv
import dataclasses
import json
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from master.errors import SimulationError

from .. import plots
from ..defaults import DEFAULT_SYSTEM, MEASURED_28G, RESULTS
from ..outputs import invalidate
from ..results_io import write_text_atomic
from ..sweep import case_spec, run_specs, ssp_digest
from ..sweep.cache import RESULT_STATUSES
from .cases import Case, check_declared_limits, resolve_for
from .sensitivity import combined_overrides, nominal_parameters

DEFAULT_OUT = RESULTS / "calibration"
DEFAULT_PARAMETERS = ("steering.Cb2", "friction_stiffness")
FD_STEP_LN = 0.05  # forward-difference step of a factor, in ln(factor): 5 % (the runs are deterministic)


def read_measured(path: Path | str) -> tuple[list[float], list[float]]:
    """``speed_mph, sw_acc_deg_s2`` rows of a CSV (``#`` lines are comments)."""
    try:
        with open(path, newline="") as f:
            lines = [line for line in f if line.strip() and not line.lstrip().startswith("#")]
    except (OSError, UnicodeDecodeError) as error:
        reason = error.strerror if isinstance(error, OSError) and error.strerror else str(error)
        raise ValueError(f"the measured table {path} cannot be read: {reason}") from None
    rows = list(csv.DictReader(lines))
    if not rows or not {"speed_mph", "sw_acc_deg_s2"} <= set(rows[0]):
        raise ValueError(f"{path}: needs the columns speed_mph, sw_acc_deg_s2")
    speeds = [float(r["speed_mph"]) for r in rows]
    values = [float(r["sw_acc_deg_s2"]) for r in rows]
    if any(v <= 0 for v in values):
        raise ValueError(f"{path}: measured amplitudes must be positive")
    return speeds, values


@dataclass(frozen=True)
class Unknown:
    """One fitted quantity on x in [0, 1]: a factor (log-scaled) or a value (linear) in its bounds."""

    name: str
    lower: float
    upper: float
    start: float
    kind: str = "factor"  # "factor" on a property, or "value" of a parameter

    def __post_init__(self) -> None:
        if self.kind not in ("factor", "value"):
            raise ValueError(f"{self.name}: kind must be 'factor' or 'value', got {self.kind!r}")
        if not (self.lower < self.upper) or (self.kind == "factor" and self.lower <= 0):
            raise ValueError(f"{self.name}: bounds must be 0 < lower < upper for a factor, lower < upper")
        if not self.lower <= self.start <= self.upper:
            raise ValueError(f"{self.name}: start {self.start:g} outside [{self.lower:g}, {self.upper:g}]")

    def at(self, x: float) -> float:
        x = min(max(float(x), 0.0), 1.0)
        if self.kind == "value":
            return self.lower + x * (self.upper - self.lower)
        return math.exp(math.log(self.lower) + x * math.log(self.upper / self.lower))

    def scaled(self, quantity: float) -> float:
        if self.kind == "value":
            return (quantity - self.lower) / (self.upper - self.lower)
        return math.log(quantity / self.lower) / math.log(self.upper / self.lower)


def factor_unknowns(names: Sequence[str], bounds: tuple[float, float], start: Sequence[float] | None):
    starts = list(start) if start is not None else [1.0] * len(names)
    return [Unknown(n, bounds[0], bounds[1], float(s)) for n, s in zip(names, starts, strict=True)]


@dataclass
class Calibration:
    parameters: list[str]
    kinds: list[str]
    lower: list[float]
    upper: list[float]
    speeds_mph: list[float]
    measured: list[float]
    before: list[float]  # factors or values
    after: list[float]
    model_before: list[float]
    model_after: list[float]
    residual_rms_before: float  # RMS of ln(model/measured)
    residual_rms_after: float
    overrides_after: dict[str, float]
    evaluations: int  # model evaluations (each = one run per speed; many come from the cache)
    runs_computed: int
    wall_s: float
    status: str
    duration_s: float
    step_s: float
    imbalance_g: float
    parameter_set: str | None = None
    imbalance_parameter: str | None = None
    tie_rod_after_lbf: list[float] = field(default_factory=list)  # held out: not fitted
    history: list[dict[str, Any]] = field(default_factory=list)


class _Model:
    """First-order SW acceleration (and tie-rod force) at the measured speeds vs x in [0, 1]^n."""

    def __init__(self, unknowns, speeds, base: Case, ssp, client, cache_dir, progress, should_stop):
        self.unknowns = list(unknowns)
        self.speeds = list(speeds)
        self.base = base
        self.ssp = ssp
        self.digest = ssp_digest(ssp)
        self.nominal = nominal_parameters(ssp, base.parameter_set)
        self.client, self.cache_dir, self.progress = client, cache_dir, progress
        self.should_stop = should_stop
        self.evaluations = self.computed = 0
        self.history: list[dict[str, Any]] = []

    def overrides(self, x: np.ndarray) -> dict[str, float]:
        factors = {u.name: u.at(xi) for u, xi in zip(self.unknowns, x, strict=True) if u.kind == "factor"}
        values = {u.name: u.at(xi) for u, xi in zip(self.unknowns, x, strict=True) if u.kind == "value"}
        return {**combined_overrides(self.nominal, factors), **values}

    def values(self, points: Sequence[np.ndarray]) -> list[tuple[np.ndarray, np.ndarray]]:
        """(SW acceleration, tie-rod force) at several points at once (one batch of runs)."""
        specs = []
        for x in points:
            extra = tuple(sorted(self.overrides(x).items()))
            for v in self.speeds:
                case = dataclasses.replace(self.base, speed_mph=v, extra=extra)
                specs.append(case_spec(case, self.ssp, self.digest))
        records = run_specs(
            specs, self.cache_dir, self.client, self.progress, "calibration runs", self.should_stop
        )
        self.evaluations += len(points)
        self.computed += sum(not r["cached"] for r in records)
        out = []
        n = len(self.speeds)
        for i, x in enumerate(points):
            chunk = records[i * n : (i + 1) * n]
            failed = [r.get("message", "") for r in chunk if r["status"] not in RESULT_STATUSES]
            if failed:
                raise SimulationError(f"a calibration run failed at {self.overrides(x)}: {failed[0]}")
            sw = np.array([r["summary"]["sw_acc_deg_s2"] for r in chunk])
            tie_rod = np.array([r["summary"]["tie_rod_force_lbf"] for r in chunk])
            quantities = [u.at(xi) for u, xi in zip(self.unknowns, x, strict=True)]
            self.history.append(
                {"x": quantities, "sw_acc_deg_s2": sw.tolist(), "tie_rod_lbf": tie_rod.tolist()}
            )
            out.append((sw, tie_rod))
        return out


def calibrate(
    measured_csv: Path | str = MEASURED_28G,
    parameters: Sequence[str] = DEFAULT_PARAMETERS,
    imbalance_g: float = 28.0,
    duration: float = 2.5,
    step: float = 2e-3,
    bounds: tuple[float, float] = (0.1, 10.0),
    max_nfev: int = 20,
    ssp: Path | str = DEFAULT_SYSTEM,
    client: Any | None = None,
    cache_dir: Path | None = None,
    progress: bool = True,
    start: Sequence[float] | None = None,
    parameter_set: str | None = None,
    unknowns: Sequence[Unknown] | None = None,
    tolerance: float = 1e-3,
    diff_step: float | None = None,
    should_stop: Callable[[], str | None] | None = None,
    on_start: Callable[[], None] | None = None,
) -> Calibration:
    """Fit ``unknowns`` (default: factors on ``parameters`` within ``bounds``) so the model's
    first-order SW acceleration on ``parameter_set`` matches the table; ``diff_step`` is the
    forward-difference step in x (default: 5 % of a factor). ``on_start`` is called once the
    inputs are checked, before the first run."""
    from scipy.optimize import least_squares

    started = time.perf_counter()
    speeds, measured = read_measured(measured_csv)
    target = np.log(np.asarray(measured))
    unknowns = list(unknowns) if unknowns is not None else factor_unknowns(parameters, bounds, start)
    base = resolve_for(
        ssp, Case(imbalance_g=imbalance_g, duration=duration, step=step, parameter_set=parameter_set)
    )
    model = _Model(
        unknowns, speeds, base, ssp, client, cache_dir or DEFAULT_OUT / "cache", progress, should_stop
    )
    x0 = np.array([u.scaled(u.start) for u in unknowns])
    bound = [(f"the calibration bound {u.at(x):g} of {u.name}", np.where(np.arange(len(x0)) == j, x, x0))
             for j, u in enumerate(unknowns) for x in (0.0, 1.0)]  # fmt: skip
    check_declared_limits(ssp, [(what, model.overrides(x)) for what, x in bound])  # the others at start
    if on_start is not None:
        on_start()

    def default_step(u: Unknown) -> float:
        return FD_STEP_LN / math.log(u.upper / u.lower) if u.kind == "factor" else 0.05

    steps = [diff_step if diff_step is not None else default_step(u) for u in unknowns]

    def residuals(x: np.ndarray) -> np.ndarray:
        return np.log(model.values([x])[0][0]) - target

    def jacobian(x: np.ndarray) -> np.ndarray:
        h = [s if x[j] + s <= 1.0 else -s for j, s in enumerate(steps)]  # inward at the upper bound
        points = [x]
        for j, hj in enumerate(h):
            xp = x.copy()
            xp[j] += hj
            points.append(xp)
        base_value, *perturbed = (np.log(sw) for sw, _ in model.values(points))
        return np.column_stack([(p - base_value) / hj for p, hj in zip(perturbed, h, strict=True)])

    r0 = residuals(x0)
    fit = least_squares(
        residuals, x0, jac=jacobian, bounds=(0.0, 1.0), method="trf", max_nfev=max_nfev,
        xtol=tolerance, ftol=tolerance,
    )  # fmt: skip
    r1 = fit.fun
    _, tie_rod = model.values([fit.x])[0]  # from the cache
    return Calibration(
        parameters=[u.name for u in unknowns],
        kinds=[u.kind for u in unknowns],
        lower=[u.lower for u in unknowns],
        upper=[u.upper for u in unknowns],
        speeds_mph=speeds,
        measured=measured,
        before=[u.start for u in unknowns],
        after=[u.at(x) for u, x in zip(unknowns, fit.x, strict=True)],
        model_before=np.exp(r0 + target).tolist(),
        model_after=np.exp(r1 + target).tolist(),
        residual_rms_before=float(np.sqrt(np.mean(r0**2))),
        residual_rms_after=float(np.sqrt(np.mean(r1**2))),
        overrides_after=model.overrides(fit.x),
        evaluations=model.evaluations,
        runs_computed=model.computed,
        wall_s=time.perf_counter() - started,
        status=fit.message,
        duration_s=duration,
        step_s=step,
        imbalance_g=imbalance_g,
        parameter_set=base.parameter_set,
        imbalance_parameter=base.imbalance_parameter,
        tie_rod_after_lbf=tie_rod.tolist(),
        history=model.history,
    )


def _at_bounds(c: Calibration) -> list[str]:
    return [
        p
        for p, a, lo, hi in zip(c.parameters, c.after, c.lower, c.upper, strict=True)
        if a <= lo + 1e-3 * (hi - lo) or a >= hi - 1e-3 * (hi - lo)
    ]


def _quantity(kind: str, value: float) -> str:
    return f"x{value:.3g}" if kind == "factor" else f"{value:.4g}"


def calibration_markdown(c: Calibration, measured_name: str, image_prefix: str = "") -> str:
    at_bounds = _at_bounds(c)
    verdict = (
        f"{', '.join(f'`{p}`' for p in at_bounds)} ended at a bound: within physically tenable values"
        " these parameters cannot bring the model closer to the measured level, so the remaining misfit"
        " comes from elsewhere in the model, not from the parameters fitted here."
        if at_bounds
        else "The measured values are peaks read off time histories; the model values are first-order"
        " amplitudes, so a fit within ~10-20 % is as close as the data allow."
    )
    lines = [
        "## Calibration to measured SW acceleration",
        "",
        f"Target: `{measured_name}` ({c.imbalance_g:g} g as `{c.imbalance_parameter}`), parameter set"
        f" {c.parameter_set}. Fitted: {', '.join(f'`{p}`' for p in c.parameters)} (bounded,"
        " `least_squares` trf); residual ln(model/measured) per speed. Runs of"
        f" {c.duration_s:g} s at {c.step_s * 1e3:g} ms; {c.evaluations} model evaluations (repeated"
        f" points come from the run cache), {c.runs_computed} runs computed, {c.wall_s:.0f} s."
        f" Optimiser: {c.status}",
        "",
        "| parameter | bounds | before | after |",
        "|---|---|---|---|",
        *[
            f"| {p} | {_quantity(k, lo)} - {_quantity(k, hi)} | {_quantity(k, b)} | {_quantity(k, a)} |"
            for p, k, lo, hi, b, a in zip(
                c.parameters, c.kinds, c.lower, c.upper, c.before, c.after, strict=True
            )
        ],
        "",
        "| speed [mph] | measured [deg/s2] | model before | model after | tie rod after [lbf] (held out) |",
        "|---|---|---|---|---|",
        *[
            f"| {v:g} | {m:.0f} | {b:.0f} | {a:.0f} | {t:.1f} |"
            for v, m, b, a, t in zip(
                c.speeds_mph, c.measured, c.model_before, c.model_after, c.tie_rod_after_lbf, strict=True
            )
        ],
        "",
        f"RMS of ln(model/measured): **{c.residual_rms_before:.3f} before, {c.residual_rms_after:.3f} after**"
        f" (typical misfit a factor {math.exp(c.residual_rms_before):.2f}"
        f" -> {math.exp(c.residual_rms_after):.2f}).",
        "",
        "Parameter values after the fit: "
        + ", ".join(f"`{k}` = {v:.4g}" for k, v in c.overrides_after.items())
        + ". "
        + verdict,
        "",
        f"![calibration]({image_prefix}calibration.png)",
        "",
    ]
    return "\n".join(lines)


def plot_calibration(c: Calibration, path: Path) -> None:
    plt = plots.pyplot()

    fig, ax = plt.subplots(figsize=(7, 4))
    ax.plot(c.speeds_mph, c.measured, "ks--", label="measured (Fig. 7.1)")
    ax.plot(c.speeds_mph, c.model_before, "o:", label="model, nominal")
    ax.plot(c.speeds_mph, c.model_after, "o-", label="model, calibrated")
    ax.axhline(400.0, color="grey", lw=0.8, ls="--", label="400 deg/s²")
    ax.set_xlabel("speed [mph]")
    ax.set_ylabel("first-order SW acceleration [deg/s²]")
    ax.set_yscale("log")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    ax.set_title(
        ", ".join(f"{p} {_quantity(k, a)}" for p, k, a in zip(c.parameters, c.kinds, c.after, strict=True)),
        fontsize=9,
    )
    plots.save(fig, path)


def run_calibration(
    out_dir: Path = DEFAULT_OUT, measured_csv: Path | str = MEASURED_28G, **options
) -> Calibration:
    """:func:`calibrate`, its record, figure and table written to ``out_dir``."""

    def clear_earlier_fit() -> None:  # only once the inputs are valid: bad input loses nothing
        out_dir.mkdir(parents=True, exist_ok=True)
        invalidate(out_dir / f"calibration.{suffix}" for suffix in ("json", "png", "md"))

    options.setdefault("cache_dir", out_dir / "cache")
    c = calibrate(measured_csv, on_start=clear_earlier_fit, **options)
    record = {**asdict(c), "measured_name": Path(measured_csv).name}
    write_text_atomic(out_dir / "calibration.json", json.dumps(record, indent=1))
    plot_calibration(c, out_dir / "calibration.png")
    write_text_atomic(out_dir / "calibration.md", calibration_markdown(c, Path(measured_csv).name))
    return c


def calibration_section(out_dir: Path = DEFAULT_OUT, image_prefix: str = "calibration/") -> str:
    """The calibration section for results/REPORT.md, from ``out_dir/calibration.json``."""
    data = json.loads((out_dir / "calibration.json").read_text())
    measured = data.pop("measured_name", MEASURED_28G.name)
    return calibration_markdown(Calibration(**data), measured, image_prefix)
