"""What force eq. 5.6 reads in the thesis's column element (friction_model 0).

``fn_force_measure`` 0: the tie-rod force's first-order amplitude sqrt(2 variance), as on the
shaker. 1: the peak of the biased force, amplitude + |mean + fn_force_bias|, as the thesis's
Simulink model read it: its steering's input was "the tie rod force amplitude vs. time" (thesis
p. 97) from the integrated model, whose tie-rod force carries a static bias of "a few lbs"
(p. 86; about -5 lbf in Figs. 6.6 and 7.6). The column stiffness is then eq. 5.7's
Isw (2 pi f_n)^2 with eq. 5.6's f_n = 21.286 exp(-0.0281 TRF) Hz of that force, in its 5-30 lbf.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from fmus.steering import generated as gen
from fmus.steering.equations import SteeringModel
from nibble.defaults import lbf


def _column_stiffness(measure: int, bias_n: float, amplitude_n: float, mean_n: float) -> float:
    model = SteeringModel({"friction_model": 0, "fn_force_measure": measure, "fn_force_bias": bias_n})
    x = np.zeros(len(gen.STATE_NAMES))
    x[gen.STATE_NAMES.index("F_rack_mean")] = mean_n
    x[gen.STATE_NAMES.index("F_rack_variance")] = 0.5 * amplitude_n**2  # a sine's variance
    return float(model.outputs(0.0, x, {"F_rack": mean_n})["Kmesh2_active"])


def _eq57(force_lbf: float) -> float:
    isw = SteeringModel({}).p.Isw
    clamped = min(max(force_lbf, 5.0), 30.0)
    return isw * (2.0 * math.pi * 21.286 * math.exp(-0.0281 * clamped)) ** 2


@pytest.mark.parametrize(
    ("amplitude_lbf", "mean_lbf", "bias_lbf"), [(12.0, 0.0, -5.0), (8.0, 3.0, -5.0), (10.0, -2.0, 1.0)]
)
def test_the_biased_peak_is_amplitude_plus_the_magnitude_of_mean_and_bias(amplitude_lbf, mean_lbf, bias_lbf):
    read = _column_stiffness(1, bias_lbf * lbf, amplitude_lbf * lbf, mean_lbf * lbf)
    assert read == pytest.approx(_eq57(amplitude_lbf + abs(mean_lbf + bias_lbf)), rel=1e-9)


def test_the_amplitude_measure_ignores_mean_and_bias():
    read = _column_stiffness(0, -5.0 * lbf, 12.0 * lbf, 3.0 * lbf)
    assert read == pytest.approx(_eq57(12.0), rel=1e-9)


def test_the_thesis_sets_bias_moves_the_column_by_two_5_mph_steps_of_the_wheel_order():
    """The -5 lbf bias adds 5 lbf to eq. 5.6's input at 12 lbf of amplitude: f_n falls by the factor
    exp(-0.0281 * 5) = 0.869, the wheel order's ratio from 75 to 65 mph (12.11 / 13.97 = 0.867)."""
    unbiased = _column_stiffness(0, 0.0, 12.0 * lbf, 0.0)
    biased = _column_stiffness(1, -5.0 * lbf, 12.0 * lbf, 0.0)
    assert math.sqrt(biased / unbiased) == pytest.approx(math.exp(-0.0281 * 5.0), rel=1e-9)
