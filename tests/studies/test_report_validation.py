"""The report's side-by-side tables and acceptance items on summaries with known values."""

from __future__ import annotations

import math

import pytest

from nibble.nvh import NibbleSummary
from nibble.report import validation
from nibble.studies import cases


def _summary(sw: float, tie_rod: float, growth: float = 1.0, residual: float = 0.0) -> NibbleSummary:
    return NibbleSummary(13.0, sw, 0.07, tie_rod, 3e-5, 90.0, 85.0, (2.5, 5.0), growth, residual)


def test_rms_ln_is_the_relative_misfit_over_the_speeds():
    assert validation.rms_ln([2.0, 0.5], [1.0, 1.0]) == pytest.approx(math.log(2.0))
    assert validation.rms_ln(cases.THESIS_MODEL_SW_ACC, cases.MEASURED_SW_ACC) == pytest.approx(
        0.68, abs=0.01
    )


def test_speed_acceptance_marks_each_item_met_or_missed(tmp_path):
    summaries = {
        # the thesis set: inside Fig. 7.2's bands (250-500, 500-1000, 1000-1500, 500-1000) at 65, 75
        # and 80 mph, above at 70, peak at 75
        "Thesis": [_summary(*p) for p in ((400.0, 12.0), (1200.0, 31.0), (1300.0, 21.0), (900.0, 19.0))],
        # f150: on the measured SW; tie rod a third of Fig. 7.5's upper ticks: 6.7 / 13.3 / 13.3 / 13.3
        # lbf, outside every band (10-20, 20-40); SW per lbf 500 / 13.3 = 37.5 at 70 mph
        "F150": [_summary(sw, tr / 3) for sw, tr in zip(cases.MEASURED_SW_ACC, cases.MEASURED_TIE_ROD_LBF,
                                                         strict=True)],
    }  # fmt: skip
    text, items = validation.speed_section(validation.speed_results(summaries), tmp_path)
    result = {name: ok for name, ok, _ in items}
    shown = {name: value for name, _, value in items}
    assert result["thesis set, 28 g: SW inside Fig. 7.2's bands at >= 3 of 4 speeds"]
    assert shown["thesis set, 28 g: SW inside Fig. 7.2's bands at >= 3 of 4 speeds"].startswith("3 of 4")
    assert result["thesis set, 28 g: SW peak at 75 mph"]
    assert result["f150: RMS ln SW <= 0.25"] and result["f150: SW rises with speed over 65-80 mph"]
    assert not result["f150: tie rod (held out) inside Fig. 7.5's bands at >= 3 of 4 speeds"]
    assert not result["f150: SW per lbf of tie rod <= 25 deg/s2/lbf at 70 and 75 mph"]
    assert shown["f150: SW per lbf of tie rod <= 25 deg/s2/lbf at 70 and 75 mph"] == "37.5 / 41.2"
    assert (tmp_path / "fig7_1_sw_acc_vs_speed.png").exists()
    assert (tmp_path / "fig7_5_tie_rod_vs_speed.png").exists()
    assert "| 65 | 300 (-400..300) | 250-500 | 400 | 300 | 10-20 | 12.0 | 6.7 | 45.0 |" in text


def test_the_f150_tie_rod_in_its_bands_meets_the_tie_rod_items(tmp_path):
    f150 = [_summary(sw, tr) for sw, tr in zip(cases.MEASURED_SW_ACC, (15.0, 25.0, 30.0, 35.0), strict=True)]
    summaries = {"Thesis": f150, "F150": f150}
    _, items = validation.speed_section(validation.speed_results(summaries), tmp_path)
    result = {name: ok for name, ok, _ in items}
    assert result["f150: tie rod (held out) inside Fig. 7.5's bands at >= 3 of 4 speeds"]
    assert result["f150: SW per lbf of tie rod <= 25 deg/s2/lbf at 70 and 75 mph"]  # 20.0, 18.3


def test_the_leave_one_speed_out_item_needs_every_prediction_within_its_limit():
    record = {"leave_one_speed_out": [{"ln_error": e} for e in (-0.1, 0.2, 0.1, -0.24)]}
    ((_, ok, shown),) = validation.identification_acceptance(record)
    assert ok and shown == "-0.100 / +0.200 / +0.100 / -0.240"
    record["leave_one_speed_out"][1]["ln_error"] = 0.26
    assert not validation.identification_acceptance(record)[0][1]
    assert not validation.identification_acceptance(None)[0][1]  # not run: not met


def test_the_30g_tie_rod_is_accepted_inside_fig_6_6s_range_only():
    inside, below = _summary(800.0, 10.05), _summary(800.0, 9.95)
    for thesis, expected in ((inside, True), (below, False)):
        _, items = validation.integrated_section({"Thesis": thesis, "F150": thesis}, [])
        result = {name: ok for name, ok, _ in items}
        assert result["thesis set, 30 g / 70 mph, tie-rod force [lbf] within 10-15"] is expected
        assert result["thesis set, 30 g / 70 mph, SW acceleration [deg/s2] within +-35 %"]  # 800 = 800


def test_an_unstable_run_is_reported_as_such_and_fails_its_items(tmp_path):
    unstable = _summary(900.0, 20.0, growth=3.0, residual=400.0)
    assert not unstable.stable
    text, items = validation.integrated_section({"Thesis": unstable, "F150": _summary(450.0, 9.0)}, [])
    assert "unstable/failed" in text
    assert not any(ok for _, ok, _ in items)


def test_crossing_acceptance_window():
    assert validation.crossing_acceptance(68.5)[1]
    assert not validation.crossing_acceptance(71.0)[1]
    assert not validation.crossing_acceptance(None)[1]


def test_a_study_record_of_an_older_format_is_named_not_fatal(tmp_path):
    """The report's own runs are done when it reads the studies' records: one it cannot read is a
    line saying which command writes it again."""
    from nibble.report import study_sections

    (tmp_path / "calibration").mkdir()
    (tmp_path / "calibration" / "calibration.json").write_text('{"factors_before": [1.0]}')
    (tmp_path / "sweep").mkdir()
    (tmp_path / "sweep" / "sweep.json").write_text("{not json")
    text = "\n".join(study_sections(tmp_path))
    assert "`calibration/calibration.json` cannot be read by this version" in text
    assert "`nibble calibrate` writes it again" in text
    assert "`sweep/sweep.json` cannot be read" in text and "`nibble sweep` writes it again" in text
