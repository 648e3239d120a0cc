"""The declared direct feed-through of every output, checked by finite differences through FMPy.

Each FMU's ``<ModelStructure><Outputs>`` says which inputs each output depends on at a
communication point (generated from the derivation, fmus/common/feedthrough.py). Here both builds
of every unit are driven to random states; at each state every input is perturbed in turn and
every output read again without a step. An output declared independent of an input must not
change at all (bit for bit); one declared dependent must change at some state, with the
defaults or with one of the parameter changes below that switch the term on. An input declared
to enter linearly (kind ``constant``, ``fixed``, ``tunable``) must do so: twice the perturbation
gives twice the change, with one factor at every state (and, for ``constant``, in every case).
"""

from __future__ import annotations

import shutil
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

from fmus.packaging import native_fmu
from nibble import dist
from nibble.defaults import NATIVE_DIST

MODELS = ("Tire", "Suspension", "Steering", "PlaybackTire")
#: Parameter changes that switch on a term the defaults leave out, so that every declared
#: dependency is seen: the tire's slip without lag feeds the toe, the contact velocity and the
#: speed through (the defaults relax it over 0.45 m); its run-out makes the road force depend on
#: the spin rate; the suspension's tie-rod damper makes the tie-rod force follow the rack
#: velocity; the playback tire's radial damper its hub velocity.
ACTIVATING: dict[str, tuple[dict[str, float], ...]] = {
    "Tire": ({"relaxation_length": 0.0}, {"runout_amplitude": 1e-3}),
    "Suspension": ({"Ctr": 2000.0},),
    "Steering": (),
    "PlaybackTire": ({"radial_damping": 500.0},),
}
#: Typical size of an input's excursion in a nibble run, by unit (sub-millimetre hub motion,
#: milliradian toe, hundreds of newtons of force variation).
SCALE = {"m": 1e-3, "m/s": 0.05, "m/s2": 5.0, "rad": 1e-3, "rad/s": 0.05, "N": 100.0, "N.m": 10.0}
STATES = 4  # random states per case
STEPS = 5  # communication steps between two states


@pytest.fixture(scope="module")
def builds(fmu_path: Callable[[str], Path]) -> dict[str, dict[str, Path]]:
    """model -> {"pythonfmu": path, "native": path} (native only with a C compiler)."""
    found = {}
    for model in MODELS:
        found[model] = {"pythonfmu": fmu_path(model)}
        if native_fmu.compiler() is not None:
            unit = next(u for u in native_fmu.native_units() if u.model_identifier == model)
            target = NATIVE_DIST / f"{model}.fmu"
            if not target.exists() or target.stat().st_mtime < found[model]["pythonfmu"].stat().st_mtime:
                dist.build_native_fmu(unit)
            found[model]["native"] = target
    return found


def declared(path: Path) -> dict[str, dict[str, str]]:
    """Output name -> {input name: dependenciesKind} as the modelDescription declares them."""
    md = read_model_description(str(path))
    return {
        u.variable.name: {v.name: k for v, k in zip(u.dependencies, u.dependenciesKind, strict=True)}
        for u in md.outputs
    }


class Probe:
    """One instance of an FMU with a parameter change, driven through FMPy."""

    def __init__(self, path: Path, unzipped: str, parameters: dict[str, float], seed: int) -> None:
        md = read_model_description(str(path))
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.inputs = [v for v in md.modelVariables if v.causality == "input"]
        self.outputs = [v.name for v in md.modelVariables if v.causality == "output"]
        self.step = float(md.defaultExperiment.stepSize)
        self.rng = np.random.default_rng(seed)
        self.fmu = FMU2Slave(
            guid=md.guid,
            unzipDirectory=unzipped,
            modelIdentifier=md.coSimulation.modelIdentifier,
            instanceName="probe",
        )
        self.fmu.instantiate()
        self.fmu.setupExperiment(startTime=0.0)
        for name, value in parameters.items():
            self.fmu.setReal([self.vr[name]], [value])
        self.fmu.enterInitializationMode()
        self.fmu.exitInitializationMode()
        self.time = 0.0

    def random_inputs(self) -> np.ndarray:
        start = np.array([float(v.start) for v in self.inputs])
        scale = np.array([SCALE[v.unit] for v in self.inputs])
        return start + scale * self.rng.standard_normal(len(self.inputs))

    def set_inputs(self, u: np.ndarray) -> None:
        self.fmu.setReal([self.vr[v.name] for v in self.inputs], list(u))

    def read(self) -> np.ndarray:
        return np.array(self.fmu.getReal([self.vr[n] for n in self.outputs]))

    def advance(self) -> None:
        for _ in range(STEPS):
            self.set_inputs(self.random_inputs())
            self.fmu.doStep(currentCommunicationPoint=self.time, communicationStepSize=self.step)
            self.time += self.step

    def close(self) -> None:
        self.fmu.terminate()
        self.fmu.freeInstance()


