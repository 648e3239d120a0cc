"""``nibble sensitivity``: thesis Figs. 7.7-7.10, steering parameters varied at 65-80 mph, 28 g.

Factors (thesis Ch. 7, "Parameter Variation"), each a multiplicative change of the SSV value:

* column damping ``steering.Cb2`` +-50 % (Fig. 7.7);
* steering-wheel inertia ``steering.Isw`` +-25 % (Fig. 7.8);
* compliant-friction stiffness +-20 % (Fig. 7.9): the stiffness of the column friction spring
  ``Kmesh2``, the element that sets the steering-wheel mode ("modifies the resonant frequency
  by affecting how much sticking is involved"). With ``friction_model = 0`` (the default) the
  unit computes it from eq. 5.6/5.7, ``Kmesh2 = (2 pi f_n)^2 Isw`` with
  ``f_n = fn_zero_force exp(-fn_softening TRF)``, so a factor s on the stiffness at every
  tie-rod force is ``fn_zero_force * sqrt(s)``; with ``friction_model = 1`` it is ``Kmesh2 * s``;
* torsion bar ``steering.Ktbar`` +-20 % (Fig. 7.10).

The inertia factor holds the friction stiffness: with model 0, eq. 5.7 would otherwise scale
``Kmesh2`` with ``Isw`` and leave the column frequency sqrt(Kmesh2/Isw) untouched, which is an
artefact of the fit (eq. 5.7 turns the measured frequency into a stiffness for the nominal
inertia), not a property of a heavier wheel. So ``Isw * s`` comes with ``fn_zero_force / sqrt(s)``.

The metric is the first-order (wheel-order) SW acceleration over the second half of each run;
the "peak" is its largest value over the four speeds (the resonance level of the sweep).
"""

from __future__ import annotations

import dataclasses
import json
import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..defaults import DEFAULT_SYSTEM, IMBALANCE_G, RESULTS, SENSITIVITY_DURATION_S, SENSITIVITY_STEP_S
from ..outputs import invalidate
from ..results_io import write_text_atomic
from ..sweep import Value, case_spec, run_specs, ssp_digest
from ..sweep.cache import RESULT_STATUSES
from .cases import THESIS_SPEEDS_MPH, Case, resolve_for, with_set
from .sensitivity_effects import effects, variant_of
from .sensitivity_plots import plot_psd_overlay, plot_tornado

DEFAULT_OUT = RESULTS / "sensitivity"
RESULTS_FILE = "sensitivity.json"


def nominal_parameters(
    ssp: Path | str = DEFAULT_SYSTEM, parameter_set: str | None = None
) -> dict[str, Value]:
    """The values of a parameter set of the system (``component.variable`` -> value; None: the
    SSD's default set)."""
    from master.ssp import open_system

    with open_system(ssp) as system:
        chosen = with_set(system, parameter_set)
        return {k: v.value for k, v in chosen.parameters.items()}


def _require(nominal: Mapping[str, Value], *names: str) -> None:
    missing = [n for n in names if n not in nominal]
    if missing:
        raise KeyError(f"the SSP's parameter set has no {', '.join(missing)}")


@dataclass(frozen=True)
class Factor:
    """A named multiplicative change of one physical property, as parameter overrides."""

    name: str
    label: str
    delta: float  # the +- fraction of the study
    thesis: str  # the thesis's conclusion (Ch. 7)
    overrides: Callable[[Mapping[str, Value], float], dict[str, Value]]


def _direct(variable: str) -> Callable[[Mapping[str, Value], float], dict[str, Value]]:
    def overrides(nominal: Mapping[str, Value], scale: float) -> dict[str, Value]:
        _require(nominal, variable)
        return {variable: float(nominal[variable]) * scale}

    return overrides


def _empirical(nominal: Mapping[str, Value]) -> bool:
    return int(nominal.get("steering.friction_model", 0)) == 0


