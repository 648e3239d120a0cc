"""Class 5: outputs belong to one run. The output path is checked before anything is simulated
(writable, not a directory, not one of the run's inputs, its derived files not colliding); a
started run first removes what an earlier run left at that path (CSV, status file, summary,
plot), so a failed, refused, interrupted or killed run never leaves a file that passes for its
result; rows stream to disk, so memory does not grow with the simulated duration."""

from __future__ import annotations

import hashlib
import json
import signal
from pathlib import Path

import numpy as np
import pytest
from reliability_support import RUN_OUTPUTS, csv_status, unpack, wait_for

from master.observers import read_csv


def _stale_outputs(out: Path) -> list[Path]:
    """What an earlier, complete run left at ``out``."""
    base = out.with_suffix("")
    paths = [base.with_name(base.name + suffix) for suffix in RUN_OUTPUTS]
    csv_path, sidecar, summary_path, plot = paths
    csv_path.write_text("# status: complete\ntime,x\n0.0,1.0\n")
    sidecar.write_text(json.dumps({"status": "complete"}))
    summary_path.write_text(json.dumps({"status": "complete", "sw_acc_deg_s2": 123.0}))
    plot.write_bytes(b"\x89PNG old")
    return paths


def _rows(path: Path) -> int:
    with open(path, "rb") as f:
        return sum(1 for line in f if not line.startswith(b"#")) - 1  # the header


@pytest.mark.parametrize(
    ("case", "phrase"),
    [
        ("directory", "is a directory"),
        ("the system", "one of the run's inputs"),
        ("inside the system folder", "one of the run's inputs"),
        ("parent is a file", "is a file, not a folder"),
        ("plot collides", "which is --out"),
        ("plot path is a directory", "the plot of --out"),
    ],
)
def test_a_bad_output_path_is_refused_before_anything_runs(nibble_main, front_corner, tmp_path, case, phrase):
    system: Path = front_corner
    out = tmp_path / "run.csv"
    if case == "directory":
        out.mkdir()
    elif case == "the system":
        system = tmp_path / "corner.ssp"
        system.write_bytes(front_corner.read_bytes())
        out = system
    elif case == "inside the system folder":
        system = unpack(front_corner, tmp_path / "corner")
        out = system / "resources" / "run.csv"
    elif case == "parent is a file":
        (tmp_path / "results").write_text("a file")
        out = tmp_path / "results" / "run.csv"
    elif case == "plot collides":
        out = tmp_path / "run.png"
    else:
        (tmp_path / "run.png").mkdir()
    before = hashlib.sha256(system.read_bytes()).hexdigest() if system.is_file() else None
    done = nibble_main("run", "--system", system, "--duration", "0.2", "--plot", "--out", out)
    assert done.returncode == 2, done.output
    assert phrase in done.stderr and "Traceback" not in done.stderr, done.stderr
    if before is not None:
        assert hashlib.sha256(system.read_bytes()).hexdigest() == before
    assert not (tmp_path / "run.summary.json").exists()


def test_a_run_that_diverges_leaves_no_earlier_summary_or_plot_and_says_so_in_the_csv(nibble_main, tmp_path):
    out = tmp_path / "run.csv"
    csv_path, sidecar, summary_path, plot = _stale_outputs(out)
    done = nibble_main("run", "--step", "0.03", "--duration", "0.6", "--plot", "--out", out)
    assert done.returncode == 1, done.output
    assert not summary_path.exists() and not plot.exists()
    assert csv_status(csv_path).startswith("diverged:")
    assert json.loads(sidecar.read_text())["status"] == "diverged"


def _snapshot(folder: Path) -> dict[str, tuple[str, int]]:
    """Every file under ``folder``: its content's digest and its modification time."""
    return {
        str(p.relative_to(folder)): (hashlib.sha256(p.read_bytes()).hexdigest(), p.stat().st_mtime_ns)
        for p in sorted(folder.rglob("*"))
        if p.is_file()
    }


@pytest.mark.parametrize(
    ("arguments", "phrase"),
    [
        (["--duration", "2", "--step", "0.03"], "not a whole number of steps"),
        (["--set", "tire.imbalance_mass=nan"], "finite number"),
        (["--set", "suspension.M_ring=1000"], "M_ring"),  # the suspension refuses its initialization
        (["--set", "tire.no_such_parameter=1"], "no_such_parameter"),
        (["--parameter-set", "NoSuchSet"], "NoSuchSet"),
        (["--record", "tire.no_such_signal"], "no_such_signal"),
        (["--output-interval", "0"], "--output-interval"),
    ],
    ids=["step", "NaN --set", "refused initialization", "unknown parameter", "unknown set", "unknown signal",
         "interval"],
)  # fmt: skip
def test_a_refused_run_changes_no_file(nibble_main, tmp_path, arguments, phrase):
    """Every check comes before an earlier run's outputs are touched, whatever is refused."""
    out = tmp_path / "results" / "run.csv"
    out.parent.mkdir()
    _stale_outputs(out)
    before = _snapshot(tmp_path)
    done = nibble_main(
        "run", "--duration", "0.2", *arguments, "--plot", "--out", out
    )  # the last --duration counts
    assert done.returncode == 2, done.output
    assert phrase in done.stderr and "Traceback" not in done.stderr, done.stderr
    assert _snapshot(tmp_path) == before


