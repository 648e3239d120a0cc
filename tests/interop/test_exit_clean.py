"""A process that loaded, stepped and freed the three FMUs exits 0.

Without the guard in ``fmus/common/exit_guard.py`` (``guard_export_layer_exit``), pythonfmu 0.7.0's
binary released an already freed heap block at process exit, after the script had finished, and
glibc aborted ("corrupted double-linked list", exit status 134) in 1 % to 44 % of the runs of the
script below, depending on the heap layout. The cause and the fix are in docs/THIRD_PARTY_TOOLS.md
("Process exit"). The script is plain FMPy, as a user writes it (no ``nibble`` import, nothing
special before exit); each run is a fresh interpreter.

Whether the freed block glibc then trips over aborts the process depends on the heap layout, so
repeated runs only catch the bug with a probability: at the lowest measured rate, 1 % per run,
ln(0.001) / ln(0.99) = 688 runs are needed to see it with 99.9 % probability, and the 10 runs
below would see it with 1 - 0.99^10 = 10 % (with 99.9 % from 44 % per run). The deterministic
check is valgrind's memcheck: it reports the second release (a read of the freed block in
``finalizePythonInterpreter`` during ``_dl_fini``) in every run without the guard, whatever the
layout (measured: present in each run with the guard disabled, absent with it).
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import pytest
from toy_support import toy  # tests/toy_support.py

#: Load, initialise, step and free every FMU given on the command line, then exit normally.
#: The last line reports how many of the FMU binaries are still mapped after fmi2FreeInstance
#: and FMPy's dlclose: the guard pins each binary it protects, so all of them.
PLAIN_FMPY_SCRIPT = """
import shutil
import sys

from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

slaves, folders = [], []
for path in sys.argv[1:]:
    description = read_model_description(path)
    folder = str(extract(path))
    slave = FMU2Slave(
        guid=description.guid,
        unzipDirectory=folder,
        modelIdentifier=description.coSimulation.modelIdentifier,
        instanceName=description.modelName,
    )
    slave.instantiate()
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    slaves.append(slave)
    folders.append(folder)

step = 1e-3
for n in range(300):
    for slave in slaves:
        slave.doStep(currentCommunicationPoint=n * step, communicationStepSize=step)

for slave in slaves:
    slave.terminate()
    slave.freeInstance()

with open("/proc/self/maps") as maps:
    mapped = {line.split()[-1] for line in maps if "/binaries/linux64/" in line}
print("mapped after free:", sum(any(m.startswith(f + "/") for m in mapped) for f in folders))
for folder in folders:
    shutil.rmtree(folder, ignore_errors=True)
"""

MODELS = ("Tire", "Suspension", "Steering")
RUNS = 10


@pytest.mark.subprocess
@pytest.mark.slow
def test_plain_fmpy_process_exits_0_ten_times_in_a_row(
    tmp_path: Path, fmu_path: Callable[[str], Path]
) -> None:
    script = tmp_path / "load_step_free.py"
    script.write_text(PLAIN_FMPY_SCRIPT)
    fmus = [str(fmu_path(model)) for model in MODELS]
    for run in range(1, RUNS + 1):
        done = subprocess.run(
            [sys.executable, str(script), *fmus], capture_output=True, text=True, timeout=300, cwd=tmp_path
        )
        assert done.returncode == 0, (
            f"run {run} of {RUNS} exited with {done.returncode}:\n{done.stderr[-3000:]}{done.stdout[-1000:]}"
        )
        # Every binary was guarded (pinned, exit handler registered) by its own instantiation.
        assert done.stdout.strip().splitlines()[-1] == f"mapped after free: {len(MODELS)}", done.stdout


@pytest.mark.subprocess
@pytest.mark.slow
def test_no_freed_memory_is_touched_at_exit_under_memcheck(
    tmp_path: Path, fmu_path: Callable[[str], Path]
) -> None:
    """One FMU and one step suffice: the first pythonfmu binary of a process is the one still
    loaded at exit. PYTHONMALLOC=malloc lets memcheck see every allocation. The playback tire
    imports no scipy, so memcheck takes 12 s instead of the tire's 19 s; with the guard switched
    off in its copy of fmus/common/exit_guard.py it reports the same invalid read in
    finalizePythonInterpreter as the tire."""
    valgrind = shutil.which("valgrind")
    if valgrind is None:
        pytest.skip("valgrind is not installed (apt-get install valgrind)")
    script = tmp_path / "load_step_free.py"
    script.write_text(PLAIN_FMPY_SCRIPT.replace("range(300)", "range(1)"))
    log = tmp_path / "memcheck.log"
    done = subprocess.run(
        [valgrind, f"--log-file={log}", sys.executable, str(script), str(fmu_path("PlaybackTire"))],
        capture_output=True,
        text=True,
        timeout=900,
        cwd=tmp_path,
        env={**os.environ, "PYTHONMALLOC": "malloc"},
    )
    report = log.read_text()
    assert done.returncode == 0, done.stderr[-3000:]
    assert "ERROR SUMMARY" in report  # memcheck ran to the end of the process
    assert "finalizePythonInterpreter" not in report, report[-6000:]


@pytest.mark.subprocess
@pytest.mark.slow
def test_toy_fmus_of_the_master_tests_carry_the_same_guard(tmp_path: Path) -> None:
    """The master's toy FMUs ship ``fmus/common/exit_guard.py`` and call it as the units do: the
    stock ``ecos`` CLI, which exits normally, runs them in the engine tests."""
    fmus = toy.build_toy_fmus(tmp_path / "fmus")
    script = tmp_path / "load_step_free.py"
    script.write_text(PLAIN_FMPY_SCRIPT)
    done = subprocess.run(
        [sys.executable, str(script), *map(str, fmus.values())],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=tmp_path,
    )
    assert done.returncode == 0, done.stderr[-3000:]
    assert done.stdout.strip().splitlines()[-1] == f"mapped after free: {len(fmus)}", done.stdout
