"""The work of one fmi2DoStep is bounded in both builds (fmus/common/contract.md, "Work per
step"): a 1e4 s step ran 21-29 s and a 1 ms step with max_substep at 1e-9 s ran 2.4 s before. The
wall time of accepted steps is measured by nibble/bench/step_bound.py, not asserted here."""

from __future__ import annotations

import pytest
from fmpy.fmi1 import FMICallException
from native_support import NATIVE_MODELS

from fmus.registry import unit
from master.errors import FMUError
from master.execution import open_fmu

BUILDS = ("pythonfmu", "native")
#: The units whose step is split into substeps of their max_substep parameter.
SUBSTEPPED = [m for m in NATIVE_MODELS if any(p.name == "max_substep" for p in unit(m).model.PARAMETERS)]


def _fmu(fmu_path, native_fmu, model: str, build: str):
    return fmu_path(model) if build == "pythonfmu" else native_fmu(model)


@pytest.mark.parametrize("build", BUILDS)
@pytest.mark.parametrize("model", NATIVE_MODELS)
def test_a_step_longer_than_the_declared_maximum_is_refused_at_once(fmu_path, native_fmu, model, build):
    longest = unit(model).model.MAX_COMMUNICATION_STEP
    with open_fmu(_fmu(fmu_path, native_fmu, model, build)) as fmu:
        fmu.initialize(0.0, 1.0)
        with pytest.raises(FMICallException, match="discard"):
            fmu.fmu.doStep(0.0, 1e4)
        assert any(
            "communicationStepSize = 10000.0 is invalid: it must be a finite number > 0 s and <= 0.1 s" in m
            for m in fmu.log
        ), list(fmu.log)
        fmu.fmu.doStep(0.0, longest)  # the longest accepted one


@pytest.mark.parametrize("build", BUILDS)
@pytest.mark.parametrize("model", SUBSTEPPED)
def test_a_max_substep_below_its_declared_minimum_is_refused_naming_it_and_the_limit(
    fmu_path, native_fmu, model, build
):
    with open_fmu(_fmu(fmu_path, native_fmu, model, build)) as fmu:
        if build == "native":
            with pytest.raises(FMUError, match="fmi2ExitInitializationMode returned fmi2Error"):
                fmu.initialize(0.0, 1.0, {"max_substep": 1e-9}, check=False)
        else:  # pythonfmu cannot return fmi2Error: initialization logs it and every step refuses
            fmu.initialize(0.0, 1.0, {"max_substep": 1e-9}, check=False)
            with pytest.raises(FMICallException, match="discard"):
                fmu.fmu.doStep(0.0, 1e-3)
        assert any("max_substep = 1e-09 is invalid: it must be >= 1e-05 s" in m for m in fmu.log), list(
            fmu.log
        )


@pytest.mark.parametrize("build", BUILDS)
@pytest.mark.parametrize("model", SUBSTEPPED)
def test_a_step_needing_more_substeps_than_the_cap_is_refused(fmu_path, native_fmu, model, build):
    cap = unit(model).model.MAX_SUBSTEPS
    with open_fmu(_fmu(fmu_path, native_fmu, model, build)) as fmu:
        fmu.initialize(0.0, 1.0, {"max_substep": 1e-5})
        with pytest.raises(FMICallException, match="discard"):
            fmu.fmu.doStep(0.0, 0.1)
        needs = "a communication step of 0.1 s needs 10000 substeps of max_substep = 1e-05 s"
        expected = f"{needs}, more than the {cap} one step may take"
        assert any(expected in m for m in fmu.log), list(fmu.log)
        fmu.fmu.doStep(0.0, cap * 1e-5)  # at the minimum max_substep, a 1 ms step is within the cap