def responses(probe: Probe) -> Iterator[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """At each random state: (outputs y0, changes for +delta per input, for +2 delta per input)."""
    for _ in range(STATES):
        probe.advance()
        u0 = probe.random_inputs()
        probe.set_inputs(u0)  # new samples of now: also restarts the tire's held hub path
        y0 = probe.read()
        delta = 0.1 * np.array([SCALE[v.unit] for v in probe.inputs])
        once, twice = [], []
        for i in range(len(u0)):
            changed = []
            for factor in (1.0, 2.0):
                u = u0.copy()
                u[i] += factor * delta[i]
                probe.set_inputs(u)
                changed.append(probe.read() - y0)
            probe.set_inputs(u0)
            assert np.array_equal(probe.read(), y0)  # the outputs are a function of state and inputs
            once.append(changed[0] / delta[i])
            twice.append(changed[1] / delta[i])
        yield y0, np.array(once), np.array(twice)


@pytest.mark.parametrize("build", ["pythonfmu", "native"])
@pytest.mark.parametrize("model", MODELS)
def test_declared_dependencies_match_finite_differences(builds, model, build, tmp_path):
    if build not in builds[model]:
        pytest.skip("no C compiler: no native build")
    path = builds[model][build]
    dependencies = declared(path)
    unzipped = extract(str(path), unzipdir=str(tmp_path / "fmu"))
    seen: dict[tuple[str, str], bool] = {}
    constant_factors: dict[tuple[str, str], set[float]] = {}
    try:
        for case, parameters in enumerate(({}, *ACTIVATING[model])):
            probe = Probe(path, unzipped, parameters, seed=case)
            try:
                inputs = [v.name for v in probe.inputs]
                slopes = []
                for y0, once, twice in responses(probe):
                    for i, name in enumerate(inputs):
                        for j, output in enumerate(probe.outputs):
                            kind = dependencies[output].get(name)
                            if kind is None:
                                assert once[i, j] == 0.0 and twice[i, j] == 0.0, (
                                    f"{output} changes with {name} but declares no dependency on it"
                                )
                                continue
                            seen[output, name] = seen.get((output, name), False) or once[i, j] != 0.0
                            if kind != "dependent":  # linear: twice the step, twice the change
                                tolerance = 1e-9 * (1.0 + abs(y0[j])) / (0.1 * SCALE[probe.inputs[i].unit])
                                assert twice[i, j] == pytest.approx(2.0 * once[i, j], abs=tolerance)
                    slopes.append(once)
                for i, name in enumerate(inputs):
                    for j, output in enumerate(probe.outputs):
                        kind = dependencies[output].get(name)
                        if kind in ("constant", "fixed", "tunable"):  # one factor at every state
                            values = [s[i, j] for s in slopes]
                            assert values == pytest.approx([values[0]] * len(values), rel=1e-6, abs=1e-9)
                            if kind == "constant":
                                constant_factors.setdefault((output, name), set()).add(round(values[0], 9))
            finally:
                probe.close()
    finally:
        shutil.rmtree(unzipped, ignore_errors=True)
    unseen = sorted(f"{output} <- {name}" for (output, name), changed in seen.items() if not changed)
    assert not unseen, f"declared but never seen to feed through: {unseen}"
    assert all(len(v) == 1 for v in constant_factors.values()), constant_factors


def test_both_builds_declare_the_same_structure(builds):
    for model, paths in builds.items():
        if "native" in paths:
            assert declared(paths["native"]) == declared(paths["pythonfmu"]), model