def _friction_stiffness(nominal: Mapping[str, Value], scale: float) -> dict[str, Value]:
    if _empirical(nominal):
        _require(nominal, "steering.fn_zero_force")
        return {"steering.fn_zero_force": float(nominal["steering.fn_zero_force"]) * math.sqrt(scale)}
    _require(nominal, "steering.Kmesh2")
    return {"steering.Kmesh2": float(nominal["steering.Kmesh2"]) * scale}


def _inertia(nominal: Mapping[str, Value], scale: float) -> dict[str, Value]:
    _require(nominal, "steering.Isw")
    values: dict[str, Value] = {"steering.Isw": float(nominal["steering.Isw"]) * scale}
    if _empirical(nominal):  # hold Kmesh2 = (2 pi f_n)^2 Isw at its nominal value
        _require(nominal, "steering.fn_zero_force")
        values["steering.fn_zero_force"] = float(nominal["steering.fn_zero_force"]) / math.sqrt(scale)
    return values


FACTORS: dict[str, Factor] = {
    f.name: f
    for f in (
        Factor(
            "steering.Cb2",
            "column damping Cb2",
            0.50,
            "matters only near the 75 mph critical speed (light nominal damping)",
            _direct("steering.Cb2"),
        ),
        Factor(
            "steering.Isw",
            "SW inertia Isw",
            0.25,
            "noticeable: shifts the resonant frequency (speed)",
            _inertia,
        ),
        Factor(
            "friction_stiffness",
            "compliant-friction stiffness Kmesh2",
            0.20,
            "significant: modifies the resonant frequency through the amount of sticking",
            _friction_stiffness,
        ),
        Factor(
            "steering.Ktbar",
            "torsion bar Ktbar",
            0.20,
            "relatively small despite the large change",
            _direct("steering.Ktbar"),
        ),
    )
}


def factor_overrides(name: str, nominal: Mapping[str, Value], scale: float) -> dict[str, Value]:
    """Parameter overrides for ``scale`` x the property ``name``: a FACTORS key or any
    ``component.variable`` of the parameter set (scaled directly)."""
    if name in FACTORS:
        return FACTORS[name].overrides(nominal, scale)
    return _direct(name)(nominal, scale)


def combined_overrides(nominal: Mapping[str, Value], scales: Mapping[str, float]) -> dict[str, Value]:
    """Overrides for several factors at once. Factors that touch the same parameter multiply
    (e.g. Isw and the friction stiffness both act on ``fn_zero_force`` with model 0)."""
    values: dict[str, Value] = {}
    for name, scale in scales.items():
        for key, value in factor_overrides(name, nominal, scale).items():
            if key in values:
                values[key] = float(values[key]) * float(value) / float(nominal[key])
            else:
                values[key] = value
    return values


