"""The report's 4 ms section: each outcome of a run at the thesis's step is classified as the
user would meet it (a stop or a flag is loud; a complete run far off the default step is silent;
a run within the band runs, flagged or not)."""

from __future__ import annotations

import dataclasses

from nibble.nvh import NibbleSummary
from nibble.report import thesis_step
from nibble.studies.cases import Case

REFERENCE = NibbleSummary(13.0, 551.0, 0.08, 10.0, 3e-5, 91.0, 77.0, (2.5, 5.0))


def _record(status: str, scale: float = 1.0, message: str = "", **changes: float) -> dict:
    summary = dataclasses.replace(
        REFERENCE,
        sw_acc_deg_s2=scale * REFERENCE.sw_acc_deg_s2,
        tie_rod_force_lbf=scale * REFERENCE.tie_rod_force_lbf,
        **changes,
    )
    return {"status": status, "message": message, "summary": summary.as_dict()}


def test_a_stopped_run_says_why():
    kind, why = thesis_step.verdict({"status": "diverged", "message": "tire.Fx_hub grew"}, REFERENCE)
    assert kind == "stops" and "tire.Fx_hub grew" in why


def test_a_run_flagged_inaccurate_far_off_is_flagged_not_silent():
    kind, why = thesis_step.verdict(_record("inaccurate", 0.2, "coupling error 16 %"), REFERENCE)
    assert kind == "flagged" and "coupling error 16 %" in why and "0.20x" in why


def test_a_run_flagged_inaccurate_within_the_band_runs_and_keeps_the_flag():
    kind, why = thesis_step.verdict(_record("inaccurate", 1.1, "coupling error 16 %"), REFERENCE)
    assert kind == "runs, flagged inaccurate" and "coupling error 16 %" in why


def test_a_complete_run_outside_the_band_is_silent_and_names_the_signal():
    kind, why = thesis_step.verdict(_record("complete", fz_hub_n=1.8 * REFERENCE.fz_hub_n), REFERENCE)
    assert kind == "silent" and "fz_hub_n 1.80x" in why
    assert thesis_step.verdict(_record("complete", 1.4), REFERENCE)[0] == "silent"


def test_a_complete_unstable_run_is_silent():
    unstable = _record("complete", growth=3.0, residual_deg_s2=400.0)
    assert thesis_step.verdict(unstable, REFERENCE)[0] == "silent"


def test_a_complete_run_inside_the_band_runs():
    assert thesis_step.verdict(_record("complete", 1.3), REFERENCE)[0] == "runs"


class _Runner:
    """Stands for the report's Runner: every case at 4 ms, one record per scheme."""

    def __init__(self, records: list[dict]) -> None:
        self._records = records
        self.cases: list[Case] = []

    def case(self, parameter_set: str, speed_mph: float, imbalance_g: float) -> Case:
        return Case(speed_mph, imbalance_g, 5.0, 5e-4, parameter_set=parameter_set, imbalance_parameter="m")

    def records(self, cases: list[Case], description: str) -> list[dict]:
        self.cases = cases
        return self._records


def test_section_items_follow_the_outcomes():
    stop = {"status": "diverged", "message": "grew"}
    flagged = _record("inaccurate", 1.1, "coupling error 16 %")
    runner = _Runner([flagged, stop, _record("complete", 1.1), stop, _record("complete", 2.0)])
    text, items = thesis_step.thesis_step_section(runner, REFERENCE)
    assert all(c.step == thesis_step.THESIS_STEP_S for c in runner.cases)
    assert dict(runner.cases[3].extra) == {"tire.hub_inputs_at_step_end": False}
    assert dict(runner.cases[4].extra)["tire.hub_held_over_step"] is True
    (no_silent, silent_value), (runs, runs_value) = [(ok, value) for _, ok, value in items]
    assert not no_silent and "hub held" in silent_value
    assert runs and runs_value.startswith("Gauss-Seidel (the set: hub inputs read as the step's end)")
    assert "(runs, flagged inaccurate), iterative (runs)" in runs_value
    assert "| iterative | runs |" in text

    _, items = thesis_step.thesis_step_section(_Runner([stop] * 5), REFERENCE)
    assert [ok for _, ok, _ in items] == [True, False]


def test_without_a_default_step_run_both_items_are_missed_and_no_table_is_drawn():
    text, items = thesis_step.thesis_step_section(_Runner([{"status": "diverged"}] * 5), None)
    assert [ok for _, ok, _ in items] == [False, False]
    assert "nothing to compare with" in text and "| scheme |" not in text
