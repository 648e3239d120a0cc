"""The iterating scheme's step and its statistics, on plans that record what the scheme asks of
them (the FMI calls a plan turns into: save/restore of the FMU state, doStep, reads)."""

from __future__ import annotations

import pytest

from master.algorithms import IterationStats, Iterative, StepStatus, make_algorithm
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
