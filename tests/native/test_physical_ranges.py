"""No absurd value comes back with fmi2OK, in both builds of every unit: an input outside its
physical range is refused, and a step that would take a state or an output outside its range is
refused with the state left at the step's start (fmus/common/contract.md says what the ranges
are and why). The absurd cases once accepted, a random-input campaign, and the legitimate studies."""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np
import pytest
from fmpy.fmi1 import FMICallException
from native_support import NATIVE_MODELS

from fmus.registry import unit
from master.execution import open_fmu
from master.simulation import run as master_run
from nibble.defaults import mph

BUILDS = ("pythonfmu", "native")
STEP = 1e-3


def _fmu(fmu_path, native_fmu, model: str, build: str):
    return fmu_path(model) if build == "pythonfmu" else native_fmu(model)


def ranges(model: str) -> dict[str, tuple[float, float]]:
    """Declared (minimum, maximum) of every output and state of the unit that has a range."""
    declared = unit(model).model
    signals = {s.name: s for s in (*declared.STATES, *declared.OUTPUTS)}
    return {n: (s.minimum, s.maximum) for n, s in signals.items() if s.minimum is not None}


def outside(values: Mapping[str, float], bounds: Mapping[str, tuple[float, float]]) -> dict[str, float]:
    return {n: v for n, v in values.items() if not bounds[n][0] <= v <= bounds[n][1]}


#: (model, inputs held, how the unit ends it, the words of its message). "input": the first step
#: is refused; "range": steps run until one would leave a range (every accepted one within them).
ONCE_ACCEPTED_CASES = [
    # was OK for 15-22 steps while x_hub ran to 1.8 m, later -5.7e130 m
    ("Suspension", {"Fz_hub": 1e6}, "input", "Fz_hub = 1000000.0 is invalid: it must be <= 100000 N"),
    ("Suspension", {"Fz_hub": 1e5}, "range", "outside its physical range"),  # the largest accepted load
    # was Fz_hub = 3.5e9 N with OK
    ("Tire", {"vx_hub": 1e6}, "input", "vx_hub = 1000000.0 is invalid: it must be <= 20 m/s"),
    ("Tire", {"vx_hub": 20.0}, "range", "outside its physical range"),
    # was y_rack = 0.31 m with OK, where the suspension refuses more than 0.1 m (20 kN: the assist
    # holds the rack N + 1 times stiffer, and 10 kN no longer takes it there within 300 steps)
    ("Steering", {"F_rack": 2e4}, "range", "the step would take y_rack to 0.1000"),
    # was Fz = -81 kN, and Fy = 90 kN
    ("Tire", {"z_hub": 1.0}, "input", "z_hub = 1.0 is invalid: it must be <= 0.15 m"),
    ("Tire", {"toe": 1.5}, "input", "toe = 1.5 is invalid: it must be <= 0.7 rad"),
    ("PlaybackTire", {"z_hub": 1.0}, "input", "z_hub = 1.0 is invalid: it must be <= 0.15 m"),
]


@pytest.mark.parametrize("build", BUILDS)
@pytest.mark.parametrize(("model", "inputs", "ended_by", "words"), ONCE_ACCEPTED_CASES)
def test_an_absurd_input_or_state_is_refused_never_returned_with_ok(
    fmu_path, native_fmu, model, inputs, ended_by, words, build
):
    bounds = ranges(model)
    with open_fmu(_fmu(fmu_path, native_fmu, model, build)) as fmu:
        names = list(bounds)
        fmu.initialize(0.0, None)
        fmu.set(inputs, check=False)  # the FMU's own check, not the master's
        accepted, last_good = 0, fmu.get(names)
        for n in range(300):
            try:
                fmu.fmu.doStep(n * STEP, STEP)
            except FMICallException as refusal:
                assert refusal.status == 2  # fmi2Discard
                break
            accepted += 1
            last_good = fmu.get(names)
            assert not outside(dict(zip(names, last_good, strict=True)), bounds)
        else:
            pytest.fail(f"{model} {inputs}: 300 steps accepted")
        assert fmu.get(names) == last_good  # the state stays at the last good point
    assert (accepted == 0) == (ended_by == "input"), accepted
    assert any(words in m for m in fmu.log), list(fmu.log)


