"""What ``nibble run`` records: every contract signal at every step by default, the named
signals (``--record``), every n-th step and the last (``--output-interval``), as CSV or NPY;
the same rows whatever the format, and the same summary whatever is written (it is computed
from every step as the run goes, not read back from the file)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from master.observers import read_csv
from master.series_files import CsvFile, NpyFile, format_rows
from nibble.cli import main
from nibble.contract import contract_signals, contract_variables
from nibble.nvh import SUMMARY_VARIABLES, summary_from_csv
from nibble.recorded import SummaryRows

STEP = 5e-4  # the SSD's
DURATION = 0.2  # 400 steps


@pytest.fixture(scope="module")
def full_run(tmp_path_factory) -> Path:
    """The default recording of a short run: every contract signal at every step, as CSV."""
    out = tmp_path_factory.mktemp("full") / "run.csv"
    assert main(["run", "--duration", str(DURATION), "--out", str(out)]) == 0
    return out


def _summary(out: Path) -> dict:
    return json.loads(out.with_suffix(".summary.json").read_text())


def test_every_contract_signal_is_recorded_at_every_step_by_default(full_run):
    content = read_csv(full_run)
    optional = {
        f"{role}.{v.name}"
        for role in ("tire", "suspension", "steering")
        for v in contract_variables(role)
        if v.optional and v.causality != "parameter"
    }
    assert set(contract_signals()) <= set(content.columns) <= set(contract_signals()) | optional
    assert len(content.time) == round(DURATION / STEP) + 1 and content.status == "complete"


@pytest.mark.parametrize("every", [4, 7])
def test_an_output_interval_keeps_every_nth_step_and_the_last(full_run, tmp_path, every):
    out = tmp_path / "run.csv"
    assert main(["run", "--duration", str(DURATION), "--output-interval", str(every), "--out", str(out)]) == 0
    full, thinned = read_csv(full_run), read_csv(out)
    kept = sorted({*range(0, len(full.time), every), len(full.time) - 1})
    np.testing.assert_array_equal(thinned.time, full.time[kept])
    for name, values in full.columns.items():
        np.testing.assert_array_equal(thinned.columns[name], values[kept], err_msg=name)
    assert _summary(out) == _summary(full_run)  # the summary reads every step, not the file


def test_record_keeps_the_named_signals_in_their_order(full_run, tmp_path):
    out = tmp_path / "run.csv"
    names = ["steering.sw_acc", "tire.Fx_hub", "suspension.toe"]
    assert main(["run", "--duration", str(DURATION), "--record", ",".join(names), "--out", str(out)]) == 0
    with open(out) as f:
        f.readline()
        assert f.readline().strip() == ",".join(["time", *names])
    full, chosen = read_csv(full_run), read_csv(out)
    for name in names:
        np.testing.assert_array_equal(chosen.columns[name], full.columns[name], err_msg=name)
    assert _summary(out) == _summary(full_run)


def test_the_binary_output_holds_the_rows_of_the_csv(full_run, tmp_path):
    out = tmp_path / "run.npy"
    assert main(["run", "--duration", str(DURATION), "--plot", "--out", str(out)]) == 0
    data = np.load(out)
    full = read_csv(full_run)
    assert data.dtype.names == ("time", *full.columns)
    np.testing.assert_array_equal(data["time"], full.time)
    for name, values in full.columns.items():
        np.testing.assert_array_equal(data[name], values, err_msg=name)
    assert json.loads(out.with_name("run.npy.json").read_text())["status"] == "complete"
    assert (tmp_path / "run.png").exists() and _summary(out) == _summary(full_run)


def test_the_summary_of_the_recorded_rows_is_the_summary_of_the_csv(full_run):
    """Computed as the run goes; the same as reading the file back (the way it was computed before)."""
    recorded, read_back = _summary(full_run), summary_from_csv(full_run).as_dict()
    for key, value in read_back.items():
        if isinstance(value, float):
            assert math.isclose(recorded[key], value, rel_tol=1e-12, abs_tol=1e-12), key


def test_rows_beyond_memory_go_to_a_file_and_give_the_same_summary(full_run):
    content = read_csv(full_run)
    table = np.column_stack([content.columns[k] for k in SUMMARY_VARIABLES])
    held, spilled = SummaryRows(), SummaryRows(memory_rows=100)
    for rows in (held, spilled):
        rows.start(list(SUMMARY_VARIABLES))
        for first in range(0, len(content.time), 64):  # chunks of 64 rows
            rows.write(first, content.time[first : first + 64], table[first : first + 64])
    assert spilled._file is not None  # the test reaches the file
    a, b = spilled.summary().as_dict(), held.summary().as_dict()
    assert a.keys() == b.keys()
    for key, value in b.items():  # the same sums, grouped by other chunks: equal to rounding
        assert value == a[key] or math.isclose(a[key], value, rel_tol=1e-12), key


def test_a_csv_value_reads_back_to_the_same_double_also_when_not_finite():
    values = np.array(
        [[0.1, 1e-7, 1e16, -0.0, 5e-324, 1.7976931348623157e308], [np.nan, np.inf, -np.inf, 1, 2, 3]]
    )
    for table in (values[:1], values):  # orjson for finite chunks, repr for the others
        lines = format_rows(table).decode().splitlines()
        back = np.array([[float(x) for x in line.split(",")] for line in lines])
        np.testing.assert_array_equal(back, table)


@pytest.mark.parametrize("kind", [CsvFile, NpyFile])
def test_a_file_whose_run_was_killed_holds_the_rows_written_so_far(tmp_path, kind):
    """No `finish`: the CSV still says running; the NPY header counts the rows of each chunk."""
    path = tmp_path / ("run.npy" if kind is NpyFile else "run.csv")
    file = kind(path)
    file.start(["a", "b"])
    file.write(0, np.array([0.0, 0.1]), np.array([[1.0, 2.0], [3.0, 4.0]]))
    file.write(2, np.array([0.2]), np.array([[5.0, 6.0]]))
    if kind is NpyFile:
        data = np.load(path)
        np.testing.assert_array_equal(data["b"], [2.0, 4.0, 6.0])
    else:
        content = read_csv(path)
        assert content.status == "running" and content.columns["b"].tolist() == [2.0, 4.0, 6.0]


def test_a_column_name_with_a_comma_reads_back(tmp_path):
    """FMI's structured names may hold commas (``x[1,2]``): the CSV header quotes them."""
    path = tmp_path / "run.csv"
    file = CsvFile(path)
    file.start(["unit.x[1,2]", "unit.y"])
    file.write(0, np.array([0.0]), np.array([[1.0, 2.0]]))
    file.finish("complete")
    assert read_csv(path).columns == {"unit.x[1,2]": [1.0], "unit.y": [2.0]}
