"""The truck's own tests reproduced on the units: the shaker (eq. 5.6) and the K&C rig (Fig. 5.10).

The f150 set's column and tie rod must pass both, the acceptance of the set's identification
(nibble/studies/identification.py); the test machinery itself is checked against closed forms.
"""

from __future__ import annotations

import math

import pytest

from fmus.steering.parameters import PARAMETERS as STEERING
from fmus.suspension.equations import SuspensionModel
from nibble import parameter_sets
from nibble.defaults import DIST
from nibble.studies import identification, kc
from nibble.studies.column import Shaker, ShakerCurve, ShakerPoint, eq56_hz
from nibble.studies.steering import TABLE_5_1

pytestmark = pytest.mark.slow


def _f150(component: str) -> dict:
    return {
        k.split(".", 1)[1]: s.value for k, s in parameter_sets.F150.items() if k.startswith(component + ".")
    }


@pytest.fixture(scope="module")
def shaker():
    fmu = DIST / "native" / "Steering.fmu"
    assert fmu.exists(), "run nibble build: the native Steering FMU is missing"
    with Shaker(fmu, workers=2) as rig:
        yield rig


def test_the_shaker_finds_a_linear_columns_resonance(shaker):
    """With both frictions stuck (break-aways far above any load) the column is linear; its
    steering-wheel mode is sqrt(k / I) of the wheel on Kmesh2 + Kb2 in parallel with the torsion bar
    to a pinion the rack holds almost still: (1/2 pi) sqrt((Kmesh2 + Kb2 + Ktbar - Ktbar^2 / (Ktbar +
    r_p^2 k_rack)) / Isw) with k_rack the housing path; here checked at 451 N.m/rad against the
    13.83 Hz of the same model's linearisation (Table 5.1 values, the design's linear check)."""
    linear = {
        "friction_model": 1,
        "Kmesh2": 451.0,
        "fsc": 1e3,
        "fr": 1e6,
        "r_p": 7.23e-3,
        "Cd": 30.0,
        "Cb2": 0.64,
        "B": 0.0,  # the formula's column has no assist
        "assist_time_constant": 0.0,
    }
    curve = shaker.curve(linear, forces_lbf=(5.0, 20.0))
    for point in curve.points:  # linear: the same peak at every force, within the 0.2 Hz grid's interpolation
        assert point.model_hz == pytest.approx(13.83, abs=0.1)
        assert not point.at_grid_edge


def test_the_thesis_column_follows_eq56_on_the_shaker(shaker):
    """The thesis's column element (friction_model 0) sets its stiffness from eq. 5.6 itself: the
    shaker, which reads the peak of the steering-wheel angle on a 0.2 Hz grid, must find eq. 5.6
    within 3 % (it finds the element -0.4 to +2.6 % off over 5-30 lbf; the element's own frequency is
    held to 1 % by the velocity-peak test in tests/steering/test_steering_eq_5_6.py)."""
    # the shaker's force has no static part: eq. 5.6 reads its amplitude (the bias is the road's)
    thesis = {**TABLE_5_1, "friction_model": 0}
    curve = shaker.curve(thesis, forces_lbf=(5.0, 15.0, 30.0))
    for point in curve.points:
        assert point.model_hz == pytest.approx(eq56_hz(point.force_lbf), rel=0.03)


def test_the_f150_column_with_its_assist_follows_eq56(shaker):
    """Held-out check of the f150 steering: its shaker resonance over 5-30 lbf within RMS ln 0.2
    of eq. 5.6 (the column was identified on it, so this guards the set as shipped)."""
    curve = shaker.curve(_f150("steering"))
    assert curve.rms_ln <= 0.2, [(p.force_lbf, p.model_hz, p.eq56_hz) for p in curve.points]
    assert not any(p.at_grid_edge for p in curve.points)


