"""Class 8: one error convention. Every numeric option of run, sweep, sensitivity, calibrate and
report is checked for finiteness and range where it is read, and a refusal names the option and
its limits (exit status 2, no traceback, nothing run); a parameter outside what its FMU declares
is refused naming the parameter and the limit, without advice about the step; the min/max each
modelDescription declares is what the unit itself enforces (the bound accepted, the next double
beyond it refused, by the pythonfmu and the native build); each FMU log line is shown once; a run
that diverges or fails exits with 1 and says so."""

from __future__ import annotations

import math
import re
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import pytest
from reliability_support import csv_status, edited_ssp, fmu_with, pack, unpack

REPO = Path(__file__).resolve().parents[2]
NATIVE_SSP = REPO / "dist" / "FrontCorner-native.ssp"
SPEED_LIMIT = "<= 223.694 mph"  # 100 m/s, what the tires accept

#: (command line, what the refusal must say: the option as given and its limits)
BAD_OPTIONS = [
    (["run", "--duration", "inf"], "--duration = inf: must be a finite number > 0 s"),
    (["run", "--step", "nan"], "--step = nan: must be a finite number > 0 s"),
    (["run", "--duration", "-2"], "--duration = -2: must be a finite number > 0 s"),
    (["run", "--step", "0"], "--step = 0: must be a finite number > 0 s"),
    (["run", "--speed-mph", "300"], f"--speed-mph = 300: must be a finite number >= 0 and {SPEED_LIMIT}"),
    (["run", "--speed-mph", "-1"], "--speed-mph = -1: must be a finite number >= 0"),
    (["run", "--imbalance-g", "1500"], "--imbalance-g = 1500: must be a finite number >= 0 and <= 1000 g"),
    (
        ["run", "--imbalance-g", "fifty"],
        "--imbalance-g = 'fifty': must be a finite number >= 0 and <= 1000 g",
    ),
    (["sweep", "--runup", "40:300:2"], f"--runup end = 300: must be a finite number >= 0 and {SPEED_LIMIT}"),
    (["sweep", "--runup", "40:80"], "--runup = 40:80: expected start_mph:end_mph:duration_s or 'none'"),
    (["sweep", "--runup", "40:80:-1"], "--runup duration = -1: must be a finite number > 0 s"),
    (["sweep", "--speeds-mph", "60:1e400:1"], "--speeds-mph = 1e400: must be a finite number >= 0"),
    (
        ["sweep", "--imbalances-g", "28,nan"],
        "--imbalances-g = nan: must be a finite number >= 0 and <= 1000 g",
    ),
    (["sweep", "--duration", "inf"], "--duration = inf: must be a finite number > 0 s"),
    (["sweep", "--workers", "-1"], "--workers = -1: must be a whole number >= 0"),
    (["sensitivity", "--step", "-0.001"], "--step = -0.001: must be a finite number > 0 s"),
    (
        ["sensitivity", "--speeds-mph", "70,250"],
        f"--speeds-mph = 250: must be a finite number >= 0 and {SPEED_LIMIT}",
    ),
    (["calibrate", "--bounds", "2:1"], "--bounds = 2:1: the lower bound must be below the upper"),
    (["calibrate", "--bounds", "0:10"], "--bounds = 0: must be a finite number > 0"),
    (["calibrate", "--bounds", "0.5:inf"], "--bounds = inf: must be a finite number > 0"),
    (["calibrate", "--max-nfev", "0"], "--max-nfev = 0: must be a whole number >= 1"),
    (["report", "--duration", "nan"], "--duration = nan: must be a finite number > 0 s"),
]


def _refused(done, *phrases: str) -> None:
    assert done.returncode == 2, done.output
    assert "Traceback" not in done.output, done.output
    for phrase in phrases:
        assert phrase in done.stderr, done.stderr
    assert "smaller step" not in done.output  # the step is not what is wrong


@pytest.mark.parametrize(("arguments", "message"), BAD_OPTIONS, ids=[" ".join(a) for a, _ in BAD_OPTIONS])
def test_a_bad_numeric_option_is_refused_naming_it_and_its_limits(nibble_main, tmp_path, arguments, message):
    out = tmp_path / "out"
    done = nibble_main(*arguments, "--out", out)
    _refused(done, f"nibble {arguments[0]}: error: argument ", message)
    assert not out.exists()  # refused before anything ran


