"""Suspension unit acceptance on the plain model class."""

import math

import numpy as np
import pytest
from suspension_statics import rest_geometry, tie_rod_force_for_a_wheel_centre_force

from fmus.common.errors import InvalidValueError
from fmus.suspension import generated as gen
from fmus.suspension.equations import PSI
from nibble.studies.suspension import (
    frequency_response,
    linearize,
    modes,
    quasi_static_tierod,
    table_model,
)


@pytest.fixture(scope="module")
def model():
    return table_model()


@pytest.fixture(scope="module")
def locked():
    return table_model({"lock_toe": True})


def _run(m, inputs, duration, dt=1e-3):
    u = m.default_inputs()
    x = m.initial_state(0.0, u)
    rows = []
    for i in range(round(duration / dt)):
        u.update(inputs(i * dt))
        x = m.step(i * dt, x, u, dt)
        rows.append(m.outputs((i + 1) * dt, x, u))
    return {k: np.array([r[k] for r in rows]) for k in rows[0]}, x


# 1. design configuration ----------------------------------------------------------------------


def test_design_configuration_matches_the_thesis_angles(model):
    q = model.q_design
    assert q[2] == 0.0 and q[1] == 0.0 and q[3] == 0.0 and q[PSI] == 0.0
    assert math.degrees(q[0]) == pytest.approx(9.28, abs=0.05)
    assert math.degrees(q[4]) == pytest.approx(14.76, abs=0.05)
    assert math.degrees(q[5]) == pytest.approx(-6.41, abs=0.05)
    assert model.tr_design_length == pytest.approx(0.3478, abs=1e-4)
    c, _ = gen.constraint_position(q, model._P)
    assert np.max(np.abs(c)) < 1e-14


def test_static_equilibrium_needs_the_thesis_tie_rod_free_length(model):
    """The static kingpin moment of the wheel load makes the free length come out as Table 4.2's 348.2 mm."""
    assert model.tr_preload < -200.0  # compression: the vertical load steers the wheel right
    assert model.tr_free == pytest.approx(0.3482, abs=1e-4)
    # spring: ~0.634 m of spring per m of wheel travel -> ~9 kN (wheel load minus unsprung weight)
    spring_force = model.p.Ksp * (model.spring_free - model.spring_design_length)
    assert 8500.0 < spring_force < 10500.0


def test_initial_state_is_consistent_and_at_rest(model):
    u = model.default_inputs()
    assert u["Fz_hub"] == model.p.Fz_static
    x = model.initial_state(0.0, u)
    assert np.max(np.abs(model.derivatives(0.0, x, u))) < 1e-9
    out = model.outputs(0.0, x, u)
    for name in ("x_hub", "z_hub", "vx_hub", "vz_hub", "toe", "toe_rate", "F_tierod", "F_rack"):
        assert abs(out[name]) < 1e-9, name
    assert out["constraint_residual"] < 1e-14


# 2. static inputs stay at rest ----------------------------------------------------------------


def test_static_inputs_stay_at_rest_for_two_seconds(model):
    out, _ = _run(model, lambda t: {}, 2.0)
    assert np.max(np.abs(out["x_hub"])) < 1e-7
    assert np.max(np.abs(out["z_hub"])) < 1e-7
    assert np.max(np.abs(out["F_tierod"])) < 0.5


# 3. constraint residual under 200 N sines -----------------------------------------------------


@pytest.mark.slow
def test_constraint_residual_stays_below_1e_9_under_200_N_sines(model):
    def inputs(t):
        return {
            "Fx_hub": 200.0 * math.sin(2 * math.pi * 14.0 * t),
            "Fz_hub": model.p.Fz_static + 200.0 * math.sin(2 * math.pi * 9.0 * t),
        }

    out, _ = _run(model, inputs, 5.0)
    assert np.max(out["constraint_residual"]) <= 1e-9
    # and the excitation really moved the corner
    assert np.ptp(out["z_hub"]) > 5e-4
    assert np.ptp(out["F_tierod"]) > 100.0


# 4. modes -------------------------------------------------------------------------------------


def test_modes_vertical_fore_aft_and_toe(model):
    found = modes(model)
    vertical = [m for m in found if m["label"].startswith("wheel vertical")]
    assert len(vertical) == 1 and 1.5 < vertical[0]["frequency_hz"] < 4.0
    # fore-aft (bushing) modes: overdamped or damped beyond a resonance peak (zeta > 1/sqrt 2)
    fore_aft = [m for m in found if m["label"].startswith("fore-aft")]
    assert all(m["damping_ratio"] > 0.75 for m in fore_aft)
    toe = [m for m in found if m["label"].startswith("toe")]
    assert len(toe) == 1 and 13.0 < toe[0]["frequency_hz"] < 17.0


