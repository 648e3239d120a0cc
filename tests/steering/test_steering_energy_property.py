"""Energy balance of the steering over random steering units within the declared ranges (hypothesis).

The work of the tie-rod force ``F_rack`` equals the change of stored (kinetic and spring) energy
plus what the dampers and the two friction sliders dissipate, over a short run with stick-slip;
the terms are written out from the physics in ``test_steering_model.power_terms``. The power
assist is off (``B = 0``): an assist is an active element whose power would enter as a source.
"""

from __future__ import annotations

import math

import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st
from property_support import scaled_parameters
from test_steering_model import power_terms, simulate

from fmus.steering.equations import SteeringModel

SAMPLED = [
    "Mr",
    "Mh",
    "Isw",
    "r_p",
    "Kb2",
    "Cb2",
    "Cd",
    "Kmesh",
    "Kmesh2",
    "Ktbar",
    "Ctbar",
    "Csc",
    "fr",
    "fsc",
]
#: Both errors (TR-BDF2's and the trapezoid's) are second order: at 0.25 ms a stuck 20 N, 20 Hz case
#: missed by 0.51 % (the example below), at 0.125 ms by 0.13 % (then 0.033 % at 62.5 us).
STEP = 1.25e-4


@pytest.mark.slow
@settings(max_examples=8)
@example(  # once found at STEP = 0.25 ms: stuck frictions at the top frequency
    parameters={
        "Mr": 5.38, "Mh": 7.67, "Isw": 0.12, "r_p": 0.003928, "Kb2": 2.0, "Cb2": 0.89, "Cd": 2000.0,
        "Kmesh": 40671.0, "Kmesh2": 742.7, "Ktbar": 108.28, "Ctbar": 0.16, "Csc": 0.2, "fr": 44.48,
        "fsc": 0.2938,
    },
    amplitude=20.0,
    frequency=20.0,
)  # fmt: skip
@given(
    parameters=scaled_parameters(SteeringModel, SAMPLED),
    amplitude=st.floats(20.0, 300.0),  # N: from stuck frictions to slipping ones
    frequency=st.floats(5.0, 25.0),  # Hz
)
def test_work_of_the_tie_rod_force_is_stored_or_dissipated(parameters, amplitude, frequency):
    model = SteeringModel({**parameters, "friction_model": 1, "B": 0.0, "max_substep": STEP})

    def force(t: float) -> float:
        return amplitude * math.sin(2.0 * math.pi * frequency * t)

    states, _ = simulate(model, force, 0.2, STEP)
    supplied = dissipated = 0.0
    for i in range(len(states) - 1):
        held = force(i * STEP)  # F_rack is held over each step
        a, b = power_terms(model, states[i], held), power_terms(model, states[i + 1], held)
        supplied += 0.5 * STEP * (a["supplied"] + b["supplied"])
        dissipated += 0.5 * STEP * (a["dissipated"] + b["dissipated"])
    stored = power_terms(model, states[-1], 0.0)["stored"] - power_terms(model, states[0], 0.0)["stored"]
    assert supplied > 0.0
    # to the integrator's tolerance: 0.5 % of the work done (TR-BDF2 and the trapezoid at STEP)
    assert supplied == pytest.approx(stored + dissipated, rel=5e-3)