@pytest.mark.parametrize(
    ("setting", "message"),
    [
        # "> 0" declares ">= default / 1e6" (fmus/common/variables.py): 1.53 MN/m / 1e6
        ("suspension.Ktr=-1", "suspension.Ktr = -1.0 is invalid: it must be >= 1.53 N/m (declared minimum)"),
        (
            "steering.friction_model=2",
            "steering.friction_model = 2 is invalid: it must be <= 1 (declared maximum)",
        ),
        ("tire.relaxation_length=5.000000000000001", "tire.relaxation_length = 5.000000000000001 is invalid"),
        ("tire.counterbalance_mass=2", "tire.counterbalance_mass = 2.0 is invalid: it must be <= 1 kg"),
        ("tire.speed=1e9", "tire.speed = 1000000000.0 is invalid: it must be <= 100 m/s"),
        ("suspension.M_UA=nan", "--set 'suspension.M_UA=nan': the value must be a finite number"),
        ("suspension.no_such_thing=1", "component 'suspension' has no variable 'no_such_thing'"),
        (
            "suspension.M_ring=1000",
            "M_ring = 1000.0 is invalid: it must be < M_T = 52 kg",
        ),  # the unit's check
    ],
)
def test_a_parameter_outside_its_declared_range_is_bad_input_without_step_advice(
    nibble_main, tmp_path, setting, message
):
    done = nibble_main("run", "--set", setting, "--duration", "0.05", "--out", tmp_path / "run.csv")
    _refused(done, message)


def test_calibration_bounds_that_leave_a_parameters_declared_range_are_refused_before_any_run(
    nibble_main, tmp_path
):
    """A factor of 1e-9 on the friction stiffness would scale Kmesh2 below what the steering takes."""
    out = tmp_path / "calibration"
    done = nibble_main(
        "calibrate", "--bounds", "1e-9:10", "--workers", "0", "--duration", "0.1", "--out", out
    )
    _refused(
        done,
        "the calibration bound 1e-09 of friction_stiffness: steering.Kmesh2 = ",
        "N.m/rad (declared minimum)",
    )
    assert not (out / "cache").exists() or not list((out / "cache").glob("*.json"))  # nothing computed
    assert not out.exists()  # refused before the output folder was made


@pytest.mark.parametrize(
    ("arguments", "message"),
    [
        (["--measured", "missing.csv"], "the measured table missing.csv cannot be read: No such file"),
        (["--bounds", "1e-9:10"], "the calibration bound 1e-09 of friction_stiffness"),
    ],
)
def test_a_refused_calibration_keeps_the_earlier_fit(nibble_main, tmp_path, arguments, message):
    out = tmp_path / "calibration"
    out.mkdir()
    earlier = {name: f"earlier fit {name}" for name in ("calibration.json", "calibration.md")}
    for name, text in earlier.items():
        (out / name).write_text(text)
    done = nibble_main(
        "calibrate", *arguments, "--workers", "0", "--duration", "0.1", "--out", out, cwd=tmp_path
    )
    _refused(done, message)
    assert {name: (out / name).read_text() for name in earlier} == earlier


# --- what each modelDescription declares is what the unit enforces --------------------------------

#: (component, variable, bound): Real parameters and an Integer one of each unit, lower and upper
#: bounds, and a held input (the speed, set at the start like a parameter).
SAMPLE = [
    ("tire", "relaxation_length", "max"),
    ("tire", "speed", "max"),
    ("tire", "cvz", "min"),
    ("tire", "counterbalance_mass", "max"),
    ("suspension", "Ktr", "min"),
    ("suspension", "max_substep", "max"),
    ("steering", "opposite_tie_rod_direction", "min"),
    ("steering", "friction_model", "min"),
    ("steering", "friction_model", "max"),
]
FMU_OF = {"tire": "Tire", "suspension": "Suspension", "steering": "Steering"}


def _description(ssp: Path, component: str) -> bytes:
    with (
        zipfile.ZipFile(ssp) as archive,
        zipfile.ZipFile(archive.open(f"resources/{FMU_OF[component]}.fmu")) as fmu,
    ):
        return fmu.read("modelDescription.xml")


def _declared(ssp: Path, component: str, name: str, bound: str) -> tuple[str, float]:
    """(FMI type, declared bound) of a variable, read from the FMU's modelDescription."""
    root = ET.fromstring(_description(ssp, component))
    variable = next(v for v in root.iter("ScalarVariable") if v.get("name") == name)
    typed = next(iter(variable))
    return typed.tag, (int if typed.tag == "Integer" else float)(typed.get(bound))