def _random_inputs(model: str, count: int, seed: int) -> tuple[list[str], np.ndarray]:
    """``count`` input vectors within +-10x of the declared ranges about their centres: each input's
    offset is log-uniform from 1e-4 to 10 half-widths with a random sign; half the vectors are
    scaled to lie wholly within the ranges, so that as many steps are taken as refused."""
    inputs = unit(model).model.INPUTS
    low = np.array([s.minimum for s in inputs])
    high = np.array([s.maximum for s in inputs])
    centre, half = 0.5 * (low + high), 0.5 * (high - low)
    rng = np.random.default_rng(seed)
    offset = rng.choice([-1.0, 1.0], (count, len(inputs))) * 10.0 ** rng.uniform(
        -4.0, 1.0, (count, len(inputs))
    )
    inside = rng.random(count) < 0.5
    offset[inside] /= np.maximum(1.0, np.abs(offset[inside]).max(axis=1, keepdims=True))
    return [s.name for s in inputs], centre + offset * half


#: Vectors per unit and build: the native build takes the whole campaign; through
#: pythonfmu a tenth keeps the test to seconds.
CAMPAIGN = {"native": 1000, "pythonfmu": 100}


@pytest.mark.parametrize("build", BUILDS)
@pytest.mark.parametrize("model", NATIVE_MODELS)
def test_a_random_input_campaign_returns_no_value_outside_its_range_with_ok(
    fmu_path, native_fmu, model, build
):
    """From a state 20 ms into a run, each vector is held over two steps; every output and state
    read after an accepted step is within its range, every refusal is fmi2Discard."""
    bounds = ranges(model)
    names, vectors = _random_inputs(model, CAMPAIGN[build], seed=19)
    outcomes = {"accepted": 0, "input refused": 0, "range refused": 0, "other refusal": 0}
    with open_fmu(_fmu(fmu_path, native_fmu, model, build), log_limit=4) as fmu:
        fmu.initialize(0.0, None)
        for n in range(20):
            fmu.fmu.doStep(n * STEP, STEP)
        start = fmu.get_state()
        inputs = [fmu.variable(n).value_reference for n in names]
        read = [fmu.variable(n).value_reference for n in bounds]
        for vector in vectors:
            fmu.set_state(start)
            fmu.fmu.setReal(inputs, list(vector))
            for k in range(2):
                try:
                    fmu.fmu.doStep((20 + k) * STEP, STEP)
                except FMICallException as refusal:
                    assert refusal.status == 2, list(fmu.log)
                    last = fmu.log[-1]
                    kind = (
                        "input" if "is invalid" in last else "range" if "physical range" in last else "other"
                    )
                    outcomes[f"{kind} refused" if kind != "other" else "other refusal"] += 1
                    break
                outcomes["accepted"] += 1
                values = dict(zip(bounds, fmu.fmu.getReal(read), strict=True))
                assert not outside(values, bounds), (vector, outside(values, bounds))
        fmu.free_state(start)
    assert outcomes["accepted"] >= 0.4 * len(vectors) and outcomes["input refused"] > 0, outcomes


@pytest.mark.parametrize(
    ("parameter_set", "imbalance", "step"),
    [
        ("F150", "tire.counterbalance_mass", 1e-3),
        ("Thesis", "tire.imbalance_mass", 1e-3),
        ("Thesis", "tire.imbalance_mass", 4e-3),
    ],
)
def test_the_corners_of_the_study_grid_are_never_refused(
    native_front_corner_archive, parameter_set, imbalance, step
):
    """40 and 90 mph with 0 and 36 g (results/REPORT.md, section 6), on both parameter sets, and the
    thesis set at its 4 ms step: no unit refuses a step (the runs end complete or inaccurate)."""
    for speed_mph in (40.0, 90.0):
        for grams in (0.0, 36.0):
            result = master_run(
                native_front_corner_archive, stop_time=1.0, step=step, parameter_set=parameter_set,
                parameters={"tire.speed": speed_mph * mph, imbalance: grams * 1e-3}, record=["tire.Fz_hub"],
            )  # fmt: skip
            assert result.status in ("complete", "inaccurate"), (speed_mph, grams, result.message)
            assert math.isfinite(result["tire.Fz_hub"][-1])


def test_a_run_up_from_standstill_to_the_top_speed_is_never_refused(native_front_corner_archive):
    result = master_run(
        native_front_corner_archive, stop_time=2.0, step=1e-3, parameters={"tire.counterbalance_mass": 0.036},
        inputs=lambda t: {"tire.speed": 100.0 * t / 2.0}, record=["tire.spin_rate"],
    )  # fmt: skip
    assert result.status in ("complete", "inaccurate"), result.message
