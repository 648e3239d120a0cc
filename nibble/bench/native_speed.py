"""Time per communication step of each unit: pythonfmu build against native build.

Both FMUs run in the same small C host (``nibble/bench/fmi_host.c``): two instances stepped
alternately with the inputs held, timed around ``fmi2SetReal`` + ``fmi2DoStep``, as an FMI engine
(Ecos, libcosim) drives them. The figure is CPU time of the host process per step, so other load
on the machine does not count; the wall time is reported too. The pythonfmu FMU needs the
host environment of :mod:`nibble.hostenv` (LD_PRELOAD etc.), the native one an empty environment.

Run ``python -m nibble.bench.native_speed`` for the table (dist/ and dist/native/ must be built).
"""

from __future__ import annotations

import argparse
import math
import subprocess
import tempfile
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from fmus.packaging.native_fmu import FMI2_HEADERS, compiler
from master.safety import read_xml, safe_extract

from ..defaults import DIST, NATIVE_DIST

InputFunction = Callable[[float], Mapping[str, float]]
HOST_SOURCE = Path(__file__).with_name("fmi_host.c")


@dataclass(frozen=True)
class SpeedCase:
    model: str
    parameters: Mapping[str, float]
    inputs: InputFunction  # sampled at t = 0.1 s and held


#: A representative excitation per unit (the 28 g / 75 mph case's signal levels).
CASES = (
    SpeedCase(
        "Tire",
        {"imbalance_mass": 0.028},
        lambda t: {
            "speed": 33.528,
            "x_hub": 1e-4 * math.sin(87.8 * t),
            "vx_hub": 8.78e-3 * math.cos(87.8 * t),
        },
    ),
    SpeedCase(
        "Suspension",
        {},
        lambda t: {"Fx_hub": 80.0 * math.sin(87.8 * t), "Fz_hub": 6500.0 + 60.0 * math.sin(87.8 * t)},
    ),
    SpeedCase("Steering", {}, lambda t: {"F_rack": 60.0 * math.sin(87.8 * t)}),
    SpeedCase("PlaybackTire", {"Fx1": 60.0}, lambda t: {"speed": 33.528, "z_hub": 1e-4 * math.sin(87.8 * t)}),
)


def compile_host(target: Path, windows_compiler: str | None = None) -> Path:
    """Compile the C host to ``target``; for Windows with ``windows_compiler`` (mingw-w64)."""
    cc = windows_compiler or compiler()
    if cc is None:
        raise RuntimeError("no C compiler: cannot build the FMI test host")
    command = [cc, "-std=c99", "-O2", "-Wall", "-Wextra", f"-I{FMI2_HEADERS}", "-o", str(target)]
    if windows_compiler is None:
        command += ["-D_POSIX_C_SOURCE=200112L", str(HOST_SOURCE), "-ldl"]
    else:
        command += [str(HOST_SOURCE)]
    subprocess.run(command, check=True)
    return target


@dataclass(frozen=True)
class HostRun:
    wall_per_step: float  # s
    cpu_per_step: float  # s
    outputs: dict[int, dict[int, float]]  # instance -> value reference -> value at the end
    #: with ``trace``: value reference -> its value after each step (the first instance)
    trace: dict[int, list[float]] = field(default_factory=dict)


