"""The C comes from the derivations and the declarations: current on disk, equal to the Python."""

from __future__ import annotations

import ctypes
import importlib
import subprocess
from pathlib import Path

import numpy as np
import pytest
import sympy as sp
from derivations import c_unit, same_derivation

from fmus.common import c_variables, codegen_c
from fmus.packaging import native_fmu as build
from fmus.registry import UNITS
from master.safety import check_fmu_archive
from nibble.defaults import REPO

#: The native units, each test of one in the group of the tests that read its derivation.
NATIVE_UNITS = [
    pytest.param(u, marks=same_derivation(u.package), id=u.model_identifier) for u in build.native_units()
]


@pytest.mark.slow
@pytest.mark.parametrize("unit", NATIVE_UNITS)
def test_generated_c_on_disk_is_a_fresh_derivation(unit):
    """Each unit's derive.py writes its C (c_unit) beside its generated.py."""
    files = c_unit(unit.package).files()
    assert {p.parent for p in files} == {build.native_dir(unit)}
    for path, text in files.items():
        assert path.read_text() == text, f"{path} is stale: run python -m {unit.package}.derive"


def test_the_printer_writes_powers_as_the_python_printer_evaluates_them():
    x = sp.Symbol("x", real=True)
    p = codegen_c.printer()
    assert p.doprint(1 / sp.sqrt(x)) == "1.0/sqrt(x)"  # Python: 1/sqrt(x), not pow(x, -1/2)
    assert p.doprint(x ** sp.Rational(1, 3)) == "pow(x, 1.0/3.0)"  # Python: x**(1/3), not cbrt
    assert p.doprint(x**2) == "nibble_pow2(x)"  # Python's x**2 is the C library's pow(x, 2)
    assert p.doprint(x**3) == "pow(x, 3)"
    assert p.doprint(sp.Piecewise((x, x > 0), (-x, True))) == "((x > 0) ? (x) : (-x))"


def _library(source: Path, out: Path) -> ctypes.CDLL:
    cc = build.compiler()
    if cc is None:
        pytest.skip("no C compiler")
    flags = [*build.CFLAGS, "-DNIBBLE_VISIBLE_INTERNALS"]  # export the generated functions
    include = f"-I{build.COMMON_NATIVE}"
    subprocess.run([cc, *flags, include, "-shared", "-o", str(out), str(source), "-lm"], check=True)
    return ctypes.CDLL(str(out))


def _array(values) -> ctypes.Array:
    values = [float(v) for v in values]
    return (ctypes.c_double * len(values))(*values)


def test_tire_c_equals_the_python_generated_code_bit_for_bit(tmp_path):
    from fmus.tire import generated as gen
    from fmus.tire.equations import TireModel

    lib = _library(REPO / "fmus/tire/native/tire_equations.c", tmp_path / "tire.so")
    lib.tire_hub_outputs.argtypes = [ctypes.c_void_p] * 3 + [ctypes.c_double] + [ctypes.c_void_p] * 2
    model = TireModel(
        {"imbalance_mass": 0.03, "counterbalance_mass": 0.02, "runout_amplitude": 5e-4, "R1H": 50.0}
    )
    rng = np.random.default_rng(3)
    for _ in range(100):
        x, hub = rng.normal(size=len(gen.STATE_NAMES)).tolist(), rng.normal(size=len(gen.HUB_NAMES)).tolist()
        par = [float(v) for v in np.array(model._par) * (1 + 0.1 * rng.normal(size=len(model._par)))]
        c_par = _array(par)
        constants = {f: (ctypes.c_double * 256)() for f in ("rhs", "jacobian_entries", "hub_outputs")}
        for f, buffer in constants.items():  # the subexpressions of the parameters alone, once
            getattr(lib, f"tire_{f}_constants")(c_par, buffer)
        rhs = (ctypes.c_double * len(gen.STATE_NAMES))()
        lib.tire_rhs(_array(x), _array(hub), c_par, constants["rhs"], rhs)
        assert list(rhs) == gen.rhs(x, hub, par)
        entries = (ctypes.c_double * len(gen.JACOBIAN_ROWS))()
        lib.tire_jacobian_entries(_array(x), _array(hub), c_par, constants["jacobian_entries"], entries)
        assert list(entries) == gen.jacobian_entries(x, hub, par)
        out = (ctypes.c_double * len(gen.OUTPUT_NAMES))()
        lib.tire_hub_outputs(_array(x), _array(hub), c_par, rhs[4], constants["hub_outputs"], out)
        assert list(out) == gen.hub_outputs(x, hub, par, rhs[4])


