"""FMI API calls a careless host makes, in both builds of every unit: time running backwards, a
corrupt deserialised state, outputs read before initialization ends."""

from __future__ import annotations

import json
import math
import struct

import pytest
from fmpy.fmi1 import FMICallException
from native_support import NATIVE_MODELS

from master.errors import FMUError
from master.execution import open_fmu

BUILDS = ("pythonfmu", "native")


def _fmu(fmu_path, native_fmu, model: str, build: str):
    return fmu_path(model) if build == "pythonfmu" else native_fmu(model)


def _refusals(fmu, words: str) -> list[str]:
    return [m for m in fmu.log if words in m]


@pytest.mark.parametrize("model", NATIVE_MODELS)
def test_a_step_from_nan_or_from_the_past_is_refused_with_the_same_message_in_both_builds(
    fmu_path, native_fmu, model
):
    messages = {}
    for build in BUILDS:
        with open_fmu(_fmu(fmu_path, native_fmu, model, build)) as fmu:
            fmu.initialize(0.0, 1.0)
            fmu.fmu.doStep(0.0, 1e-3)
            fmu.fmu.doStep(1e-3, 1e-3)
            for start in (math.nan, 1e-3, -math.inf):  # t has reached 2 ms
                with pytest.raises(FMICallException, match="discard"):
                    fmu.fmu.doStep(start, 1e-3)
            fmu.fmu.doStep(2e-3 - 1e-18, 1e-3)  # rounding of the host's own time is no step back
            messages[build] = [m.split("] ", 1)[-1] for m in _refusals(fmu, "currentCommunicationPoint")]
    assert len(messages["native"]) == 3, messages
    assert "currentCommunicationPoint = nan is invalid: it must be a finite number" in messages["native"][0]
    assert "currentCommunicationPoint = 0.001 is invalid: it must be >= 0.002 s" in messages["native"][1]
    strip = [m.split(": ", 1)[-1] for m in messages["native"]]
    assert strip == [m.split(": ", 1)[-1] for m in messages["pythonfmu"]]


def _corrupt_native(data: bytes) -> bytes:
    """The first state of a native serialized FMU state set to NaN (88-byte header, then the
    instance block: time and a flag in 16 bytes, then x)."""
    corrupt = bytearray(data)
    corrupt[88 + 16 : 88 + 24] = struct.pack("<d", math.nan)
    return bytes(corrupt)


def _corrupt_python(data: bytes) -> bytes:
    """pythonfmu serialises the adapter's state as JSON, which reads NaN back as a number."""
    state = json.loads(data.decode("utf-8"))
    state["x"][0] = math.nan
    return json.dumps(state).encode("utf-8")


@pytest.mark.parametrize("build", BUILDS)
@pytest.mark.parametrize("model", NATIVE_MODELS)
def test_a_deserialised_state_holding_nan_is_refused(fmu_path, native_fmu, model, build):
    with open_fmu(_fmu(fmu_path, native_fmu, model, build)) as fmu:
        fmu.initialize(0.0, 1.0)
        fmu.fmu.doStep(0.0, 1e-3)
        state = fmu.get_state()
        data = fmu.fmu.serializeFMUstate(state)
        corrupt = (_corrupt_native if build == "native" else _corrupt_python)(data)
        if build == "native":  # refused where it enters: fmi2DeSerializeFMUstate returns fmi2Error
            with pytest.raises(FMICallException, match="error"):
                fmu.fmu.deSerializeFMUstate(corrupt)
        else:  # pythonfmu cannot return fmi2Error: the instance refuses every step from then on
            fmu.set_state(fmu.fmu.deSerializeFMUstate(corrupt))
            with pytest.raises(FMICallException, match="discard"):
                fmu.fmu.doStep(1e-3, 1e-3)
        refused = [m for m in fmu.log if "cannot restore FMU state" in m and "= nan is invalid" in m]
        assert refused, list(fmu.log)
        fmu.free_state(state)


