"""The tire's hub forces with the hub fixed against a hand derivation that shares no code with the
unit (tests/tire_reference.py): amplitude and phase of the wheel-order force of an imbalance on
the tread ring and of a rim weight, so a mass placed on the wrong side of the wheel fails."""

from __future__ import annotations

import math

import numpy as np
import pytest
from tire_reference import first_harmonic, fixed_hub_forces, phase_difference

from fmus.tire.equations import TireModel

STEP = 1e-3


def fixed_hub_run(parameters: dict, speed: float, duration: float = 1.0) -> dict[str, np.ndarray]:
    """The tire model stepped with the hub held at the origin; the second half of the run (the
    sidewall transients are overdamped and gone after 0.1 s)."""
    model = TireModel(parameters)
    inputs = model.default_inputs() | {"speed": speed}
    state = model.initial_state(0.0, inputs)
    rows = []
    for i in range(round(duration / STEP)):
        state = model.step(i * STEP, state, inputs, STEP)
        out = model.outputs((i + 1) * STEP, state, inputs)
        rows.append((out["wheel_angle"], out["Fx_hub"], out["Fz_hub"]))
    steady = np.array(rows)[len(rows) // 2 :]
    return {"model": model, "wheel_angle": steady[:, 0], "Fx_hub": steady[:, 1], "Fz_hub": steady[:, 2]}


@pytest.mark.parametrize(
    ("parameters", "speed"),
    [
        ({"imbalance_mass": 0.028, "counterbalance_mass": 0.0}, 33.528),  # 28 g on the ring, 75 mph
        ({"imbalance_mass": 0.030, "imbalance_angle": 2.0, "counterbalance_mass": 0.0}, 31.293),  # 70 mph
        ({"counterbalance_mass": 0.028, "counterbalance_angle": -1.0}, 26.822),  # a rim weight, 60 mph
    ],
    ids=["ring-28g-75mph", "ring-30g-at-2rad-70mph", "rim-28g-60mph"],
)
def test_fixed_hub_force_amplitude_and_phase_follow_the_hand_derivation(parameters, speed):
    run = fixed_hub_run(parameters, speed)
    reference = fixed_hub_forces(run["model"].p.values, speed)
    for name in ("Fx_hub", "Fz_hub"):
        found = first_harmonic(run["wheel_angle"], run[name])
        # amplitude to 0.1 % and phase to 1 mrad (the added-mass approximation of the reference is
        # ~1e-5 here); a mass on the opposite side of the wheel is off by pi in phase
        assert abs(found) == pytest.approx(abs(reference[name]), rel=1e-3), name
        assert abs(phase_difference(found, reference[name])) < 1e-3, name


def test_ring_dynamics_raise_the_fore_aft_force_above_the_bare_centrifugal_force():
    """28 g on the ring at 75 mph: m R Omega^2 = 82.4 N. The tangential sidewall and the ring's
    rotation (2 mT R^2) put the fore-aft ring mode above the wheel order, which amplifies Fx; the
    contact patch carries part of the radial force to the road, which lowers Fz."""
    speed, parameters = 33.528, {"imbalance_mass": 0.028, "counterbalance_mass": 0.0}
    run = fixed_hub_run(parameters, speed)
    centrifugal = 0.028 * run["model"].p.R * (speed / run["model"].p.R) ** 2
    assert abs(first_harmonic(run["wheel_angle"], run["Fx_hub"])) > 1.05 * centrifugal
    assert abs(first_harmonic(run["wheel_angle"], run["Fz_hub"])) < 0.95 * centrifugal
    # an imbalance at the bottom (angle 0) at t = 0 pulls the ring down: Fz_hub peaks half a turn later
    fz = first_harmonic(run["wheel_angle"], run["Fz_hub"])
    assert abs(math.remainder(np.angle(fz) - math.pi, 2 * math.pi)) < 0.5