def run_in_host(
    host: Path,
    fmu_dir: Path,
    parameters: Mapping[str, float],
    inputs: Mapping[str, float],
    steps: int,
    env: Mapping[str, str],
    library: Path | str | None = None,
    step: float = 1e-3,
    trace: bool = False,
    runner: Sequence[str] = (),
) -> HostRun:
    """Run the unpacked FMU ``fmu_dir`` (or another ``library`` built from it) in the C host;
    ``runner`` starts the host (e.g. wine for a Windows host and DLL)."""
    root = read_xml(fmu_dir / "modelDescription.xml")
    model = root.find("CoSimulation").get("modelIdentifier")
    variables = list(root.find("ModelVariables"))
    vrs = {v.get("name"): v.get("valueReference") for v in variables}
    args = [f"{vrs[k]}={float(v)!r}" for k, v in parameters.items()]
    args += ["--", *(f"{vrs[k]}={float(v)!r}" for k, v in inputs.items())]
    args += [f"out={v.get('valueReference')}" for v in variables if v.get("causality") == "output"]
    library = library or fmu_dir / "binaries" / "linux64" / f"{model}.so"
    command = [*runner, str(host), str(library), root.get("guid"), str(steps), repr(step), *args]
    command += ["trace"] if trace else []
    # Output to files, not pipes: under wine, the services it starts would hold a pipe open.
    with tempfile.TemporaryFile("w+") as out, tempfile.TemporaryFile("w+") as err:
        done = subprocess.run(command, stdout=out, stderr=err, env=dict(env), timeout=600)
        out.seek(0)
        err.seek(0)
        lines, stderr = out.read().splitlines(), err.read()
    timings = {}
    for line in lines:
        key, _, value = line.partition(" ")
        if key in ("us_per_step", "cpu_us_per_step"):
            timings[key] = float(value)
    if done.returncode != 0 and len(timings) < 2:
        raise RuntimeError(f"{model} in the C host failed ({done.returncode}):\n{stderr[-2000:]}")
    outputs: dict[int, dict[int, float]] = {0: {}, 1: {}}
    traced: dict[int, list[float]] = {}
    for line in lines:
        if line.startswith("instance "):
            _, k, _, vr, value = line.split()
            outputs[int(k)][int(vr)] = float(value)
        elif line.startswith("step "):
            _, _, _, vr, value = line.split()
            traced.setdefault(int(vr), []).append(float(value))
    return HostRun(1e-6 * timings["us_per_step"], 1e-6 * timings["cpu_us_per_step"], outputs, traced)


def unit_times(host: Path, fmu: Path, case: SpeedCase, steps: int, env: Mapping[str, str]) -> HostRun:
    with tempfile.TemporaryDirectory(prefix="nibble_speed_") as tmp:
        safe_extract(fmu, Path(tmp))
        return run_in_host(host, Path(tmp), case.parameters, case.inputs(0.1), steps, env)


def compare(
    cases: tuple[SpeedCase, ...] = CASES,
    reference_dist: Path = DIST,
    native_dist: Path = NATIVE_DIST,
    reference_steps: int = 500,
    native_steps: int = 20000,
) -> list[dict[str, float | str]]:
    """One row per unit with a native build: CPU and wall microseconds per step, speed-ups."""
    from ..hostenv import merged_environment

    rows = []
    with tempfile.TemporaryDirectory(prefix="nibble_host_") as tmp:
        host = compile_host(Path(tmp) / "fmi_host")
        for case in cases:
            native = native_dist / f"{case.model}.fmu"
            if not native.exists():
                continue
            python = unit_times(
                host, reference_dist / f"{case.model}.fmu", case, reference_steps, merged_environment()
            )
            fast = unit_times(host, native, case, native_steps, {})
            rows.append(
                {
                    "model": case.model,
                    "pythonfmu_cpu_us": 1e6 * python.cpu_per_step,
                    "native_cpu_us": 1e6 * fast.cpu_per_step,
                    "cpu_speedup": python.cpu_per_step / fast.cpu_per_step,
                    "pythonfmu_wall_us": 1e6 * python.wall_per_step,
                    "native_wall_us": 1e6 * fast.wall_per_step,
                    "wall_speedup": python.wall_per_step / fast.wall_per_step,
                }
            )
    return rows


def table(rows: list[dict[str, float | str]]) -> str:
    lines = [
        "| unit | pythonfmu [us CPU] | native [us CPU] | speed-up "
        "| pythonfmu [us wall] | native [us wall] | speed-up |",
        "| --- | ---: | ---: | ---: | ---: | ---: | ---: |",
    ]
    for r in rows:
        lines.append(
            f"| {r['model']} | {r['pythonfmu_cpu_us']:.1f} | {r['native_cpu_us']:.2f} "
            f"| {r['cpu_speedup']:.0f}x | {r['pythonfmu_wall_us']:.1f} | {r['native_wall_us']:.2f} "
            f"| {r['wall_speedup']:.0f}x |"
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.parse_args(argv)
    print(table(compare()))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