#: Per unit: parameters and inputs set in Initialization Mode that change the initial outputs, and
#: what one output must then be (a formula of the values set).
INITIAL = {
    # the static load carried by the spindle (no imbalance: the hub force is the load)
    "Tire": ({"Fz_static": 7277.0, "counterbalance_mass": 0.0}, {}, ("Fz_hub", 7277.0)),
    "PlaybackTire": ({"Fz_static": 7277.0, "counterbalance_mass": 0.0}, {}, ("Fz_hub", 7277.0)),
    # the mean filter starts at the initial rack force
    "Steering": ({}, {"F_rack": 250.0}, ("F_rack_amplitude", 0.0)),
    # the design equilibrium is the static equilibrium under the set load: the hub is at rest there
    "Suspension": ({"Fz_static": 7277.0}, {"Fz_hub": 7277.0}, ("z_hub", 0.0)),
}


@pytest.mark.parametrize("build", BUILDS)
@pytest.mark.parametrize("model", NATIVE_MODELS)
def test_outputs_read_in_initialization_mode_follow_the_parameters_and_inputs_set(
    fmu_path, native_fmu, model, build
):
    """They were the start values of the modelDescription (Fz_hub 6500 N with Fz_static = 7277 N)."""
    parameters, inputs, (name, expected) = INITIAL[model]
    with open_fmu(_fmu(fmu_path, native_fmu, model, build)) as fmu:
        names = [v.name for v in fmu.description.modelVariables if v.causality in ("output", "local")]
        fmu.setup(0.0, 1.0)
        fmu.set({**parameters, **inputs})
        during = dict(zip(names, fmu.get(names), strict=True))
        fmu.exit_initialization()
        after = dict(zip(names, fmu.get(names), strict=True))
    assert during == after
    assert during[name] == pytest.approx(expected, abs=1e-9)
    if model == "Steering":
        assert during["F_rack_mean"] == 250.0


@pytest.mark.parametrize("build", BUILDS)
@pytest.mark.parametrize("model", NATIVE_MODELS)
def test_outputs_read_in_initialization_mode_with_a_bad_parameter_are_no_number(
    fmu_path, native_fmu, model, build
):
    """The native build refuses the read (fmi2Error); the pythonfmu build, which cannot, returns NaN
    (never a plausible stale value); both say why."""
    with open_fmu(_fmu(fmu_path, native_fmu, model, build)) as fmu:
        output = next(v.name for v in fmu.description.modelVariables if v.causality == "output")
        fmu.setup(0.0, 1.0)
        bad = {"Tire": "R", "PlaybackTire": "R", "Suspension": "max_substep", "Steering": "Isw"}[model]
        fmu.set({bad: -1.0}, check=False)
        if build == "native":
            with pytest.raises(Exception, match="fmi2GetReal returned fmi2Error"):
                fmu.get([output])
        else:
            assert math.isnan(fmu.get([output])[0])
        assert any("cannot be computed in Initialization Mode" in m and "is invalid" in m for m in fmu.log)


@pytest.mark.parametrize("build", BUILDS)
def test_a_start_time_that_is_no_number_is_refused(fmu_path, native_fmu, build):
    """The native build refuses fmi2SetupExperiment (fmi2Error); pythonfmu, which cannot, fails the
    initialization with the same words."""
    with open_fmu(_fmu(fmu_path, native_fmu, "Tire", build)) as fmu:
        if build == "native":
            with pytest.raises(Exception, match="fmi2SetupExperiment returned fmi2Error"):
                fmu.setup(math.nan, None)
        else:
            fmu.setup(math.nan, None)
            fmu.exit_initialization()
            with pytest.raises(FMICallException, match="discard"):
                fmu.fmu.doStep(0.0, 1e-3)
        assert any("startTime = nan is invalid: it must be a finite number" in m for m in fmu.log), list(
            fmu.log
        )