# 5. toe matters, T1H dominates ----------------------------------------------------------------


def test_quasi_static_tie_rod_force_matches_the_geometry_cross_check(model):
    """100 N at the wheel centre, rack held: the unit's static solution against the moment balance
    about the steering axis from the hard points (suspension_statics.py). Fx to 1 %; Fz, whose
    moment about the axis is small, to 10 % (the bushings' compliance is in the unit, not in the
    rigid-link balance)."""
    for m in (model, table_model({"Fz_static": 0.0})):
        geometry = rest_geometry(m)
        fx = tie_rod_force_for_a_wheel_centre_force(geometry, np.array([100.0, 0.0, 0.0]))
        fz = tie_rod_force_for_a_wheel_centre_force(geometry, np.array([0.0, 0.0, 100.0]))
        assert quasi_static_tierod(m, "Fx_hub", 100.0) == pytest.approx(fx, rel=0.01)
        assert quasi_static_tierod(m, "Fz_hub", 100.0) == pytest.approx(fz, rel=0.1)


def test_quasi_static_limit_of_the_dynamics_is_the_static_solution(model):
    lin = linearize(model)
    h = frequency_response(lin, np.array([0.01]), "Fx_hub", "F_tierod")[0]
    assert h.real * 100.0 == pytest.approx(quasi_static_tierod(model, "Fx_hub", 100.0), rel=1e-3)


@pytest.mark.slow
def test_tie_rod_force_at_14_Hz_toe_free_against_locked_and_Fx_against_Fz(model, locked):
    f = np.array([14.0])
    lin_free, lin_locked = linearize(model), linearize(locked)
    free_fx = abs(frequency_response(lin_free, f, "Fx_hub", "F_tierod")[0]) * 100.0
    free_fz = abs(frequency_response(lin_free, f, "Fz_hub", "F_tierod")[0]) * 100.0
    locked_fx = abs(frequency_response(lin_locked, f, "Fx_hub", "F_tierod")[0]) * 100.0
    assert free_fx / locked_fx >= 10.0
    assert free_fx / free_fz >= 5.0
    # the time-domain integration at 1 ms reproduces the linear FRF near the toe resonance
    out, _ = _run(model, lambda t: {"Fx_hub": 100.0 * math.sin(2 * math.pi * 14.0 * t)}, 4.0)
    steady = out["F_tierod"][-1000:]
    assert np.ptp(steady) / 2 == pytest.approx(free_fx, rel=0.02)


# 6. signs -------------------------------------------------------------------------------------


def test_rack_outboard_against_a_held_knuckle_compresses_the_tie_rod(locked):
    m = locked
    u = m.default_inputs()
    u["y_rack"] = 1e-4
    q = m.static_equilibrium(u)
    x = np.concatenate([q, np.zeros(7)])
    out = m.outputs(0.0, x, u)
    assert out["F_tierod"] < 0.0
    assert out["F_rack"] < 0.0
    r_tr = gen.points(q, np.zeros(7), m._P)[4]
    length = np.linalg.norm(r_tr - (m._TR + np.array([0.0, u["y_rack"], 0.0])))
    assert out["F_tierod"] == pytest.approx(m.p.Ktr * (length - m.tr_design_length), rel=1e-9)
    direction_y = (r_tr - m._TR)[1] / length
    assert out["F_rack"] == pytest.approx(out["F_tierod"] * direction_y, rel=1e-3)
    assert out["F_tierod"] == pytest.approx(-m.p.Ktr * 1e-4 * direction_y, rel=0.05)


def test_rack_outboard_steers_a_free_knuckle_left(model):
    u = model.default_inputs()
    u["y_rack"] = 1e-4
    q = model.static_equilibrium(u)
    out = model.outputs(0.0, np.concatenate([q, np.zeros(7)]), u)
    assert out["toe"] > 0.0  # the steering arm is ahead of the kingpin: pushing it out steers left
    assert abs(out["F_tierod"]) < 2.0


def test_hub_force_directions(model):
    for name, delta, key in (("Fx_hub", 100.0, "x_hub"), ("Fz_hub", 100.0, "z_hub")):
        u = model.default_inputs()
        u[name] += delta
        q = model.static_equilibrium(u)
        assert model.outputs(0.0, np.concatenate([q, np.zeros(7)]), u)[key] > 0.0
    # lateral road force: acting behind the kingpin (caster trail) it steers the wheel right
    u = model.default_inputs()
    u["Fy_contact"] = 100.0
    q = model.static_equilibrium(u)
    assert model.outputs(0.0, np.concatenate([q, np.zeros(7)]), u)["toe"] < 0.0


