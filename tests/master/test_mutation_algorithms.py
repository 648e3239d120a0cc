"""The iterating scheme's step and its statistics, on plans that record what the scheme asks of
them (the FMI calls a plan turns into: save/restore of the FMU state, doStep, reads)."""

from __future__ import annotations

from types import SimpleNamespace

import pytest

from master import algorithms
from master.algorithms import (
    DONE,
    GaussSeidel,
    IterationStats,
    Iterative,
    StepStatus,
    algorithm_class,
    divergence_advice,
    make_algorithm,
)
from master.errors import MasterError
from master.options import RunOptions


class RecordingPlan:
    """A plan that logs each call the scheme makes on it, with the state tokens it hands out."""

    def __init__(self, name: str, log: list) -> None:
        self.name, self.log, self.saved = name, log, 0

    def save_state(self) -> str:
        self.saved += 1
        token = f"{self.name}-state-{self.saved}"
        self.log.append((self.name, "save", token))
        return token

    def restore_state(self, state: str) -> None:
        self.log.append((self.name, "restore", state))

    def free_state(self, state: str) -> None:
        self.log.append((self.name, "free", state))

    def hold(self) -> None:
        self.log.append((self.name, "hold"))

    def do_step(self, t: float, h: float, rollback: bool = False) -> None:
        self.log.append((self.name, "do_step", t, h, rollback))

    def refresh(self) -> None:
        self.log.append((self.name, "refresh"))

    def read(self) -> None:
        self.log.append((self.name, "read"))


class ScriptedCoupling:
    """The exchanged values' change after each sweep, as given (over their tolerance)."""

    def __init__(self, changes: list[float], names=("a", "b")) -> None:
        self.log: list = []
        self.plans = [RecordingPlan(n, self.log) for n in names]
        self.plan_of = {p.name: p for p in self.plans}
        self.changes = list(changes)
        self.tolerances: list[tuple[float, float]] = []

    def predict(self) -> None:
        self.log.append(("coupling", "predict"))

    def exchanged(self) -> list[float]:
        return [0.0]

    def change(self, previous, rtol: float, atol: float) -> float:
        self.tolerances.append((rtol, atol))
        return self.changes.pop(0)


def _stepped(changes: list[float], **options) -> tuple[StepStatus, ScriptedCoupling]:
    coupling = ScriptedCoupling(changes)
    scheme = Iterative(**options)
    scheme.start(coupling)
    return scheme.step(0.25, 0.01), coupling


def _calls(coupling: ScriptedCoupling, name: str, kind: str) -> list[tuple]:
    return [entry for entry in coupling.log if entry[0] == name and entry[1] == kind]


def test_a_step_repeats_from_the_saved_state_until_the_change_is_within_tolerance():
    status, coupling = _stepped([7.0, 2.0, 0.5])
    assert status == StepStatus(3, True, 0.5)
    for name in ("a", "b"):
        (save,) = _calls(coupling, name, "save")
        # every sweep after the first starts again from the state at t_n
        assert [entry[2] for entry in _calls(coupling, name, "restore")] == [save[2]] * 2
        steps = _calls(coupling, name, "do_step")
        assert len(steps) == 3
        # each doStep may be rolled back: noSetFMUStatePriorToCurrentPoint is false (FMI 2.0)
        assert all(entry[2:] == (0.25, 0.01, True) for entry in steps)
        assert [entry[2] for entry in _calls(coupling, name, "free")] == [save[2]]
    assert coupling.log[0] == ("coupling", "predict")


def test_a_change_of_exactly_one_tolerance_converges_and_more_does_not():
    assert _stepped([1.0])[0] == StepStatus(1, True, 1.0)
    status, _ = _stepped([1.5, 0.25])
    assert status == StepStatus(2, True, 0.25)


@pytest.mark.parametrize("budget", [1, 3])
def test_a_step_that_does_not_converge_stops_after_its_budget_and_says_so(budget):
    status, coupling = _stepped([4.0] * (budget + 2), max_iterations=budget)
    assert status == StepStatus(budget, False, 4.0)
    assert len(_calls(coupling, "a", "do_step")) == budget
    assert len(_calls(coupling, "a", "restore")) == budget - 1
    assert len(_calls(coupling, "b", "free")) == 1


def test_the_schemes_own_defaults_are_the_run_options():
    """A scheme made without options iterates as a run with default options does."""
    defaults = RunOptions()
    status, coupling = _stepped([4.0] * (defaults.max_iterations + 2))
    assert status.iterations == defaults.max_iterations and not status.converged
    assert set(coupling.tolerances) == {(defaults.rtol, defaults.atol)}


def test_the_iterating_scheme_sweeps_in_the_order_it_is_given():
    coupling = ScriptedCoupling([0.0])
    scheme = make_algorithm("iterative", ["b", "a"])
    scheme.start(coupling)
    scheme.step(0.0, 0.1)
    assert [entry[0] for entry in coupling.log if entry[1] == "do_step"] == ["b", "a"]