def test_a_killed_run_leaves_a_csv_marked_running_and_nothing_else(start, tmp_path):
    out = tmp_path / "run.csv"
    csv_path, sidecar, summary_path, plot = _stale_outputs(out)
    run = start("run", "--duration", "30", "--plot", "--out", out)
    wait_for(lambda: csv_path.exists() and _rows(csv_path) > 50, what="rows in the CSV")
    run.signal(signal.SIGKILL)
    code, _, _, _ = run.finish()
    assert code == -signal.SIGKILL
    assert csv_status(csv_path) == "running"
    assert not sidecar.exists() and not summary_path.exists() and not plot.exists()


def test_rows_are_on_disk_while_the_run_is_under_way(start, tmp_path):
    out = tmp_path / "run.csv"
    run = start("run", "--duration", "30", "--out", out)
    wait_for(lambda: out.exists() and _rows(out) > 50, what="rows in the CSV")
    first = _rows(out)
    wait_for(lambda: _rows(out) > first + 200, what="more rows")
    run.signal(signal.SIGTERM)
    code, _, _, _ = run.finish()
    assert code == 143
    assert csv_status(out).startswith("interrupted")


def test_a_streamed_run_keeps_no_rows_in_memory(front_corner, tmp_path):
    """What `nibble run` does (keep_in_memory=False): every row goes to the CSV and none stays in
    the result, so memory does not grow with the simulated duration (the figures: nibble bench
    --memory, results/MEMORY.md)."""
    from master.observers import read_csv
    from master.simulation import run

    out = tmp_path / "run.csv"
    result = run(front_corner, stop_time=0.05, step=5e-4, out_csv=out, keep_in_memory=False)
    assert result.steps == 100 and len(read_csv(out).time) == 101
    assert len(result.time) == 0 and result.columns and all(len(v) == 0 for v in result.columns.values())


def test_a_second_run_on_a_held_output_is_refused_at_once_and_the_first_completes_intact(
    start, nibble_main, tmp_path
):
    """The first run is held up (SIGSTOP) once it holds its output, so the second surely comes
    while it runs; it then completes."""
    out = tmp_path / "run.csv"
    lock = tmp_path / "run.csv.lock"
    first = start("run", "--build", "pythonfmu", "--duration", "0.5", "--out", out)
    wait_for(lambda: lock.exists() and lock.read_text().strip(), what="the first run's lock")
    first.signal(signal.SIGSTOP)
    try:
        second = nibble_main("run", "--duration", "0.2", "--out", out)
    finally:
        first.signal(signal.SIGCONT)
    assert second.returncode == 2, second.output
    holder = json.loads(lock.read_text())
    assert f"pid {first.process.pid}" in second.stderr and holder["command"] in second.stderr, second.stderr
    assert "Traceback" not in second.stderr and len(second.stderr.strip().splitlines()) == 1
    code, stdout, stderr, _ = first.finish(timeout=300)
    assert code == 0, stderr
    assert "build                   pythonfmu" in stdout
    content = read_csv(out)
    assert content.status == "complete" and len(content.time) == 0.5 / 5e-4 + 1
    assert np.all(np.diff(content.time) > 0)
    assert json.loads(out.with_name("run.csv.json").read_text())["status"] == "complete"
    assert not lock.exists()


def test_what_make_demo_writes_is_ignored_by_git():
    """``make demo`` regenerates its time series, status file, summary and plot in results/: a
    checkout stays clean after it (the ignore list once missed its summary and plot)."""
    import shutil
    import subprocess

    from nibble.demo import default_case_request

    git = shutil.which("git")
    repo = Path(__file__).resolve().parents[2]
    if git is None or not (repo / ".git").exists():
        pytest.skip("not a git checkout")
    outputs = [str(p.relative_to(repo)) for p in default_case_request(repo / "results").outputs]
    done = subprocess.run(
        [git, "check-ignore", "--no-index", *outputs], cwd=repo, capture_output=True, text=True
    )
    assert sorted(done.stdout.split()) == sorted(outputs), done.stdout + done.stderr