@pytest.mark.slow
def test_suspension_c_equals_the_python_generated_code_bit_for_bit(tmp_path):
    from fmus.suspension import generated as gen
    from fmus.suspension.equations import SuspensionModel

    lib = _library(REPO / "fmus/suspension/native/suspension_equations.c", tmp_path / "susp.so")
    model = SuspensionModel()
    rng = np.random.default_rng(5)
    functions = {
        "kkt_system": (True, (100, 10)),
        "output_terms": (True, (100, 10, 3, 14, 2, 1, 7, 1, 3, 1, 3, 3)),
        "rhs_terms": (True, (49, 7, 21, 3)),
        "dynamics_terms": (False, (49, 7, 7)),
        "points": (False, (3, 21, 3, 21, 3, 21, 3, 21, 1, 7)),
    }
    for _ in range(20):
        q = model.q_design + rng.normal(0.0, 0.05, 7)
        qd = rng.normal(size=7)
        u = rng.normal(0.0, 500.0, len(gen.U_NAMES))
        P = model._P * (1.0 + 0.1 * rng.normal(size=model._P.size))
        for name, (with_u, sizes) in functions.items():
            outs = [(ctypes.c_double * n)() for n in sizes]
            args = (q, qd, u, P) if with_u else (q, qd, P)
            getattr(lib, f"suspension_{name}")(*(_array(a) for a in args), *outs)
            expected = getattr(gen, name)(*(tuple(u) if a is u else a for a in args))
            for c_out, py_out in zip(outs, expected, strict=True):
                assert np.array_equal(np.array(c_out[:]), np.ravel(py_out)), name


def _call_c(lib: ctypes.CDLL, function: codegen_c.CFunction, args: list) -> list[list[float]]:
    """One generated C function on ``args`` (its constants computed first, as the glue does)."""
    args = args[: len(function.function.arguments)]  # the Python's constants are computed here
    c_args = [ctypes.c_double(a) if isinstance(a, float) else _array(a) for a in args]
    if function.has_constants:
        position = [a.name for a in function.function.arguments].index(function.constant)
        constants = (ctypes.c_double * 4096)()
        getattr(lib, f"{function.name}_constants")(c_args[position], constants)
        c_args.append(constants)
    outputs = [(ctypes.c_double * len(r.expressions()))() for r in function.function.results]
    getattr(lib, function.name)(*c_args, *outputs)
    return [list(o) for o in outputs]


@pytest.mark.slow
@pytest.mark.parametrize("unit", NATIVE_UNITS)
def test_every_generated_c_function_equals_its_python_function_bit_for_bit(unit, tmp_path):
    """The C and the Python of each function come from the same Function after the same cse:
    the same bits at random arguments (positive, so that no square root or logarithm fails)."""
    generated = importlib.import_module(f"{unit.package}.generated")
    unit_c = c_unit(unit.package)
    lib = _library(unit_c.directory / f"{unit_c.stem}.c", tmp_path / f"{unit.folder}.so")
    rng = np.random.default_rng(17)
    for function in unit_c.functions:
        getattr(lib, function.name).restype = None
        for _ in range(20):
            args = [
                float(rng.uniform(0.5, 2.0))
                if a.is_scalar
                else rng.uniform(0.5, 2.0, len(a.symbols)).tolist()
                for a in function.function.arguments
            ]
            name = function.function.name
            if function.function.constant is not None:  # the Python takes its constants last too
                position = [a.name for a in function.function.arguments].index(function.constant)
                args = [*args, getattr(generated, f"{name}_constants")(args[position])]
            python = getattr(generated, name)(*args)
            python = python if len(function.function.results) > 1 else (python,)
            for c_values, py_values in zip(_call_c(lib, function, args), python, strict=True):
                assert np.array_equal(np.array(c_values), np.ravel(py_values)), function.name