@pytest.mark.parametrize("build", BUILDS)
def test_an_amplitude_start_past_its_limit_is_refused_and_no_infinite_variance_is_read(
    fmu_path, native_fmu, build
):
    """A fuzz finding (fuzz/regressions/Steering): F_rack_amplitude_start had no upper limit, so
    1e300 set after fmi2Reset gave an initial F_rack_variance of 0.5 * 1e600 = inf, which the native
    build then returned with fmi2OK. The start is now at most half F_rack_amplitude's range."""
    with open_fmu(_fmu(fmu_path, native_fmu, "Steering", build)) as fmu:
        fmu.initialize(0.0, 1.0)
        fmu.fmu.reset()
        fmu.setup(0.0, 1.0)
        fmu.set({"F_rack_amplitude_start": 1e300}, check=False)
        try:
            fmu.exit_initialization()
            fmu.fmu.doStep(0.0, 1e-3)
        except (FMICallException, FMUError):
            pass  # native: exit refused; pythonfmu: the step refused
        else:
            pytest.fail("a start of 1e300 N was taken")
        try:
            (variance,) = fmu.get(["F_rack_variance"])
        except Exception:  # noqa: BLE001 - a refused read is no value returned
            variance = 0.0
        assert math.isfinite(variance) and variance <= 1e10
        assert any(
            "F_rack_amplitude_start = 1e+300 is invalid: it must be <= 50000 N" in m for m in fmu.log
        ), list(fmu.log)


@pytest.mark.parametrize("build", BUILDS)
def test_a_logged_percent_sign_reads_as_one_in_the_masters_log(fmu_path, native_fmu, build):
    """An FMU writes the '%' of an instance name as '%%' (its message is a printf format); the
    master's log shows what printf prints, the name as given."""
    with open_fmu(_fmu(fmu_path, native_fmu, "Tire", build), name="FL%s") as fmu:
        fmu.initialize(0.0, 1.0)
        with pytest.raises(FMICallException):
            fmu.fmu.doStep(math.nan, 1e-3)
        refusals = _refusals(fmu, "currentCommunicationPoint")
    assert refusals and all("FL%s" in m and "%%" not in m for m in refusals), refusals


#: Parameters of default 0 that had no upper limit (a zero default gets none from its scale,
#: fmus/common/variables.py), with the limit each has now: (model, name, limit, its unit).
ZERO_DEFAULT_LIMITS = [
    ("Tire", "runout_amplitude", 0.01, "m"),
    ("Tire", "R1H", 5000.0, "N"),
    ("Tire", "T1H", 5000.0, "N"),
    ("PlaybackTire", "runout_amplitude", 0.01, "m"),
    *(("PlaybackTire", name, 2500.0, "N") for name in ("Fx1", "Fz1", "Fx2", "Fz2")),
    ("PlaybackTire", "radial_damping", 1e5, "N.s/m"),
    ("Suspension", "Ctr", 1e5, "N.s/m"),
    ("Steering", "hand_inertia", 1.0, "kg.m2"),
    ("Steering", "hand_damping", 1000.0, "N.m.s/rad"),
    ("Steering", "hand_stiffness", 1e6, "N.m/rad"),
    ("Steering", "F_rack_amplitude_start", 5e4, "N"),
]


@pytest.mark.parametrize("build", BUILDS)
@pytest.mark.parametrize(("model", "name", "limit", "unit"), ZERO_DEFAULT_LIMITS)
def test_a_zero_default_parameter_past_its_limit_is_refused_naming_it(
    fmu_path, native_fmu, build, model, name, limit, unit
):
    """Ten times the limit: refused (native: at initialization; pythonfmu: its step) with the
    parameter and its limit named; the limit itself is taken."""
    for value, taken in ((limit, True), (10 * limit, False)):
        with open_fmu(_fmu(fmu_path, native_fmu, model, build)) as fmu:
            fmu.setup(0.0, 1.0)
            fmu.set({name: value}, check=False)
            try:
                fmu.exit_initialization()
                fmu.fmu.doStep(0.0, 1e-3)
                refused = False
            except (FMICallException, FMUError):
                refused = True
            words = [m for m in fmu.log if f"{name} = " in m and "is invalid" in m]
        if taken:
            assert not words, words
        else:
            assert refused and any(f"it must be <= {limit:g} {unit}" in m for m in words), list(fmu.log)
