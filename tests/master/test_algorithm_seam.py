"""The algorithm seam, shown by example: a coupling scheme is one class over the plans of the
instances (master.plan, plain floats) and one entry in master.algorithms.ALGORITHMS; the real
master then runs it on the toy two-mass system (tests/master/toy)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.linalg import expm
from toy_support import toy

from master.algorithms import ALGORITHMS, DONE, Algorithm
from master.errors import MasterError
from master.simulation import run


class ReversedGaussSeidel(Algorithm):
    """Gauss-Seidel against the SSD's order: the last component steps first."""

    title = "reversed Gauss-Seidel"
    description = "each component in turn from the last, seeing the fresh outputs of those after it"

    def step(self, t: float, h: float):
        for plan in reversed(self.plans):
            plan.advance(t, h)  # hold its inputs, fmi2DoStep, read its outputs
        return DONE


@pytest.fixture(scope="module")
def toy_ssp(toy_fmus, tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("toy_seam")
    return toy.write_toy_ssp(root / "src", toy_fmus, archive=root / "toy.ssp")


def test_a_new_scheme_is_one_class_and_one_entry_and_runs_through_the_master(toy_ssp, monkeypatch):
    monkeypatch.setitem(ALGORITHMS, "reversed-gauss-seidel", ReversedGaussSeidel)
    h, n = 1e-2, 5
    result = run(toy_ssp, stop_time=n * h, step=h, algorithm="reversed-gauss-seidel", record=["a.x1", "b.x2"])
    assert result.algorithm == "reversed-gauss-seidel" and result.steps == n
    # b (second in the SSD) steps first, on a's velocity at t_n; a then holds b's fresh force.
    np.testing.assert_array_equal(result["a.F"][1:], result["b.F"][1:])
    np.testing.assert_array_equal(result["b.v1"][1:], result["a.v1"][:-1])
    # By hand: both toys integrate exactly for held inputs (their transition matrices), cc = 0.
    p = toy.PARAMETERS
    m1, k1, c1, m2, k2, c2, kc = (p[k] for k in ("a.m1", "a.k1", "a.c1", "b.m2", "b.k2", "b.c2", "b.kc"))
    phi_a = expm(np.array([[0, 1, 0], [-k1 / m1, -c1 / m1, 1 / m1], [0, 0, 0]]) * h)
    phi_b = expm(np.array([[0, 1, 0, 0], [-k2 / m2, -c2 / m2, -kc / m2, 0], [0, 1, 0, -1], [0, 0, 0, 0]]) * h)
    x1, v1, x2, v2, elongation = 0.1, 0.0, 0.0, 0.0, -0.1
    for step in range(1, n + 1):
        x2, v2, elongation = phi_b[:3] @ [x2, v2, elongation, v1]  # b holds v1 at t_n
        x1, v1 = phi_a[:2] @ [x1, v1, kc * elongation]  # a holds the force at t_{n+1}
        assert result["a.x1"][step] == pytest.approx(x1, abs=1e-12)
        assert result["b.x2"][step] == pytest.approx(x2, abs=1e-12)


class RolledBackGaussSeidel(Algorithm):
    """Gauss-Seidel whose every stage is done twice: saved, stepped and read, restored, stepped
    and read again (the path of the iterative scheme); the second read must repeat the first."""

    title = "rolled-back Gauss-Seidel"
    description = "Gauss-Seidel, each stage repeated after restoring its saved state"
    needs_rollback = True
    repeated: list[bool] = []

    def step(self, t: float, h: float):
        latest = self.coupling.latest
        for plan in self.plans:
            state = plan.save_state()
            plan.hold()
            plan.do_step(t, h, rollback=True)
            plan.read()
            once = latest[plan.start : plan.stop]
            plan.restore_state(state)
            plan.advance(t, h)
            self.repeated.append(latest[plan.start : plan.stop] == once)
            plan.free_state(state)
        return DONE


def test_restoring_a_saved_state_repeats_a_step_bit_for_bit(toy_ssp, monkeypatch):
    # b's spring elongation is private (not an FMI variable): its state must carry it too.
    monkeypatch.setitem(ALGORITHMS, "rolled-back", RolledBackGaussSeidel)
    monkeypatch.setattr(RolledBackGaussSeidel, "repeated", [])
    options = dict(stop_time=0.2, step=4e-3, record=["a.x1", "b.x2"], parameters={"b.cc": 5.0})
    rolled = run(toy_ssp, algorithm="rolled-back", **options)
    plain = run(toy_ssp, algorithm="gauss-seidel", **options)
    assert len(RolledBackGaussSeidel.repeated) == 2 * 50 and all(RolledBackGaussSeidel.repeated)
    for name in plain.columns:
        np.testing.assert_array_equal(rolled[name], plain[name])


def test_an_unknown_scheme_is_refused_naming_the_registered_ones(toy_ssp, monkeypatch):
    monkeypatch.setitem(ALGORITHMS, "reversed-gauss-seidel", ReversedGaussSeidel)
    with pytest.raises(MasterError, match="unknown algorithm 'gs'; choose gauss-seidel, .*, reversed-gauss"):
        run(toy_ssp, stop_time=0.01, step=0.01, algorithm="gs")