def run_sensitivity(
    out_dir: Path = DEFAULT_OUT,
    speeds_mph: Sequence[float] = THESIS_SPEEDS_MPH,
    imbalance_g: float = IMBALANCE_G,
    duration: float = SENSITIVITY_DURATION_S,
    step: float = SENSITIVITY_STEP_S,
    factors: Sequence[str] = tuple(FACTORS),
    ssp: Path | str = DEFAULT_SYSTEM,
    client: Any | None = None,
    cache_dir: Path | None = None,
    progress: bool = True,
    plots: bool = True,
    parameter_set: str | None = None,
    should_stop: Callable[[], str | None] | None = None,
) -> dict[str, Any]:
    """Run nominal, low and high of every factor at every speed on ``parameter_set`` (None: the
    SSD's default); write the JSON, the figures and ``sensitivity.md`` into ``out_dir``; return the
    results (see :func:`sensitivity_section`)."""
    started = time.perf_counter()
    # a stopped or failed study leaves none of an earlier study's results in out_dir
    invalidate([out_dir / RESULTS_FILE, out_dir / "sensitivity.md", out_dir / "tornado.png"])
    invalidate(out_dir.glob("psd_*.png"))
    base = resolve_for(
        ssp, Case(imbalance_g=imbalance_g, duration=duration, step=step, parameter_set=parameter_set)
    )
    nominal = nominal_parameters(ssp, base.parameter_set)
    digest = ssp_digest(ssp)
    variants: list[tuple[str, str, float, dict[str, Value]]] = [("nominal", "nominal", 1.0, {})]
    for name in factors:
        delta = FACTORS[name].delta
        for side, scale in (("low", 1.0 - delta), ("high", 1.0 + delta)):
            variants.append((name, side, scale, factor_overrides(name, nominal, scale)))
    specs = []
    for _, _, _, overrides in variants:
        for v in speeds_mph:
            case = dataclasses.replace(base, speed_mph=v, extra=tuple(sorted(overrides.items())))
            specs.append(case_spec(case, ssp, digest))
    records = run_specs(specs, cache_dir or out_dir / "cache", client, progress, "sensitivity", should_stop)
    results: dict[str, Any] = {
        "speeds_mph": list(speeds_mph),
        "imbalance_g": imbalance_g,
        "parameter_set": base.parameter_set,
        "imbalance_parameter": base.imbalance_parameter,
        "duration_s": duration,
        "step_s": step,
        "friction_model": int(nominal.get("steering.friction_model", 0)),
        "variants": [],
    }
    for i, (name, side, scale, overrides) in enumerate(variants):
        runs = records[i * len(speeds_mph) : (i + 1) * len(speeds_mph)]
        results["variants"].append(
            {
                "factor": name,
                "side": side,
                "scale": scale,
                "overrides": overrides,
                "sw_acc_deg_s2": [_metric(r, "sw_acc_deg_s2") for r in runs],
                "tie_rod_force_lbf": [_metric(r, "tie_rod_force_lbf") for r in runs],
                "psd": [r.get("psd") for r in runs],
            }
        )
    results["wall_s"] = time.perf_counter() - started
    results["computed"] = sum(not r["cached"] for r in records)
    out_dir.mkdir(parents=True, exist_ok=True)
    write_text_atomic(out_dir / RESULTS_FILE, json.dumps(results))
    if plots:
        for name in factors:
            plot_psd_overlay(results, name, FACTORS[name].label, out_dir / f"psd_{factor_slug(name)}.png")
        labels = {name: factor.label for name, factor in FACTORS.items()}
        plot_tornado(results, labels, out_dir / "tornado.png")
    write_text_atomic(out_dir / "sensitivity.md", "# Sensitivity study\n\n" + sensitivity_section(results))
    return results


def _metric(record: Mapping[str, Any], name: str) -> float:
    """A summary value of a run with a result (complete or inaccurate: the same step for every
    variant, so their coupling errors largely cancel in the effects); NaN without one."""
    if record["status"] not in RESULT_STATUSES:
        return math.nan
    return float(record["summary"][name])


def factor_slug(name: str) -> str:
    return name.replace("steering.", "").replace(".", "_")


def load_results(out_dir: Path = DEFAULT_OUT) -> dict[str, Any]:
    return json.loads((out_dir / RESULTS_FILE).read_text())