@pytest.mark.parametrize("unit", UNITS, ids=lambda u: u.model_identifier)
def test_variable_table_of_every_unit_matches_its_pythonfmu_build(fmu_path, unit):
    """Also for the units without native glue: the table is generated the same way for all."""
    root = check_fmu_archive(fmu_path(unit.model_identifier))
    build.check_against_model_description(unit, root)
    header = c_variables.header(unit.model, unit.folder)
    assert f"extern const NibbleUnitCode {unit.folder}_code;" in header


_POW2_CHECK = r"""
#include <stdint.h>
#include <stdio.h>
#include <string.h>
#include "nibble_math.h"
int main(void) {
    uint64_t s = 88172645463325252ull;
    long differ = 0, checked = 0;
    for (long i = 0; i < 4000000; ++i) {
        s ^= s << 13; s ^= s >> 7; s ^= s << 17;
        double x;
        if (i % 2) { memcpy(&x, &s, 8); if (!isfinite(x)) continue; }
        else x = ((double)(s >> 11) / 9007199254740992.0 - 0.5) * pow(10.0, (double)(long)(s % 41) - 20.0);
        double a = nibble_pow2(x), b = pow(x, 2.0);
        ++checked;
        differ += memcmp(&a, &b, sizeof a) != 0;
        differ += x * x != b && a != b; /* the cases where a product alone would be wrong */
    }
    printf("%ld %ld\n", checked, differ);
    return differ != 0;
}
"""


def test_nibble_pow2_is_the_c_librarys_pow_of_2(tmp_path):
    """nibble_math.h: the same bits as pow(x, 2.0) (Python's x**2) over random doubles of every
    magnitude, including the ~0.1 % where pow differs from x * x."""
    cc = build.compiler()
    if cc is None:
        pytest.skip("no C compiler")
    source = tmp_path / "check.c"
    source.write_text(_POW2_CHECK)
    program = tmp_path / "check"
    subprocess.run(
        [cc, *build.CFLAGS, f"-I{build.COMMON_NATIVE}", "-o", str(program), str(source), "-lm"],
        check=True,
    )
    done = subprocess.run([str(program)], capture_output=True, text=True)
    assert done.returncode == 0, done.stdout


@same_derivation("fmus.steering")
@pytest.mark.parametrize("friction_model", (0, 1))
def test_steering_c_with_the_assist_on_equals_the_python_at_random_states(tmp_path, friction_model):
    """A boost ratio of 2 with a 10 ms lag (and one that saturates): the variant's per-call
    functions in C and Python at random states around the operating range, bit for bit."""
    from fmus.steering import generated as gen
    from fmus.steering.equations import SteeringModel

    unit_c = c_unit("fmus.steering")
    lib = _library(unit_c.directory / f"{unit_c.stem}.c", tmp_path / "steering.so")
    by_name = {f.function.name: f for f in unit_c.functions}
    rng = np.random.default_rng(23)
    scale = np.array([1e-4, 1e-7, 1e-2, 1e-2, 1e-5, 1.0, 1e-6, 1e-3, 50.0, 2e3, 1e-3, 0.3, 1e-3, 1e-2, 300.0])
    for assist in ({"assist_time_constant": 0.01}, {"assist_linear_windup": 1e-3, "assist_force_max": 60.0}):
        model = SteeringModel(
            {"friction_model": friction_model, "B": 27566.0, "opposite_corner": True, **assist}
        )
        c = model.constants
        for kind in ("rhs", "jacobian_entries", "outputs"):
            function = by_name[f"{kind}_{model.variant}"]
            getattr(lib, function.name).restype = None
            for _ in range(50):
                x = (rng.normal(size=len(gen.STATE_NAMES)) * scale).tolist()
                x[gen.STATE_NAMES.index("F_rack_variance")] = abs(x[gen.STATE_NAMES.index("F_rack_variance")])
                u = [float(rng.normal(0.0, 80.0))]
                python = getattr(gen, function.function.name)(
                    x, u, c, getattr(gen, f"{function.function.name}_constants")(c)
                )
                (c_values,) = _call_c(lib, function, [x, u, c])
                assert np.array_equal(np.array(c_values), np.array(python)), function.name
