"""The closed-form check of the held-out tie-rod target against the truck's own column (eq. 5.6,
Table 5.1): the one-degree-of-freedom column's response against hand values."""

from __future__ import annotations

import math

import pytest

from nibble.defaults import lbf
from nibble.report import consistency as check

COLUMN = check.declared_column()


def test_the_column_is_the_units_declaration():
    assert (COLUMN.isw, COLUMN.r_p, COLUMN.fn_zero_force) == (0.06, 7.856e-3, 21.286)
    assert COLUMN.fn_softening * lbf == pytest.approx(0.0281)
    assert [f / lbf for f in COLUMN.fn_force_range] == pytest.approx([5.0, 30.0])


def test_mass_line_is_the_pinion_torque_on_the_wheel_inertia():
    # 1 lbf on 7.856 mm is 0.03494 N.m; on 0.06 kg.m2 that is 0.5824 rad/s2 = 33.37 deg/s2
    assert check.mass_line(COLUMN) == pytest.approx(33.37, abs=0.01)
    # an assist of boost ratio 2 leaves the pinion a third of the rack force
    assert check.mass_line(COLUMN, 2.0) == pytest.approx(33.37 / 3.0, abs=0.01)


def test_one_degree_of_freedom_response_below_at_and_above_resonance():
    line = check.mass_line(COLUMN)
    assert check.column_response(COLUMN, 5.0, 10.0) == pytest.approx(line * 0.25 / 0.75)
    assert check.column_response(COLUMN, 10.0, 10.0) == math.inf
    assert check.column_response(COLUMN, 1e4, 10.0) == pytest.approx(line, rel=1e-5)
    # above resonance, no damping ratio up to 0.5 takes it below the mass line
    for r in (1.05, 1.5, 2.0, 5.0):
        for zeta in (0.0, 0.1, 0.3, 0.5):
            assert check.column_response(COLUMN, 10.0 * r, 10.0, zeta) >= line * (1 - 1e-12)
    assert check.column_response(COLUMN, 11.0, 10.0, 0.8) < line  # heavier damping can


def test_eq56_is_evaluated_inside_its_fitted_range():
    assert check.eq56_resonance_hz(COLUMN, 15.0) == pytest.approx(21.286 * math.exp(-0.0281 * 15.0))
    assert check.eq56_resonance_hz(COLUMN, 40.0) == check.eq56_resonance_hz(COLUMN, 30.0)
    assert check.eq56_resonance_hz(COLUMN, 1.0) == check.eq56_resonance_hz(COLUMN, 5.0)


def test_the_road_data_need_an_assist_share_at_70_to_80_mph():
    text = "\n".join(check.consistency_lines([293.0, 445.0, 575.0, 720.0], [7.6, 9.2, 11.4, 14.6], 2.3))
    assert "| 65 | 15.0 | 12.11 | 12.13 | resonant | - | 38.6 |" in text  # 65 mph: on the resonance
    assert "below the wheel order (70, 75, 80 mph)" in text
    # 33.37 / 12.5 - 1 = 1.67 at 70 mph (500 / 40), 33.37 / 17.5 - 1 = 0.91 at 80 mph (700 / 40)
    assert "| 70 | 12.5 |" in text and "| 1.67 | 48.4 |" in text
    assert "the road data give 12.5-17.5" in text and "N = 0.91-1.67" in text
    assert "is N = 2.30" in text
