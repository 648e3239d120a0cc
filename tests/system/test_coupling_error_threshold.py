"""The coupling-error threshold of the master's energy monitor (5 %) pinned by two runs of the front
corner (native FMUs, its default parameter set: 28 g, 75 mph), one on each side of it.

The estimated coupling error of constant hold is first order in the step: the monitor's own
figures (master/monitor.py) are 4.3 % at 1 ms and 8.5 % at 2 ms. So the 1 ms run must be
complete and the 2 ms run inaccurate, naming the 5 % limit: a threshold halved fails the first,
one doubled (10 %) the second.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from master.simulation import run

DURATION = 1.0  # s: the judged second half holds 7 periods of the 15 Hz wheel order


@pytest.fixture(scope="module")
def native_system(built_dist: Path) -> Path:
    path = built_dist / "FrontCorner-native.ssp"
    if not path.exists():
        pytest.skip("dist/FrontCorner-native.ssp missing: nibble build with a C compiler")
    return path


@pytest.fixture(scope="module")
def runs(native_system: Path) -> dict[float, object]:
    return {step: run(native_system, stop_time=DURATION, step=step, record=[]) for step in (1e-3, 2e-3)}


def test_the_error_estimate_is_first_order_in_the_step(runs):
    fine, coarse = runs[1e-3].coupling_error, runs[2e-3].coupling_error
    assert coarse / fine == pytest.approx(2.0, rel=0.1)
    # the two runs bracket the 5 % threshold and stay below twice it
    assert fine < 0.05 < coarse < 0.10


def test_a_run_below_the_threshold_is_complete_and_one_above_it_inaccurate(runs):
    assert runs[1e-3].status == "complete", runs[1e-3].message
    assert runs[2e-3].status == "inaccurate"
    assert "(limit 5 %)" in runs[2e-3].message
