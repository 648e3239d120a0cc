"""Each built FMU runs stand-alone in FMPy's own command line (``fmpy simulate``), as a user of a
third-party FMI tool would first try it: its DefaultExperiment, its start values, no inputs set.

Its start values are the default F-150 case (docs/DECISIONS.md): the tires carry the 28 g rim weight
at 75 mph, the other units sit at their static equilibrium with their inputs at their start
values. So a tire on a fixed hub must give exactly the rim weight's reaction at the wheel order,
``Fz_hub = Fz_static - m RH Omega^2 cos(Omega t)``, ``Fx_hub = -m RH Omega^2 sin(Omega t)`` (the
weight at the bottom at t = 0 pulls the spindle down), and the others must stay at rest: the
check that the DefaultExperiment and start values form a consistent stand-alone case, not only
that the process exits 0.
"""

from __future__ import annotations

import csv
import math
import subprocess
import sys
from pathlib import Path

import pytest
from fmpy import read_model_description

pytestmark = pytest.mark.interop  # FMPy's command line runs our FMUs

FMPY = Path(sys.executable).parent / "fmpy"
RIM_WEIGHT_KG, RH, R, SPEED = 0.028, 0.2286, 0.38195, 33.528  # the F-150 case, Table 3.2
OMEGA = SPEED / R
RIM_FORCE = RIM_WEIGHT_KG * RH * OMEGA**2  # 49.3 N


def _rim_weight(t: float) -> dict[str, float]:
    return {
        "Fz_hub": 6500.0 - RIM_FORCE * math.cos(OMEGA * t),
        "Fx_hub": -RIM_FORCE * math.sin(OMEGA * t),
        "Fy_contact": 0.0,
    }


#: Outputs of a stand-alone run at the start values: name -> value (a function of time for the
#: tires, None for "constant at its first value").
AT_REST = {
    "Tire": _rim_weight,
    "PlaybackTire": _rim_weight,
    "Suspension": {"toe": 0.0, "F_rack": None},  # F_rack: constant (its static value), not 0
    "Steering": {"y_rack": 0.0, "sw_angle": 0.0, "sw_acc": 0.0},
}


def _check_exit(completed: subprocess.CompletedProcess, model: str) -> None:
    """Exit status 0, nothing tolerated.

    pythonfmu 0.7.0's binary used to abort such a process at exit ("corrupted double-linked
    list", seen in ~1 of 3 runs of Tire.fmu) after its CSV was written; the adapter's exit guard
    fixes that (docs/THIRD_PARTY_TOOLS.md, "Process exit"), so an abort is now a failure.
    """
    if completed.returncode != 0:
        output = completed.stdout + completed.stderr
        raise AssertionError(f"fmpy simulate {model}.fmu exited with {completed.returncode}:\n{output}")


def _read_csv(path: Path) -> tuple[list[str], list[list[float]]]:
    with path.open(newline="") as f:
        rows = list(csv.reader(f))
    return rows[0], [[float(v) for v in row] for row in rows[1:]]


@pytest.mark.parametrize("model", sorted(AT_REST))
def test_fmpy_command_line_simulates_the_fmu_with_its_default_experiment(fmu_path, tmp_path, model):
    fmu = fmu_path(model)
    description = read_model_description(str(fmu))
    experiment = description.defaultExperiment
    out = tmp_path / f"{model}.csv"
    completed = subprocess.run(
        [str(FMPY), "simulate", str(fmu), "--output-file", str(out)],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=tmp_path,
    )
    _check_exit(completed, model)
    header, rows = _read_csv(out)
    outputs = [v.name for v in description.modelVariables if v.causality == "output"]
    assert header == ["time", *outputs]
    # FMPy's rule for Co-Simulation: the communication step (= output interval) is the
    # DefaultExperiment stepSize, doubled until at most 1000 intervals remain (2 s at 1 ms -> 2 ms).
    span = float(experiment.stopTime) - float(experiment.startTime)
    interval = float(experiment.stepSize)
    while span / interval > 1000:
        interval *= 2
    assert len(rows) == round(span / interval) + 1
    times = [row[0] for row in rows]
    assert times[0] == pytest.approx(float(experiment.startTime))
    assert times[-1] == pytest.approx(float(experiment.stopTime))
    assert all(b - a == pytest.approx(interval) for a, b in zip(times, times[1:], strict=False))
    assert all(math.isfinite(v) for row in rows for v in row)
    expected_at = AT_REST[model]
    names = expected_at(0.0) if callable(expected_at) else expected_at
    for name in names:
        column = [row[header.index(name)] for row in rows]
        if callable(expected_at):
            expected = [expected_at(t)[name] for t in times]
        else:
            expected = [column[0] if expected_at[name] is None else expected_at[name]] * len(column)
        scale = max(1.0, max(abs(e) for e in expected))
        worst = max(abs(v - e) for v, e in zip(column, expected, strict=True))
        assert worst <= 1e-9 * scale, (name, worst, min(column), max(column))