def _without_declared_limits(ssp: Path, tmp_path: Path, name: str) -> Path:
    """The SSP with every min/max removed from its FMUs' modelDescriptions: the master checks
    nothing, so what is refused is refused by the unit itself."""
    folder = unpack(ssp, tmp_path / f"{name}-members")
    for fmu in (folder / "resources").glob("*.fmu"):
        with zipfile.ZipFile(fmu) as zf:
            description = zf.read("modelDescription.xml")
        bare = re.sub(rb' (min|max)="[^"]*"', b"", description)
        fmu_with(fmu, fmu.with_suffix(".tmp"), {"modelDescription.xml": bare}).replace(fmu)
    return pack(folder, tmp_path / f"{name}.ssp")


@pytest.fixture(params=["pythonfmu", "native"])
def build(request, front_corner) -> Path:
    if request.param == "native":
        if not NATIVE_SSP.exists():
            pytest.skip("dist/FrontCorner-native.ssp missing: `nibble build` with a C compiler")
        return NATIVE_SSP
    return front_corner


def _just_outside(kind: str, value: float, bound: str) -> float:
    if kind == "Integer":
        return value - 1 if bound == "min" else value + 1
    return math.nextafter(value, -math.inf if bound == "min" else math.inf)


@pytest.mark.slow
def test_each_units_declared_limits_are_what_it_enforces(nibble_main, tmp_path, build):
    bare = _without_declared_limits(build, tmp_path, "bare")
    declared = {(c, n, b): _declared(build, c, n, b) for c, n, b in SAMPLE}
    # every bound at once (an Integer at its lower one): accepted by the units, the run goes through
    at_bounds = {f"{c}.{n}": v for (c, n, b), (kind, v) in declared.items() if kind == "Real" or b == "min"}
    flags = [x for key, value in at_bounds.items() for x in ("--set", f"{key}={value!r}")]
    done = nibble_main(
        "run", "--system", bare, *flags, "--duration", "0.004", "--out", tmp_path / "inside.csv"
    )
    assert done.returncode == 0 and "is invalid" not in done.output, done.output
    # each bound crossed by the least step there is: refused by the unit, naming it and the bound
    for (component, name, bound), (kind, value) in declared.items():
        outside = _just_outside(kind, value, bound)
        setting = f"{component}.{name}={outside!r}"
        done = nibble_main(
            "run", "--system", bare, "--set", setting, "--duration", "0.004", "--out", tmp_path / "out.csv"
        )
        assert done.returncode == 2, (setting, done.output)
        refusal = f"{name} = {outside!r} is invalid: it must be "
        assert refusal in done.stderr and "Traceback" not in done.stderr, (setting, done.stderr)
        limit = done.stderr.split(refusal, 1)[1].splitlines()[0]
        assert f"{value:g}" in limit or kind == "Integer", (setting, limit)  # Integers: "one of [0, 1]"
        assert done.stderr.count(refusal) == 1  # the FMU's log line once


def test_a_unit_refusing_a_step_is_shown_once_and_the_run_fails(nibble_main, tmp_path, build):
    """At a 50 ms step the coupling goes unstable; without the SSD's force ranges (which would stop
    it as diverged) and the declared input limits (which the master would check), the suspension
    refuses the step that would take its linkage beyond its physical range: one FMU log line, the
    run ends diverged (the unit named the divergence), exit status 1."""
    bare = _without_declared_limits(build, tmp_path, "bare")
    ssp = edited_ssp(bare, tmp_path, lambda ssd: re.sub(r"\s*<nibble:Range [^>]*/>", "", ssd), "no-ranges")
    out = tmp_path / "run.csv"
    done = nibble_main("run", "--system", ssp, "--step", "0.05", "--duration", "2", "--out", out)
    assert done.returncode == 1, done.output
    assert "component 'suspension': fmi2DoStep returned fmi2Discard at t = " in done.stderr
    lines = [line for line in done.output.splitlines() if "outside its physical range [" in line]
    assert len(lines) == 1 and "the step would take " in lines[0], done.output
    assert csv_status(out).startswith("diverged") and "Traceback" not in done.output


@pytest.mark.parametrize("command", ["run", "sweep"])
def test_a_run_that_diverges_exits_with_1_and_says_so(nibble_main, tmp_path, command):
    common = ["--step", "0.05", "--duration", "2"]
    if command == "run":
        out = tmp_path / "run.csv"
        done = nibble_main("run", *common, "--out", out)
        assert csv_status(out).startswith("diverged")
    else:
        grid = ["--speeds-mph", "75", "--imbalances-g", "28", "--runup", "none", "--workers", "0"]
        done = nibble_main("sweep", *grid, *common, "--out", tmp_path / "sweep")
        assert "1 failed or diverged" in done.stdout
    assert done.returncode == 1, done.output
    assert "Traceback" not in done.output
    if command == "run":
        assert (
            "The run has diverged" in done.stderr and "try a smaller step" in done.stderr
        )  # advice that fits
