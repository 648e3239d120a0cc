"""Which value a component holds over a step, Gauss-Seidel against Jacobi (hypothesis, public API).

Constant extrapolation on the toy two-mass system over random masses, springs, dampers, steps
and orders. The rules (master.algorithms): under Gauss-Seidel a component stepped after its
source holds the source's output at t_{n+1}, one stepped before it the output at t_n; under
Jacobi every component holds the outputs at t_n. The toy FMUs integrate exactly for a held
input, so each rule gives one sequence, computed here by hand from the matrix exponentials
(toy.step_matrices): the master's run must be that sequence, and not the other rule's.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from toy_support import toy

from master.simulation import run

STEPS = 12
RECORD = ["a.x1", "a.v1", "b.x2", "b.v2", "b.F"]


def held_input_sequence(p: dict, h: float, a_fresh: bool, b_fresh: bool) -> np.ndarray:
    """Rows [x1, v1, x2, v2, F] at t = 0, h, ...: ``a_fresh``: ToyMassA holds F at t_{n+1} (it
    steps after ToyMassB), else at t_n; ``b_fresh`` likewise for v1 in ToyMassB."""
    assert not (a_fresh and b_fresh)  # one of the two steps first
    phi_a, phi_b = toy.step_matrices(h, p)
    kc = p["b.kc"]
    x1, v1, x2, v2, e = toy.initial_state(p)
    rows = [[x1, v1, x2, v2, kc * e]]
    for _ in range(STEPS):
        force = kc * e
        if a_fresh:  # b first, with v1 at t_n; a then holds b's new force
            x2, v2, e = phi_b[:3] @ [x2, v2, e, v1]
            x1, v1 = phi_a[:2] @ [x1, v1, kc * e]
        else:  # a first with F at t_n; b holds a's new v1 (Gauss-Seidel) or the old one (Jacobi)
            v1_old = v1
            x1, v1 = phi_a[:2] @ [x1, v1, force]
            x2, v2, e = phi_b[:3] @ [x2, v2, e, v1 if b_fresh else v1_old]
        rows.append([x1, v1, x2, v2, kc * e])
    return np.array(rows)


@pytest.fixture(scope="module")
def toy_ssp_archive(toy_fmus, tmp_path_factory):
    root = tmp_path_factory.mktemp("fresh_values")
    return toy.write_toy_ssp(root / "src", toy_fmus, archive=root / "toy.ssp")


def _scaled(name: str) -> st.SearchStrategy:
    return st.floats(0.5, 2.0).map(lambda factor: toy.PARAMETERS[name] * factor)


PHYSICAL = ("a.m1", "a.k1", "a.c1", "b.m2", "b.k2", "b.c2", "b.kc")


@pytest.mark.slow
@settings(max_examples=10)
@given(
    physical=st.fixed_dictionaries({name: _scaled(name) for name in PHYSICAL}),
    step=st.sampled_from([1e-3, 2e-3, 5e-3]),
    scheme=st.sampled_from(
        [("gauss-seidel", ("a", "b")), ("gauss-seidel", ("b", "a")), ("jacobi", ("a", "b"))]
    ),
)
def test_each_component_holds_the_value_its_place_in_the_scheme_gives(
    toy_ssp_archive, physical, step, scheme
):
    algorithm, order = scheme
    p = {**toy.PARAMETERS, **physical}
    result = run(
        toy_ssp_archive,
        stop_time=STEPS * step,
        step=step,
        algorithm=algorithm,
        extrapolation="constant",
        order=list(order),
        parameters=physical,
        record=RECORD,
    )
    found = np.column_stack([result[name] for name in RECORD])
    gauss_seidel = algorithm == "gauss-seidel"
    expected = held_input_sequence(
        p, step, a_fresh=gauss_seidel and order[0] == "b", b_fresh=gauss_seidel and order[0] == "a"
    )
    np.testing.assert_allclose(found, expected, rtol=1e-9, atol=1e-12)
    # the other rules give other sequences: the comparison above tells them apart
    for a_fresh, b_fresh in ((False, False), (True, False), (False, True)):
        if (a_fresh, b_fresh) != (gauss_seidel and order[0] == "b", gauss_seidel and order[0] == "a"):
            other = held_input_sequence(p, step, a_fresh, b_fresh)
            assert np.max(np.abs(other - expected)) > 1e-6
