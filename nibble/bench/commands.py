"""Whole commands timed from outside, as a user waits for them: start-up and recording.

Each command runs as a child process; its wall time is a monotonic clock around it and its CPU
time (user + system) the kernel's account of the child and what it waited for (``os.wait4``).
Commands compared with each other run in turn, A B A B ..., so that a change of the machine's
speed (it is shared) falls on both; a ratio is taken pair by pair and the median quoted.

* `startup`: ``nibble --help`` and ``nibble run --duration 0.1`` against
  ``python -c "import numpy, fmpy"`` (the libraries every run needs): the command's own
  start-up over the floor of its dependencies;
* `recording`: ``nibble run`` on the native build, every contract signal written at every step
  (CSV), every 4th step, and binary (NPY), against Ecos's command-line program with ``--noCsv``
  on the same SSP and step: wall time per simulated second, differential (a 25 s run less a 5 s
  one: start-up and loading cancel).
"""

from __future__ import annotations

import os
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from ..defaults import NATIVE_SYSTEM, REPO, STEP_S

#: python -c of the libraries every nibble run imports: the floor of a start-up.
IMPORT_FLOOR = "import numpy, fmpy"
#: The durations of the differential: the wall time per simulated second is their difference
#: over 20 s.
SHORT_S, LONG_S = 5.0, 25.0


def _environment() -> dict[str, str]:
    env = dict(os.environ)  # this checkout's nibble, whatever is installed
    env["PYTHONPATH"] = os.pathsep.join([str(REPO), *filter(None, [env.get("PYTHONPATH")])])
    env["MPLBACKEND"] = "Agg"
    return env


def time_command(argv: Sequence[str], cwd: Path, env: dict[str, str] | None = None) -> dict[str, float]:
    """Wall and CPU seconds of one run of ``argv`` (its output discarded); RuntimeError when it fails."""
    started = time.perf_counter()
    process = subprocess.Popen(
        list(argv), cwd=cwd, env=env or _environment(), stdin=subprocess.DEVNULL,
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
    )  # fmt: skip
    assert process.stderr is not None
    errors = process.stderr.read()
    _, status, usage = os.wait4(process.pid, 0)
    wall = time.perf_counter() - started
    process.returncode = os.waitstatus_to_exitcode(status)
    if process.returncode != 0:
        raise RuntimeError(f"{' '.join(argv)} exited with {process.returncode}: {errors.decode()[-2000:]}")
    return {"wall_s": wall, "cpu_s": usage.ru_utime + usage.ru_stime}


Command = tuple[Sequence[str], "dict[str, str] | None"]  # argv, environment (None: this checkout's)


def in_turn(commands: dict[str, Command], repeats: int, cwd: Path) -> dict[str, list[dict[str, float]]]:
    """Every command run ``repeats`` times, one after the other in each round (after a round
    that is not counted: files cached, programs compiled)."""
    times: dict[str, list[dict[str, float]]] = {name: [] for name in commands}
    for round_ in range(repeats + 1):
        for name, (argv, env) in commands.items():
            measured = time_command(argv, cwd, env)
            if round_:
                times[name].append(measured)
    return times


def _median(values: Sequence[float]) -> float:
    return float(statistics.median(values))


def _pairwise(a: list[dict[str, float]], b: list[dict[str, float]], key: str) -> float:
    """The median of the ratios a/b of the runs taken side by side."""
    return _median([x[key] / y[key] for x, y in zip(a, b, strict=True)])


def _nibble(*arguments: str) -> list[str]:
    return [sys.executable, "-m", "nibble.cli", *arguments]


def startup(repeats: int = 7, say: Callable[[str], None] = print) -> dict[str, Any]:
    """``nibble --help`` and ``nibble run --duration 0.1`` against the import floor."""
    with tempfile.TemporaryDirectory(prefix="nibble-bench-startup-") as folder:
        work = Path(folder)
        commands: dict[str, Command] = {
            "floor": ([sys.executable, "-c", IMPORT_FLOOR], None),
            "help": (_nibble("--help"), None),
            "run": (_nibble("run", "--duration", "0.1", "--out", str(work / "run.csv")), None),
        }
        times = in_turn(commands, repeats, work)
    result: dict[str, Any] = {"repeats": repeats, "floor_command": f'python -c "{IMPORT_FLOOR}"'}
    for name in ("help", "run"):
        for key in ("wall_s", "cpu_s"):
            result[f"{name}_{key}"] = _median([t[key] for t in times[name]])
            result[f"{name}_{key}_ratio"] = _pairwise(times[name], times["floor"], key)
    for key in ("wall_s", "cpu_s"):
        result[f"floor_{key}"] = _median([t[key] for t in times["floor"]])
    say(
        f"nibble --help {result['help_wall_s']:.2f} s = {result['help_wall_s_ratio']:.2f}x the import floor"
        f" ({result['floor_wall_s']:.2f} s); nibble run --duration 0.1 {result['run_wall_s']:.2f} s"
    )
    return result


#: The ways ``nibble run`` records of the recording benchmark: (name, --out suffix, arguments).
RECORDINGS = (
    ("csv", ".csv", ()),
    ("csv every 4th step", ".csv", ("--output-interval", "4")),
    ("npy", ".npy", ()),
)


