"""The steering chain of a front corner against a model derived by hand (tests/system/linear_corner.py).

The steering FMU, with the right-hand corner on its rack (knuckle, tie rod, tire relaxation) and
driven by a sinusoidal left tie-rod force of 1 N, small enough that both compliant frictions stay
stuck, is a linear system; its frequency response at the speeds 40 / 70 / 90 mph (the right
tire's transient terms) must be that of the hand-written matrices, whose parameter values are the
FMU's own start values. The FMU is run through the master's execution layer (nibble.fmu_run); the
reference imports nothing of fmus/.

The input is held over each 0.25 ms step at its mean over the step (what an FMI 2.0 CS master can
do with a known signal): the held staircase's fundamental is the sinusoid times sinc^2(pi f h),
in phase, so the reference is H(j 2 pi f) sinc^2(pi f h).

The hand model's modes below 40 Hz at 40 / 70 / 90 mph: the right toe at 17.2 / 17.2 / 17.3 Hz
(zeta 0.068 / 0.063 / 0.063) and the wheel on its column at 21.4 / 21.2 / 21.3 Hz (zeta 0.027 /
0.011 / 0.003): the assist's 5 ms lag takes the column mode's damping (without the lag, zeta
0.053 / 0.036 / 0.029). Each response is read after that mode has decayed by e^-7 (2 / 4.8 /
16.4 s), and at a step at which the integrator's phase error is small against so sharp a peak.

Agreement measured (native FMU, 0.25 ms): the complex response of sw_angle, y_rack, toe_opposite
and F_rack_opposite within 0.1 / 0.3 / 0.4 % of each output's peak over 5-40 Hz (asserted: 1 %);
the difference falls 4x when the step is halved, so it is the integrator's second-order error,
not a difference of the models. The resonances lie within the half-power band of the hand
model's.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from linear_corner import OUTPUTS, LinearCorner, start_values

from nibble.fmu_run import simulate_fmu

STEP = 2.5e-4
MPH = 0.44704  # m/s
SPEEDS_MPH = (40.0, 70.0, 90.0)
FORCE = 1.0  # N: keeps both frictions below their elastic limits (checked)
FREQUENCIES = (5.0, 10.0, 13.0, 15.0, 17.0, 19.0, 21.0, 25.0, 32.0, 40.0)


@pytest.fixture(scope="module")
def steering(built_dist) -> Path:
    return built_dist / "native" / "Steering.fmu"


def _parameters(steering: Path, speed_mph: float) -> dict[str, float]:
    return {**start_values(steering), "opposite_corner": 1.0, "opposite_speed": speed_mph * MPH}


def settling_time(model: LinearCorner) -> float:
    """Time in which the hand model's least damped mode decays by e^-7 (at least 1 s): the lagged
    assist takes damping from the wheel-on-column mode (zeta 0.003 at 90 mph with the 5 ms lag)."""
    return max(1.0, max(7.0 / (zeta * 2 * math.pi * f) for f, zeta in model.modes() if f < 40.0))


def fmu_response(
    steering: Path, speed_mph: float, frequency: float, step: float = STEP, settle: float = 1.0
) -> tuple[dict[str, complex], dict]:
    """Complex amplitude per newton of each output in the steady state (least squares over ten
    whole periods after ``settle`` seconds, settling_time), and the largest friction deflections."""
    omega = 2 * math.pi * frequency

    def held_mean(t: float) -> dict[str, float]:  # mean of FORCE sin(omega t) over [t, t + h]
        return {"F_rack": FORCE * (math.cos(omega * t) - math.cos(omega * (t + step))) / (omega * step)}

    periods = 10
    stop = step * math.ceil((settle + periods / frequency) / step)
    result = simulate_fmu(
        steering,
        stop,
        step,
        parameters={"opposite_corner": True, "opposite_speed": speed_mph * MPH},
        inputs=held_mean,
        outputs=[*OUTPUTS, "z_column", "z_rack_housing"],
    )
    time = result["time"]
    window = time >= stop - periods / frequency - 1e-9
    basis = np.column_stack(
        [np.sin(omega * time[window]), np.cos(omega * time[window]), np.ones(window.sum())]
    )
    response = {}
    for name in OUTPUTS:
        (sine, cosine, _), *_ = np.linalg.lstsq(basis, result[name][window], rcond=None)
        response[name] = complex(sine, cosine) / FORCE  # a sin + b cos = Im((a + j b) e^{j omega t})
    deflections = {name: float(np.max(np.abs(result[name]))) for name in ("z_column", "z_rack_housing")}
    return response, deflections


def _hold(frequency: float, step: float = STEP) -> float:
    x = math.pi * frequency * step
    return (math.sin(x) / x) ** 2


@pytest.mark.parametrize("speed_mph", SPEEDS_MPH)
def test_frequency_response_is_the_hand_models(steering, speed_mph):
    p = _parameters(steering, speed_mph)
    model = LinearCorner.from_parameters(p)
    measured, reference = {}, {}
    for f in FREQUENCIES:
        measured[f], deflections = fmu_response(steering, speed_mph, f, settle=settling_time(model))
        reference[f] = {k: v * _hold(f) for k, v in model.response(f).items()}
        # the linear regime: both friction springs inside their elastic limits (pure springs)
        ratio = p["friction_breakaway_ratio"]
        assert deflections["z_column"] < ratio * p["fsc"] / p["Kmesh2"]
        assert deflections["z_rack_housing"] < ratio * p["fr"] / p["Kmesh"]
    for name in OUTPUTS:
        peak = max(abs(reference[f][name]) for f in FREQUENCIES)
        errors = [abs(measured[f][name] - reference[f][name]) / peak for f in FREQUENCIES]
        assert max(errors) < 1e-2, (name, errors)


@pytest.mark.parametrize("speed_mph", SPEEDS_MPH)
def test_resonances_are_the_hand_models_modes(steering, speed_mph):
    """Below 40 Hz the chain has two modes, the right corner's toe on the rack and the steering
    wheel on its column, coupled through the rack; each puts a peak in the right toe's response.
    The hand model's peaks lie within the half-power band (zeta f) of its damped natural
    frequencies; the FMU's (a parabola through five responses at most 0.1 Hz apart, inside that
    band) lie within one spacing and 0.05 Hz of the hand model's."""
    model = LinearCorner.from_parameters(_parameters(steering, speed_mph))
    modes = [(f, zeta) for f, zeta in model.modes() if f < 40.0]
    assert len(modes) == 2
    fine = np.arange(5.0, 40.0, 0.01)
    toe = np.array([abs(model.response(f)["toe_opposite"]) for f in fine])
    peaks = fine[1:-1][(toe[1:-1] > toe[:-2]) & (toe[1:-1] > toe[2:])]
    assert len(peaks) == 2
    for (frequency, zeta), hand_peak in zip(modes, peaks, strict=True):
        assert abs(hand_peak - frequency) < zeta * frequency
        # five responses inside the half-power band, where the peak is a parabola
        spacing = min(0.1, zeta * frequency / 2)
        grid = hand_peak + spacing * np.arange(-2, 3)
        settle = settling_time(model)
        amplitudes = [
            abs(fmu_response(steering, speed_mph, f, settle=settle)[0]["toe_opposite"]) for f in grid
        ]
        assert int(np.argmax(amplitudes)) == 2
        a, b, _ = np.polyfit(grid - hand_peak, amplitudes, 2)
        assert abs(-b / (2 * a)) < min(0.05, spacing), (frequency, -b / (2 * a))


def test_the_difference_is_the_integrators_second_order_error(steering):
    """Halving the step divides the FMU's deviation from the hand model by 4 (3-5): what is left
    at the test's step is the TR-BDF2 substeps' and the hold's O(h^2), not a term the models do not share."""
    speed, frequency = 70.0, 19.0
    model = LinearCorner.from_parameters(_parameters(steering, speed))
    deviations = []
    for step in (STEP, STEP / 2):
        measured, _ = fmu_response(steering, speed, frequency, step, settle=settling_time(model))
        reference = model.response(frequency)["sw_angle"] * _hold(frequency, step)
        deviations.append(abs(measured["sw_angle"] - reference) / abs(reference))
    assert 3.0 < deviations[0] / deviations[1] < 5.0, deviations