def test_lock_toe_holds_psi(locked):
    out, x = _run(locked, lambda t: {"Fx_hub": 200.0 * math.sin(2 * math.pi * 14.0 * t)}, 0.3)
    assert x[PSI] == pytest.approx(locked.q_design[PSI], abs=1e-13)
    assert abs(x[7 + PSI]) < 1e-12
    assert np.max(out["constraint_residual"]) < 1e-9


def test_hub_acceleration_output_is_the_derivative_of_the_velocity(model):
    dt = 1e-3
    out, _ = _run(
        model, lambda t: {"Fz_hub": model.p.Fz_static + 200.0 * math.sin(2 * math.pi * 5.0 * t)}, 0.4
    )
    for v, a in (("vz_hub", "az_hub"), ("vx_hub", "ax_hub")):
        fd = np.gradient(out[v], dt)
        assert np.max(np.abs(fd[50:-50] - out[a][50:-50])) < 0.02 * np.max(np.abs(out[a]))
    fd = np.gradient(out["z_hub"], dt)
    assert np.max(np.abs(fd[50:-50] - out["vz_hub"][50:-50])) < 0.01 * np.max(np.abs(out["vz_hub"]))


def test_results_do_not_depend_on_the_communication_step(model):
    """Constant inputs: 1 ms and 4 ms communication steps use the same 1 ms substeps."""

    def inputs(t):
        return {"Fx_hub": 150.0, "Fz_hub": model.p.Fz_static - 300.0, "y_rack": 2e-4}

    fine, _ = _run(model, inputs, 0.2, dt=1e-3)
    coarse, _ = _run(model, inputs, 0.2, dt=4e-3)
    for name in ("x_hub", "z_hub", "toe", "F_tierod"):
        np.testing.assert_allclose(coarse[name], fine[name][3::4], rtol=1e-7, atol=1e-12)


# 7. invalid values ----------------------------------------------------------------------------


@pytest.mark.parametrize(
    "name, value", [("Ksp", 0.0), ("M_SP", -1.0), ("Ktr", float("nan")), ("M_ring", 60.0), ("It", 0.05)]
)
def test_invalid_parameters_raise_naming_the_variable(name, value):
    with pytest.raises(InvalidValueError, match=name):
        table_model({name: value})


@pytest.mark.parametrize("name", ["Fx_hub", "Fz_hub", "Fy_contact", "y_rack", "vy_rack"])
@pytest.mark.parametrize("bad", [float("nan"), float("inf")])
def test_non_finite_inputs_raise_naming_the_input(model, name, bad):
    u = model.default_inputs()
    x = model.initial_state(0.0, u)
    u[name] = bad
    with pytest.raises(InvalidValueError, match=name):
        model.step(0.0, x, u, 1e-3)


def test_rack_beyond_its_travel_is_rejected(model):
    u = model.default_inputs()
    u["y_rack"] = 0.2
    with pytest.raises(InvalidValueError, match="y_rack"):
        model.step(0.0, model.initial_state(0.0, u), u, 1e-3)


# large motion and the printed free lengths ---------------------------------------------------


def test_a_30_mm_rack_stroke_steers_left_and_stays_on_the_constraints(model):
    def inputs(t):
        s = 0.5 - 0.5 * math.cos(math.pi * min(t, 1.0))
        return {"y_rack": 0.03 * s, "vy_rack": 0.015 * math.pi * math.sin(math.pi * min(t, 1.0))}

    out, x = _run(model, inputs, 1.5)
    assert np.max(out["constraint_residual"]) < 1e-9
    u = model.default_inputs()
    u.update(inputs(1.5))
    static = model.outputs(0.0, np.concatenate([model.static_equilibrium(u, x[:7]), np.zeros(7)]), u)
    assert out["toe"][-1] == pytest.approx(static["toe"], rel=0.02)
    assert math.degrees(out["toe"][-1]) > 8.0  # ~0.2 rad of steer per 30 mm of rack: steering left


def test_printed_free_lengths_give_their_own_equilibrium_with_the_full_tie_rod_force():
    m = table_model({"free_lengths_as_given": True})
    u = m.default_inputs()
    x = m.initial_state(0.0, u)
    assert np.max(np.abs(m.derivatives(0.0, x, u))) < 1e-9
    out = m.outputs(0.0, x, u)
    assert out["alpha_lca"] != pytest.approx(0.0, abs=1e-3)  # 0.737 m spring: not the design ride height
    r_tr = gen.points(x[:7], np.zeros(7), m._P)[4]
    length = np.linalg.norm(r_tr - m._TR)
    assert out["F_tierod"] == pytest.approx(m.p.Ktr * (length - m.p.tr_length), rel=1e-9)
    assert out["F_tierod"] < -100.0
    out2, _ = _run(m, lambda t: {}, 0.3)
    assert np.max(np.abs(out2["z_hub"])) < 1e-8
