"""``nibble bench --memory``: memory does not grow with the simulated duration.

Target (outputs belong to one run, docs/USER_GUIDE.md): a 60 s run at the default step stays within
1.5x the peak RSS of a 2 s run. Each run is ``nibble run --duration D`` as a user starts it (the
SSD's default step, 0.5 ms: 4 000 and 120 000 steps), in a child process whose peak RSS is its own
(``ru_maxrss`` from ``os.wait4`` under a small parent, see `peak_rss`), its outputs in a temporary
folder. The native build is measured too when it is built. Writes ``MEMORY.md`` and ``memory.json``
into the output folder. A benchmark, not a test: the suite asserts no memory figure of this size.
"""

from __future__ import annotations

import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from ..defaults import DEFAULT_SYSTEM, NATIVE_SYSTEM, REPO
from ..results_io import write_text_atomic

#: The target: the long run's peak RSS over the short one's at most this.
TARGET_RATIO = 1.5
DURATIONS_S = (2.0, 60.0)
PEAK_RSS = Path(__file__).with_name("peak_rss.py")


def _data_rows(path: Path) -> int:
    with open(path, "rb") as f:
        return sum(1 for line in f if not line.startswith(b"#")) - 1  # less the header


def measure_run(system: Path, duration: float, work: Path) -> dict[str, Any]:
    """Peak RSS [MB], wall time, steps and status of one ``nibble run`` of ``system``."""
    out, result = work / f"run-{duration:g}s.csv", work / f"rss-{duration:g}s.txt"
    arguments = ["run", "--system", str(system), "--duration", f"{duration:g}", "--out", str(out)]
    command = [sys.executable, str(PEAK_RSS), str(result), sys.executable, "-m", "nibble.cli", *arguments]
    env = dict(os.environ)  # this checkout's nibble, whatever is installed
    env["PYTHONPATH"] = os.pathsep.join([str(REPO), *filter(None, [env.get("PYTHONPATH")])])
    started = time.perf_counter()
    done = subprocess.run(
        command, env=env, cwd=work, capture_output=True, text=True, stdin=subprocess.DEVNULL
    )
    wall = time.perf_counter() - started
    if done.returncode != 0:
        raise RuntimeError(f"nibble {' '.join(arguments)} exited with {done.returncode}:\n{done.stderr}")
    record = json.loads(out.with_suffix(".summary.json").read_text())
    row = {
        "duration_s": duration,
        "steps": _data_rows(out) - 1,  # the rows hold t = 0 too
        "peak_rss_mb": int(result.read_text()) / 1024.0,
        "csv_mb": out.stat().st_size / 1e6,
        "wall_s": wall,
        "status": record["status"],
    }
    for path in work.iterdir():  # the next run starts with an empty folder
        path.unlink()
    return row


def measure_system(name: str, system: Path, durations: Sequence[float], say: Callable[[str], None]):
    with tempfile.TemporaryDirectory(prefix="nibble-bench-memory-") as folder:
        rows = []
        for duration in durations:
            rows.append(measure_run(system, duration, Path(folder)))
            r = rows[-1]
            rss, wall = r["peak_rss_mb"], r["wall_s"]
            say(f"{name}: {duration:g} s ({r['steps']} steps): peak RSS {rss:.1f} MB, {wall:.0f} s")
    ratio = rows[-1]["peak_rss_mb"] / rows[0]["peak_rss_mb"]
    return {"name": name, "system": str(system), "runs": rows, "ratio": ratio, "met": ratio <= TARGET_RATIO}


def run_memory_benchmark(
    out_dir: Path, durations: Sequence[float] = DURATIONS_S, say: Callable[[str], None] = print
) -> dict[str, Any]:
    """Measure the default (pythonfmu) system and, when built, the native one; write the results."""
    systems = [("pythonfmu", DEFAULT_SYSTEM)] + (
        [("native", NATIVE_SYSTEM)] if NATIVE_SYSTEM.exists() else []
    )
    if not DEFAULT_SYSTEM.exists():
        raise FileNotFoundError(f"{DEFAULT_SYSTEM} does not exist: run `nibble build` first")
    started = time.perf_counter()
    results = {
        "target_ratio": TARGET_RATIO,
        "durations_s": list(durations),
        "systems": [measure_system(name, path, durations, say) for name, path in systems],
        "cpus": os.cpu_count(),
        "python": platform.python_version(),
        "machine": platform.machine(),
        "date": time.strftime("%Y-%m-%d"),
    }
    results["wall_s"] = time.perf_counter() - started
    out_dir.mkdir(parents=True, exist_ok=True)
    write_text_atomic(out_dir / "memory.json", json.dumps(results, indent=1) + "\n")
    write_text_atomic(out_dir / "MEMORY.md", memory_markdown(results))
    say(f"wrote {out_dir / 'MEMORY.md'}")
    return results


def memory_markdown(r: dict[str, Any]) -> str:
    short, long = (f"{d:g} s" for d in (r["durations_s"][0], r["durations_s"][-1]))
    lines = [
        "# Memory: peak RSS against simulated duration",
        "",
        f"Target (outputs belong to one run, docs/USER_GUIDE.md): a {long} run at the default step"
        f" stays within {r['target_ratio']:g}x the peak RSS of a {short} run."
        " Produced by `nibble bench --memory`"
        f" in {r['wall_s']:.0f} s on this machine ({r['cpus']} cores, {r['machine']},"
        f" Python {r['python']}, {r['date']}).",
        "",
        "Each figure is the peak resident memory (`ru_maxrss` from `os.wait4`) of one"
        " `nibble run --duration D` at the SSD's default step, started as a user starts it, from a"
        " small parent of its own (`nibble/bench/peak_rss.py`: Linux carries the starting process's"
        " peak over fork and exec, so a command started from a large process would report that"
        " process's memory).",
        "",
        "| system | duration | steps | peak RSS [MB] | CSV [MB] | wall [s] | status |",
        "|---|---:|---:|---:|---:|---:|---|",
    ]
    for s in r["systems"]:
        for run in s["runs"]:
            lines.append(
                f"| {s['name']} | {run['duration_s']:g} s | {run['steps']} | {run['peak_rss_mb']:.1f} |"
                f" {run['csv_mb']:.1f} | {run['wall_s']:.0f} | {run['status']} |"
            )
    lines += ["", f"| system | ratio {long} / {short} | target | verdict |", "|---|---:|---:|---|"]
    for s in r["systems"]:
        verdict = "met" if s["met"] else "**missed**"
        lines.append(f"| {s['name']} | {s['ratio']:.3f} | <= {r['target_ratio']:g} | {verdict} |")
    lines += [
        "",
        "Why it holds: the master hands each chunk of 4096 rows to the file as the run goes, which"
        " formats 1024 at a time (nothing of the time series is kept in memory), the coupling keeps"
        " the last three committed samples, the energy monitor keeps sums, and the summary variables"
        " that the summary and"
        " the plot read (9 columns, 72 bytes a step) are kept in memory for the first 2^14 steps"
        " (1.2 MB) and in an unnamed temporary file after that (`nibble/recorded.py`; `--plot`"
        " reads at most 20 000 points and the last 2^20 samples of the SW acceleration). What grows"
        " with the duration is the files on disk.",
        "",
    ]
    return "\n".join(lines)