def sensitivity_section(results: Mapping[str, Any], image_prefix: str = "") -> str:
    """Markdown section: the ranking of the factors beside the thesis's Ch. 7 conclusions.

    ``results``: what :func:`run_sensitivity` returns or :func:`load_results` reads.
    ``image_prefix``: path from the including document to the figures, e.g. ``"sensitivity/"``
    for results/REPORT.md."""
    speeds = results["speeds_mph"]
    base = variant_of(results, "nominal", "nominal")["sw_acc_deg_s2"]
    ranked = effects(results)
    model = results.get("friction_model", 0)
    lines = [
        f"## Parameter sensitivity (thesis Figs. 7.7-7.10), {results['imbalance_g']:g} g at"
        f" {', '.join(f'{v:g}' for v in speeds)} mph, parameter set {results.get('parameter_set')}",
        "",
        f"Each run: {results['duration_s']:g} s at a {results['step_s'] * 1e3:g} ms step, first-order SW"
        " acceleration over the second half. *Peak* = largest value over the speeds. Nominal:"
        f" {', '.join(f'{a:.0f}' for a in base)} deg/s2. Compliant-friction stiffness = the column"
        " friction spring Kmesh2"
        + (
            " (friction_model 0: scaled through fn_zero_force, Kmesh2 proportional to its square);"
            if model == 0
            else " (friction_model 1: Kmesh2 scaled);"
        )
        + " the inertia factor holds Kmesh2 (see `nibble/studies/sensitivity.py`).",
        "",
        "| rank | factor | change | peak SW acc. change low / high | largest change at one speed"
        " | peak at [mph] low / nominal / high | thesis (Ch. 7) |",
        "|---|---|---|---|---|---|---|",
    ]
    base_peak_speed = speeds[int(np.nanargmax(base))]
    for rank, row in enumerate(ranked, 1):
        factor = FACTORS.get(row["factor"])
        label = factor.label if factor else row["factor"]
        thesis = factor.thesis if factor else "-"
        delta = f"+-{(1 - row['low_scale']) * 100:.0f} %"
        lines.append(
            f"| {rank} | {label} | {delta} | {row['low_peak_change_pct']:+.1f} % /"
            f" {row['high_peak_change_pct']:+.1f} % | {row['max_speed_change_pct']:.1f} % at"
            f" {row['speed_of_max_change_mph']:g} mph | {row['low_peak_speed_mph']:g} /"
            f" {base_peak_speed:g} / {row['high_peak_speed_mph']:g} | {thesis} |"
        )
    lines += [
        "",
        "Change of the first-order SW acceleration at each speed [%] (low / high):",
        "",
        "| factor | " + " | ".join(f"{v:g} mph" for v in speeds) + " |",
        "|---|" + "---|" * len(speeds),
    ]
    for row in ranked:
        factor = FACTORS.get(row["factor"])
        cells = [
            f"{lo:+.1f} / {hi:+.1f}"
            for lo, hi in zip(row["low_change_pct"], row["high_change_pct"], strict=True)
        ]
        lines.append(f"| {factor.label if factor else row['factor']} | " + " | ".join(cells) + " |")
    order = " > ".join(
        (FACTORS[r["factor"]].label if r["factor"] in FACTORS else r["factor"]) for r in ranked
    )
    lines += [
        "",
        f"Ranking by the change of the peak: {order}. The thesis ranks SW inertia and compliant"
        " friction first, column damping as relevant only near 75 mph (its critical speed), and the"
        " torsion bar as small.",
        "",
        *[_where(row, base_peak_speed) for row in ranked],
        "",
        f"![tornado]({image_prefix}tornado.png)",
        "",
        *[
            f"![PSD {slug}]({image_prefix}psd_{slug}.png)"
            for slug in (factor_slug(r["factor"]) for r in ranked)
        ],
        "",
    ]
    return "\n".join(lines)


def _where(row: Mapping[str, Any], peak_speed: float) -> str:
    factor = FACTORS.get(row["factor"])
    label = factor.label if factor else row["factor"]
    speed = row["speed_of_max_change_mph"]
    at = "the nominal model's peak (its critical speed)" if speed == peak_speed else "off the nominal peak"
    shift = (
        f"; the peak moves to {row['low_peak_speed_mph']:g} / {row['high_peak_speed_mph']:g} mph (low / high)"
        if peak_speed != row["low_peak_speed_mph"] or peak_speed != row["high_peak_speed_mph"]
        else ""
    )
    return f"- {label}: acts most at {speed:g} mph, {at}{shift}."