def recording(
    ssp: Path = NATIVE_SYSTEM, step: float = STEP_S, repeats: int = 3, say: Callable[[str], None] = print
) -> dict[str, Any]:
    """Wall (and CPU) time per simulated second of ``nibble run`` (`RECORDINGS`) and of Ecos's
    command-line program with ``--noCsv``, differential; the ratios against Ecos."""
    from ..engines import ecos_cli_program
    from ..hostenv import merged_environment

    ecos = str(ecos_cli_program())
    with tempfile.TemporaryDirectory(prefix="nibble-bench-recording-") as folder:
        work = Path(folder)
        env = merged_environment()
        commands: dict[str, Command] = {}
        for duration in (SHORT_S, LONG_S):
            for name, suffix, extra in RECORDINGS:
                out = work / f"{name.replace(' ', '-')}-{duration:g}{suffix}"
                argv = _nibble(
                    "run", "--system", str(ssp), "--duration", f"{duration:g}", "--step", repr(step), *extra,
                    "--out", str(out),
                )  # fmt: skip
                commands[f"{name}@{duration:g}"] = (argv, None)
            commands[f"ecos@{duration:g}"] = ([
                ecos, "simulate", "--path", str(ssp), "--stopTime", f"{duration:g}", "--stepSize", repr(step),
                "--noCsv", "-l", "warn",
            ], env)  # fmt: skip
        times = in_turn(commands, repeats, work)
        columns = _header_columns(work / f"csv-{LONG_S:g}.csv")
    span = LONG_S - SHORT_S

    def per_second(name: str, key: str) -> float:
        """The best long run less the best short one (other load only adds time), per second."""
        best = {d: min(t[key] for t in times[f"{name}@{d:g}"]) for d in (SHORT_S, LONG_S)}
        return (best[LONG_S] - best[SHORT_S]) / span

    result: dict[str, Any] = {
        "ssp": str(ssp), "step_s": step, "repeats": repeats, "durations_s": [SHORT_S, LONG_S],
        "columns": columns, "rows": [],
    }  # fmt: skip
    ecos_wall, ecos_cpu = per_second("ecos", "wall_s"), per_second("ecos", "cpu_s")
    result["ecos"] = {"wall_per_s": ecos_wall, "cpu_per_s": ecos_cpu}
    for name, _, _ in RECORDINGS:
        wall, cpu = per_second(name, "wall_s"), per_second(name, "cpu_s")
        result["rows"].append({"recording": name, "wall_per_s": wall, "cpu_per_s": cpu,
                               "wall_ratio": wall / ecos_wall, "cpu_ratio": cpu / ecos_cpu})  # fmt: skip
        say(
            f"nibble run, {name}: {wall:.3f} s per simulated second,"
            f" {wall / ecos_wall:.2f}x Ecos's {ecos_wall:.3f}"
        )
    return result


def _header_columns(path: Path) -> int:
    """Columns of a CSV written by nibble run, time included."""
    with open(path) as f:
        f.readline()  # the status line
        return len(f.readline().strip().split(","))


#: The start-up target: ``nibble --help`` at most this many times the import floor.
STARTUP_TARGET = 3.0


def run_startup_benchmark(
    out_dir: Path, repeats: int = 7, say: Callable[[str], None] = print
) -> dict[str, Any]:
    """`startup`, written to ``STARTUP.md`` and ``startup.json`` in ``out_dir``."""
    import json

    from ..results_io import write_text_atomic

    started, load = time.perf_counter(), os.getloadavg()
    result = {**startup(repeats, say), "loadavg_before": load, "loadavg_after": os.getloadavg()}
    result["wall_s"] = time.perf_counter() - started
    ratio = result["help_wall_s_ratio"]
    verdict = "met" if ratio <= STARTUP_TARGET else "**missed**"
    floor = f"`{result['floor_command']}`"
    lines = [
        "# Start-up of the command",
        "",
        f"Produced by `nibble bench --startup` in {result['wall_s']:.0f} s on this machine ({os.cpu_count()}"
        f" cores, shared: 1-min load average {load[0]:.1f} before, {result['loadavg_after'][0]:.1f} after)."
        f" Each command is a fresh process, timed from outside; the three ran in turn, {repeats} rounds"
        f" after one not counted; medians, and ratios to {floor} (what every run imports) taken round by"
        " round. `nibble run` runs the default case (the native build) for 0.1 s simulated, its loading,"
        " initialisation and summary included.",
        "",
        "| command | wall [s] | CPU [s] | wall / floor | CPU / floor | target | verdict |",
        "|---|---:|---:|---:|---:|---|---|",
        f"| {floor} | {result['floor_wall_s']:.3f} | {result['floor_cpu_s']:.3f} | 1 | 1 | | |",
        f"| `nibble --help` | {result['help_wall_s']:.3f} | {result['help_cpu_s']:.3f} | **{ratio:.2f}x** |"
        f" {result['help_cpu_s_ratio']:.2f}x | <= {STARTUP_TARGET:g}x | {verdict} |",
        f"| `nibble run --duration 0.1` | {result['run_wall_s']:.3f} | {result['run_cpu_s']:.3f} |"
        f" {result['run_wall_s_ratio']:.2f}x | {result['run_cpu_s_ratio']:.2f}x | | |",
        "",
    ]
    out_dir.mkdir(parents=True, exist_ok=True)
    write_text_atomic(out_dir / "startup.json", json.dumps(result, indent=1))
    write_text_atomic(out_dir / "STARTUP.md", "\n".join(lines))
    say(f"wrote {out_dir / 'STARTUP.md'}")
    return result
