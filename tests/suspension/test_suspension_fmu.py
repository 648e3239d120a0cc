"""Suspension acceptance through FMPy on dist/Suspension.fmu."""

import math

import numpy as np
import pytest
from fmpy.fmi1 import FMICallException
from suspension_statics import rest_geometry

from fmus.suspension.equations import SuspensionModel
from master.execution import open_fmu
from nibble.fmu_run import simulate_fmu
from nibble.studies.suspension import TABLE_4_2

FZ = 6500.0


@pytest.fixture(scope="module")
def fmu(fmu_path):
    return fmu_path("Suspension")


def test_fmu_static_inputs_stay_at_rest(fmu):
    res = simulate_fmu(fmu, 2.0, 1e-3, inputs=lambda t: {"Fz_hub": FZ})
    assert np.max(np.abs(res["x_hub"])) < 1e-7
    assert np.max(np.abs(res["z_hub"])) < 1e-7
    assert np.max(np.abs(res["F_tierod"])) < 0.5
    assert res["camber"][0] == pytest.approx(math.radians(14.76), abs=math.radians(0.05))
    assert res["caster"][0] == pytest.approx(math.radians(-6.41), abs=math.radians(0.05))
    assert res["alpha_uca"][0] == pytest.approx(math.radians(9.28), abs=math.radians(0.05))


def test_fmu_sines_keep_the_constraints_and_match_the_model_class(fmu):
    def inputs(t):
        return {
            "Fx_hub": 200.0 * math.sin(2 * math.pi * 14.0 * t),
            "Fz_hub": FZ + 200.0 * math.sin(2 * math.pi * 9 * t),
        }

    res = simulate_fmu(fmu, 1.0, 1e-3, inputs=inputs)
    assert np.max(res["constraint_residual"]) <= 1e-9
    assert np.ptp(res["F_tierod"]) > 100.0
    # same numbers as the plain class (inputs set before each step and held over it)
    m = SuspensionModel()
    u = m.default_inputs()
    x = m.initial_state(0.0, u)
    ref = []
    for i in range(1000):
        u.update(inputs(i * 1e-3))
        x = m.step(i * 1e-3, x, u, 1e-3)
        ref.append(m.outputs((i + 1) * 1e-3, x, u)["F_tierod"])
    np.testing.assert_allclose(res["F_tierod"][1:], ref, rtol=1e-9, atol=1e-9)


def test_fmu_lock_toe_cuts_the_14_Hz_tie_rod_force(fmu):
    def inputs(t):
        return {"Fx_hub": 100.0 * math.sin(2 * math.pi * 14.0 * t), "Fz_hub": FZ}

    # Table 4.2's tie rod puts the toe mode at 14.8 Hz
    free = simulate_fmu(fmu, 1.5, 1e-3, parameters=TABLE_4_2, inputs=inputs, outputs=["F_tierod", "toe"])
    locked = simulate_fmu(
        fmu,
        1.5,
        1e-3,
        parameters={**TABLE_4_2, "lock_toe": True},
        inputs=inputs,
        outputs=["F_tierod", "toe"],
    )
    assert np.ptp(free["F_tierod"][-500:]) > 10.0 * np.ptp(locked["F_tierod"][-500:])
    assert np.ptp(locked["toe"]) < 0.05 * np.ptp(free["toe"])


def test_fmu_rack_outboard_against_a_held_knuckle_pushes_the_rack_inboard(fmu):
    res = simulate_fmu(
        fmu,
        0.5,
        1e-3,
        parameters={**TABLE_4_2, "lock_toe": True},
        inputs=lambda t: {"Fz_hub": FZ, "y_rack": 1e-4},
        outputs=["F_tierod", "F_rack"],
    )
    # Locked toe: the rack's 0.1 mm outboard shortens the tie rod by e_y x 0.1 mm (e_y its direction
    # cosine along Y at rest, from the hard points); a perfectly held knuckle would give
    # -Ktr e_y 0.1 mm. The knuckle yields a little in series with the tie rod, which can only lower
    # the force: asserted within 0.9-1.0 of it.
    held = -TABLE_4_2["Ktr"] * abs(rest_geometry(SuspensionModel(TABLE_4_2)).tie_rod_direction[1]) * 1e-4
    assert 0.9 < res["F_tierod"][-1] / held < 1.0
    assert res["F_rack"][-1] < 0.0
    assert res["F_rack"][-1] == pytest.approx(res["F_tierod"][-1], rel=0.01)  # tie rod nearly along Y


def test_fmu_rejects_an_invalid_parameter_naming_it(fmu):
    # Initialization logs the error and every step is refused (see fmus/common/slave.py).
    with open_fmu(fmu) as f:
        f.initialize(0.0, 1.0, {"Klca": -1.0}, check=False)
        with pytest.raises(FMICallException, match="discard"):
            f.fmu.doStep(0.0, 1e-3)
        assert any("Klca" in m and ">= 0.4975 N/m" in m for m in f.log), list(f.log)
