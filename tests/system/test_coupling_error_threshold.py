"""The coupling-error threshold of the master's energy monitor (5 %) pinned by two runs of the front
corner (native FMUs, its default parameter set), one on each side of it.

The estimated coupling error of constant hold is first order in the step (the monitor's own
figures, master/monitor.py: 2.2 / 4.3 / 8.5 % at 0.5 / 1 / 2 ms on the f150 corner at 28 g and
75 mph). A run at 1 ms measures the error per step; from it the test picks the steps whose
errors are predicted at 3.5 % and 7.5 % (the corner may change, the first order does not): the
first must be complete and the second inaccurate, naming the 5 % limit, so a threshold halved
fails the first and one doubled (10 %) the second.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from master.simulation import run

DURATION = 1.0  # s: the judged second half holds 7 periods of the 15 Hz wheel order
#: Steps [s] that divide DURATION into a whole number of steps.
STEPS = (2.5e-4, 4e-4, 5e-4, 6.25e-4, 8e-4, 1e-3, 1.25e-3, 1.6e-3, 2e-3, 2.5e-3, 3.125e-3, 4e-3)


@pytest.fixture(scope="module")
def native_system(built_dist: Path) -> Path:
    path = built_dist / "FrontCorner-native.ssp"
    if not path.exists():
        pytest.skip("dist/FrontCorner-native.ssp missing: nibble build with a C compiler")
    return path


def _run(system: Path, step: float):
    return run(system, stop_time=DURATION, step=step, record=[])


@pytest.fixture(scope="module")
def runs(native_system: Path) -> dict[str, object]:
    reference = _run(native_system, 1e-3)
    per_step = reference.coupling_error / 1e-3

    def step_for(error: float) -> float:
        return min(STEPS, key=lambda h: abs(per_step * h - error))

    below, above = step_for(0.035), step_for(0.075)
    return {"reference": reference, "below": _run(native_system, below), "above": _run(native_system, above)}


def test_the_error_estimate_is_first_order_in_the_step(runs):
    for name in ("below", "above"):
        ratio = runs[name].coupling_error / runs["reference"].coupling_error
        assert ratio == pytest.approx(runs[name].step_size / 1e-3, rel=0.1), name
    # the two runs bracket the 5 % threshold and stay below twice it
    assert runs["below"].coupling_error < 0.05 < runs["above"].coupling_error < 0.10


def test_a_run_below_the_threshold_is_complete_and_one_above_it_inaccurate(runs):
    assert runs["below"].status == "complete", runs["below"].message
    assert runs["above"].status == "inaccurate"
    assert "(limit 5 %)" in runs["above"].message
