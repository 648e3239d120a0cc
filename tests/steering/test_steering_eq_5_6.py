"""Eq. 5.6 reproduced by the steering unit within 1 % over its fitted range, 5-30 lbf.

Eq. 5.6 (thesis, Fig. 5.4): the steering-wheel resonance measured on the shaker falls with the
tie-rod force amplitude TRF [lbf] as f_n = 21.286 exp(-0.0281 TRF) Hz. With the thesis's
empirical column (friction_model 0) the unit turns the amplitude it estimates into the column
stiffness of eq. 5.7, Kmesh2 = Isw (2 pi f_n)^2, beside which it keeps the column-mount bushing
Kb2, so its undamped wheel mode is sqrt(f_n^2 + Kb2 / (4 pi^2 Isw)) (+0.5 % at 30 lbf, where
Kmesh2 is smallest). The resonance is found where the steering-wheel *velocity* response to
F_rack = TRF sin(2 pi f t) peaks: a velocity response peaks at the undamped natural frequency
whatever the damping. The expected numbers come from the formula above, not from the unit's
parameters for eq. 5.6, so an error in the unit's eq. 5.6 (its exponent 3.6 % off moves the
30 lbf resonance by 3 %) fails the test.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.constants import lbf

from nibble.signals import harmonic_amplitude, parabolic_peak
from nibble.studies.steering import sine_response, table_model

SETTLE = 0.8  # s: > 5 time constants of the slowest wheel-mode decay (zeta ~0.1 at 9 Hz)


def eq_5_6(force_lbf: float) -> float:
    """Thesis eq. 5.6 [Hz]."""
    return 21.286 * math.exp(-0.0281 * force_lbf)


def velocity_amplitude(force_lbf: float, frequency: float) -> float:
    response = sine_response({"friction_model": 0}, force_lbf * lbf, frequency, settle=SETTLE, keep=True)
    time = response["time"]
    steady = time >= SETTLE
    return harmonic_amplitude(time[steady], response["series"]["sw_rate"][steady], frequency)


@pytest.mark.slow
@pytest.mark.parametrize("force_lbf", (5.0, 10.0, 20.0, 30.0))
def test_steering_wheel_resonance_is_eq_5_6_within_1_percent(force_lbf):
    p = table_model({"friction_model": 0}).p
    expected = math.sqrt(eq_5_6(force_lbf) ** 2 + p.Kb2 / (4.0 * math.pi**2 * p.Isw))
    frequencies = expected * np.array([0.98, 0.99, 1.0, 1.01, 1.02])
    amplitudes = [velocity_amplitude(force_lbf, f) for f in frequencies]
    assert 0 < int(np.argmax(amplitudes)) < len(amplitudes) - 1, "peak outside the searched band"
    assert parabolic_peak(frequencies, amplitudes) == pytest.approx(expected, rel=0.01)
