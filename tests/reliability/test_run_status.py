"""Class 3: a run is never reported complete when it is wrong. It ends ``complete`` (with the
estimated coupling error), ``inaccurate`` (with the reason and the figure) or ``diverged``, and
the CSV's status line, its JSON sidecar, the summary and the sweep table all say the same.

The monitor (master.monitor) compares, for each power bond, the energy each of its connections
carries as the source produced it and as the destination held it; hub and rack forces are
bounded from the static wheel load. Cases: the default step, coarse steps that used to pass as
complete (a 0.03 s step, the thesis's 4 ms), forces outside their physical range, a run
too short to judge, and a sweep."""

from __future__ import annotations

import csv
import re

import pytest
from reliability_support import csv_status, summary


def _coupling_error_printed(stdout: str) -> float:
    match = re.search(r"coupling error \(est\.\)\s+([0-9.]+) %", stdout)
    assert match, stdout
    return float(match.group(1)) / 100.0


def test_the_default_step_is_complete_and_says_its_coupling_error(nibble_main, tmp_path):
    out = tmp_path / "run.csv"
    done = nibble_main("run", "--duration", "0.2", "--out", out)
    assert done.returncode == 0, done.output
    assert "status                  complete" in done.stdout
    error = _coupling_error_printed(done.stdout)
    assert 0.0 < error < 0.05
    assert csv_status(out) == "complete"
    record = summary(tmp_path / "run.summary.json")
    assert record["status"] == "complete" and record["coupling_error"] == pytest.approx(error, abs=1e-4)
    assert summary(tmp_path / "run.csv.json")["coupling_error"] == pytest.approx(error, abs=1e-4)


@pytest.mark.parametrize("step", ["0.004", "0.01", "0.02"])
def test_a_coarse_step_is_inaccurate_with_the_reason_and_the_figure(nibble_main, tmp_path, step):
    """At 10 and 20 ms the old monitor judged nothing (fewer than 200 steps) and said complete,
    with tie-rod forces 35-50 % off."""
    out = tmp_path / "run.csv"
    done = nibble_main("run", "--step", step, "--duration", "0.3", "--out", out)
    assert done.returncode == 0, done.output
    error = _coupling_error_printed(done.stdout)
    assert error > 0.05
    assert "status                  inaccurate: estimated coupling error" in done.stdout
    assert "use a smaller communication step" in done.stdout
    assert csv_status(out).startswith("inaccurate: estimated coupling error")
    record = summary(tmp_path / "run.summary.json")
    assert record["status"] == "inaccurate" and record["coupling_error"] > 0.05
    assert f"{100 * record['coupling_error']:.1f} %" in record["reason"]


@pytest.mark.parametrize(
    "arguments",
    [
        ["--step", "0.03", "--duration", "0.6"],  # once 640 kN of hub force, "complete"
        ["--parameter-set", "thesis", "--step", "0.004", "--duration", "1.0"],  # the thesis's 4 ms
    ],
)
def test_a_run_that_goes_unstable_is_never_complete(nibble_main, tmp_path, arguments):
    out = tmp_path / "run.csv"
    done = nibble_main("run", *arguments, "--out", out)
    status = csv_status(out)
    assert not status.startswith("complete"), status
    if done.returncode == 1:
        assert status.startswith("diverged:") and "physical range" in status
        assert "the partial time series, marked diverged" in done.stderr
        assert not (tmp_path / "run.summary.json").exists()
    else:
        assert done.returncode == 0 and status.startswith("inaccurate:")
        assert summary(tmp_path / "run.summary.json")["status"] == "inaccurate"


def test_forces_outside_their_physical_range_make_the_run_inaccurate(nibble_main, tmp_path):
    """900 g at 200 mph lifts the tire off the road (Fz_hub < 0) and needs more friction than the
    load gives (|Fx_hub| > Fz_static)."""
    out = tmp_path / "run.csv"
    done = nibble_main("run", "--speed-mph", "200", "--imbalance-g", "900", "--duration", "0.3", "--out", out)
    assert done.returncode == 0, done.output
    reason = summary(tmp_path / "run.summary.json")["reason"]
    assert "tire.Fz_hub reached" in reason and "outside its physical range [0, 13000]" in reason
    assert "tire.Fx_hub reached" in reason and "[-6500, 6500]" in reason
    assert csv_status(out).startswith("inaccurate:")


def test_a_run_too_short_to_judge_is_not_complete(nibble_main, tmp_path):
    """0.02 s: the second half holds no whole oscillation of the wheel order."""
    out = tmp_path / "run.csv"
    done = nibble_main("run", "--duration", "0.02", "--out", out)
    assert done.returncode == 0, done.output
    status = csv_status(out)
    assert status.startswith("inaccurate:") and "too short to estimate the coupling error" in status
    assert summary(tmp_path / "run.summary.json")["coupling_error"] is None


def test_a_sweep_reports_each_run_with_its_own_status_and_coupling_error(nibble_main, tmp_path):
    out = tmp_path / "sweep"
    common = ["--imbalances-g", "28", "--duration", "0.3", "--runup", "none", "--workers", "0"]
    done = nibble_main("sweep", "--speeds-mph", "70", "--step", "0.004", *common, "--out", out)
    assert done.returncode == 0, done.output
    assert "1 inaccurate" in done.stdout
    with open(out / "sweep_table.csv") as f:
        rows = list(csv.DictReader(line for line in f if not line.startswith("#")))
    assert len(rows) == 1
    assert float(rows[0]["complete"]) == 0.0 and float(rows[0]["inaccurate"]) == 1.0
    assert float(rows[0]["coupling_error"]) > 0.05
    assert "1 inaccurate" in (out / "sweep.md").read_text()