def test_kc_rack_compliance_is_the_locked_columns():
    """With the steering wheel locked, a held rack force winds the torsion bar against the pinion
    (Ktbar / r_p^2) and, with the assist, against B / r_p more; the rack-housing friction adds its
    stuck spring Kmesh in series with the housing bushing Kh, until it slips at fr. Below fr / 2
    (the friction's elastic limit) the compliance is the inverse of their sum."""
    p = {q.name: q.default for q in STEERING}
    force = 0.2 * p["fr"]  # inside the friction's elastic range
    for boost in (0.0, 2.0):
        b = boost * p["Ktbar"] / p["r_p"]
        stiffness = p["Ktbar"] / p["r_p"] ** 2 + b / p["r_p"] + 1.0 / (1.0 / p["Kmesh"] + 1.0 / p["Kh"])
        assert kc.rack_compliance({"B": b}, force) == pytest.approx(1.0 / stiffness, rel=2e-3)


def test_kc_compliance_adds_the_rack_in_series_with_the_tie_rod():
    """The toe per aligning moment is the rack-held knuckle's compliance plus the rack's yield
    through the tie rod; both wheels loaded put twice the rack force on the rack, so the rack's
    share doubles (the rack-housing friction slides in both cases: within 5 %)."""
    suspension = SuspensionModel({})
    moment = kc.MOMENT_NM
    held = math.degrees(kc._corner(suspension, moment, 0.0)[0] - kc._corner(suspension, -moment, 0.0)[0]) / (
        2 * moment
    )
    steering = {"B": 2.0 * 108.28 / 0.007856}
    one = kc.toe_compliance({}, steering, wheels=1).deg_per_nm - held
    two = kc.toe_compliance({}, steering, wheels=2).deg_per_nm - held
    assert one > 0.0
    assert two == pytest.approx(2.0 * one, rel=0.05)


def test_the_f150_tie_rod_meets_the_kc_compliance():
    """Held-out check: Fig. 5.10's -0.0031 deg/N.m within +-20 %, power on, both wheels loaded."""
    c = kc.toe_compliance(_f150("suspension"), _f150("steering"))
    assert 0.8 <= c.ratio <= 1.2, c


def test_an_assist_parameterised_by_its_boost_ratio():
    """B = N Ktbar / r_p: the assist carries N times the pinion's share of a quasi-static rack force."""
    assist = identification.Assist(2.0, 0.005)
    values = assist.parameters({"Ktbar": 108.28, "r_p": 0.007856})
    assert values == {"B": pytest.approx(2.0 * 108.28 / 0.007856), "assist_time_constant": 0.005}


def test_a_bound_names_a_value_that_ends_on_it():
    bound = identification.Bound("x", 1.0, 3.0, "test")
    assert bound.on_bound(1.0) and bound.on_bound(3.0) and not bound.on_bound(2.0)


def test_the_road_fit_recovers_a_boost_ratio_it_was_given(shaker, monkeypatch):
    """The road fit is a fit that can fail: made-up road targets computed at N = 1.7 (a value off
    the scan's grid) with the column held, the fit must find 1.7 again (within the spline's
    interpolation, 3 %) and reproduce the targets; targets it cannot reach end on a bound."""
    on_eq56 = ShakerPoint(10.0, eq56_hz(10.0), eq56_hz(10.0), 1.0, False)
    column = identification.IdentifiedColumn({"Kmesh2": 742.7, "fsc": 0.2938}, ShakerCurve({}, (on_eq56,)), 0)

    class HeldColumn(identification.SteeringIdentification):
        def column(self, assist):
            return column

    steering = identification.f150_steering({p.name: p.default for p in STEERING})
    steps = HeldColumn(shaker, steering, 0.4)
    truth = identification.Assist(1.7)
    targets = steps.road_sw(truth)
    monkeypatch.setattr(
        identification, "measured_sw", lambda speeds: [targets[0:4][i] for i in range(len(speeds))]
    )
    ratio = steps.fit(ratios=(1.0, 1.5, 2.0, 3.0))
    assert ratio == pytest.approx(1.7, rel=0.03)
    fitted = steps.result(ratio)
    assert fitted.rms_ln < 0.02 and not fitted.on_bound
    monkeypatch.setattr(identification, "measured_sw", lambda speeds: [1e6] * len(speeds))
    assert identification.BOOST_RATIO.on_bound(steps.fit(ratios=(1.0, 1.5, 2.0, 3.0)))