def test_iteration_statistics_count_the_largest_and_the_unconverged_steps():
    stats = IterationStats()
    for status in (StepStatus(3, True, 0.5), StepStatus(3, True, 0.2), StepStatus(7, False, 2.5)):
        stats.add(status)
    stats.add(StepStatus(5, False, 1.5))
    assert (stats.total, stats.steps, stats.max) == (18, 4, 7)
    assert stats.mean == pytest.approx(4.5)
    assert (stats.not_converged, stats.worst_change) == (2, 2.5)
    assert IterationStats().mean == 0.0


def test_a_failed_state_save_propagates_and_frees_the_states_already_saved():
    """fmi2GetFMUstate failing on the second FMU: its own error reaches the run, and the first
    FMU's state is freed (not leaked, and no error about the missing second state instead)."""

    class SaveRefusedError(RuntimeError):
        pass

    coupling = ScriptedCoupling([0.0])

    def refuse() -> str:
        raise SaveRefusedError("fmi2GetFMUstate failed")

    coupling.plans[1].save_state = refuse
    scheme = Iterative()
    scheme.start(coupling)
    with pytest.raises(SaveRefusedError):
        scheme.step(0.0, 0.1)
    (save,) = _calls(coupling, "a", "save")
    assert _calls(coupling, "a", "free") == [("a", "free", save[2])]
    assert _calls(coupling, "a", "do_step") == []


@pytest.mark.parametrize("budget", [0, -3])
def test_an_iteration_budget_below_one_is_refused_by_name(budget):
    with pytest.raises(MasterError, match=rf"max_iterations = {budget}: .* at least 1"):
        Iterative(max_iterations=budget)


def _execution(**rollback: bool) -> SimpleNamespace:
    """Instances named as the keywords, each whose FMU can or cannot save its state."""
    return SimpleNamespace(
        instances=[SimpleNamespace(name=name) for name in rollback],
        descriptions={
            name: SimpleNamespace(coSimulation=SimpleNamespace(canGetAndSetFMUstate=can))
            for name, can in rollback.items()
        },
    )


def test_a_scheme_that_needs_rollback_names_the_fmu_without_it_and_the_schemes_that_do_not():
    """Gauss-Seidel and Jacobi are the registered schemes that need no FMU state: the advice."""
    assert [n for n, c in algorithms.ALGORITHMS.items() if not c.needs_rollback] == ["gauss-seidel", "jacobi"]
    with pytest.raises(MasterError) as refused:
        make_algorithm("iterative").check(_execution(a=True, b=False, c=False))
    assert str(refused.value) == (
        "component 'b': the iterative algorithm needs fmi2GetFMUstate/fmi2SetFMUstate, which this FMU"
        " does not offer (canGetAndSetFMUstate=false); use gauss-seidel or jacobi"
    )
    make_algorithm("iterative").check(_execution(a=True, b=True))
    make_algorithm("jacobi").check(_execution(a=False, b=False))  # needs no state: no refusal


def test_the_advice_after_a_divergence_names_the_iterating_schemes_unless_there_is_none(monkeypatch):
    assert divergence_advice("gauss-seidel") == divergence_advice("Jacobi") == " or the iterative algorithm"
    assert divergence_advice("iterative") == ""  # it iterates already
    schemes = {n: c for n, c in algorithms.ALGORITHMS.items() if not c.iterates}
    monkeypatch.setattr(algorithms, "ALGORITHMS", {**schemes, "implicit": Iterative, "strong": Iterative})
    assert divergence_advice("jacobi") == " or the implicit or strong algorithm"  # two iterating ones
    monkeypatch.setattr(algorithms, "ALGORITHMS", schemes)  # a registry without an iterating one
    assert divergence_advice("gauss-seidel") == ""


def test_a_scheme_is_found_by_its_name_in_any_case_and_with_underscores():
    assert algorithm_class("Gauss_Seidel") is GaussSeidel
    scheme = make_algorithm("GAUSS_SEIDEL")
    assert isinstance(scheme, GaussSeidel) and scheme.name == "gauss-seidel"
    with pytest.raises(MasterError, match="unknown algorithm 'gauss seidel'; choose gauss-seidel, jacobi"):
        algorithm_class("gauss seidel")


def test_a_scheme_made_directly_has_no_name_no_coupling_and_steps_nothing_before_it_starts():
    """The name is the registry's key, which make_algorithm gives; until start there are no plans."""
    scheme = GaussSeidel()
    assert scheme.name == "" and scheme.coupling is None and scheme.plans == []
    assert scheme.step(0.0, 0.1) is DONE


def test_an_order_that_does_not_name_each_component_once_is_refused_with_both_lists():
    scheme = GaussSeidel(["a", "a"])
    with pytest.raises(ValueError) as refused:
        scheme.check(_execution(a=True, b=True))
    assert str(refused.value) == "order ['a', 'a'] must name each component once: ['a', 'b']"
