"""Co-simulation algorithms, and `ALGORITHMS`: the one list of them, by name.

Conventions (fixed communication step h, macro step n covers [t_n, t_n + h]):

- The *exchanged value* of a connection at t_{n+1} is the source's output at t_{n+1}, read
  after its doStep and after its own inputs were set to their **end-of-step values** (the
  fresh value when the input's source has already been read in the step, else the
  extrapolation to t_{n+1} in the chosen order). FMI 2.0 requires an output that depends
  directly on an input to reflect the input's current value, so for such outputs (direct
  feedthrough, e.g. a force from a velocity through a damper) the exchanged value is consistent
  with the inputs at t_{n+1} rather than with the held input of the step; without this "output
  refresh" linear extrapolation falls back to first order on feedthrough couplings.
  ``refresh_outputs=False`` reads right after doStep instead. (An FMU that computes its
  outputs only inside doStep is unaffected either way.)
- FMI 2.0 CS inputs are held constant over a step. The value held over [t_n, t_{n+1}] is the
  **mean over the step of the polynomial through the latest samples** of the connection
  (master.extrapolation: constant = 1 sample, linear = 2, quadratic = 3). Using the mean, not
  the end value, is what makes the coupling error of linear extrapolation second order: a
  constant input equal to the mean of u(t) over the step integrates exactly to O(h^3) per step.
  Held piecewise-constant inputs cap the order at 2, so quadratic improves the error
  constant, not the order. An input whose source has been read in the step takes that fresh
  value as the sample at t_{n+1} (for constant extrapolation it holds that value).
- Start: outputs are read and inputs set repeatedly (at most 10 sweeps) until the exchanged
  values stop changing, so feedthrough loops start consistent.

An algorithm is a class with a ``step(t, h)`` over the plans of the instances (master.plan:
``hold``, ``do_step``, ``refresh``, ``read``, ``advance``, and ``save_state``/``restore_state``
for rollback), in plain floats; the run begins and commits each step around it
(master.coupling). Adding one is a class and an entry in `ALGORITHMS`.

Divergence (see `DivergenceGuard`): every exchanged value is checked as soon as it is read.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar, NamedTuple

from .errors import MasterError

if TYPE_CHECKING:
    from .coupling import Coupling
    from .execution import Execution
    from .plan import Plan


class StepStatus(NamedTuple):
    """What a macro step took: its iterations, whether they converged, and the final change of
    the exchanged values over their tolerance (iterating schemes; 1, True, 0 otherwise)."""

    iterations: int = 1
    converged: bool = True
    change: float = 0.0


#: The status of a step done in one pass.
DONE = StepStatus()


@dataclass
class IterationStats:
    """Iterations per macro step of an iterating scheme."""

    total: int = 0
    max: int = 0
    steps: int = 0
    not_converged: int = 0  # steps that hit max_iterations
    worst_change: float = 0.0  # largest final relative change in a non-converged step

    @property
    def mean(self) -> float:
        return self.total / self.steps if self.steps else 0.0

    def add(self, status: StepStatus) -> None:
        iterations, converged, change = status
        self.total += iterations
        self.steps += 1
        if iterations > self.max:
            self.max = iterations
        if not converged:
            self.not_converged += 1
            self.worst_change = max(self.worst_change, change)


class Algorithm:
    """Advances all instances by one macro step (`step`), through their plans in `plans` (in
    ``order``: component names, default the SSD's order)."""

    title: ClassVar[str] = ""  # how a report names it
    description: ClassVar[str] = ""  # one line, for the command line's help
    options: ClassVar[tuple[str, ...]] = ()  # the run options its constructor takes
    needs_rollback: ClassVar[bool] = False  # saves and restores FMU states (fmi2Get/SetFMUstate)
    iterates: ClassVar[bool] = False  # repeats a step; the run reports its iterations

    def __init__(self, order: Sequence[str] | None = None) -> None:
        self.name = ""  # its key in ALGORITHMS (set by make_algorithm)
        self.order = None if order is None else list(order)
        self.coupling: Coupling | None = None
        self.plans: list[Plan] = []

    def _ordered(self, names: list[str]) -> list[str]:
        if self.order is None:
            return names
        if sorted(self.order) != sorted(names):
            raise ValueError(f"order {self.order} must name each component once: {names}")
        return self.order

    def check(self, execution: Execution) -> None:
        """Refuse, before initialisation, what this algorithm cannot do with these FMUs."""
        self._ordered([i.name for i in execution.instances])
        if not self.needs_rollback:
            return
        for instance in execution.instances:
            if not execution.descriptions[instance.name].coSimulation.canGetAndSetFMUstate:
                others = [n for n, c in ALGORITHMS.items() if not c.needs_rollback]
                raise MasterError(
                    f"component '{instance.name}': the {self.name} algorithm needs fmi2GetFMUstate/"
                    "fmi2SetFMUstate, which this FMU does not offer (canGetAndSetFMUstate=false); "
                    f"use {' or '.join(others)}"
                )

    def start(self, coupling: Coupling) -> None:
        """Before the first step: the plans in stepping order."""
        self.coupling = coupling
        self.plans = [coupling.plan_of[n] for n in self._ordered([p.name for p in coupling.plans])]

    def step(self, t: float, h: float) -> StepStatus:
        """Advance every instance from t to t + h."""
        raise NotImplementedError


class GaussSeidel(Algorithm):
    """Each component in turn; one after its source in the order sees the fresh sample at
    t_{n+1} (for constant extrapolation it holds that value, the classic scheme), one before it
    extrapolates from samples up to t_n."""

    title = "Gauss-Seidel"
    description = "each component in turn, seeing the fresh outputs of those before it"

    def step(self, t: float, h: float) -> StepStatus:
        for plan in self.plans:
            plan.advance(t, h)
        return DONE


class Jacobi(Algorithm):
    """All components step from samples up to t_n (extrapolated), then exchange."""

    title = "Jacobi"
    description = "every component from the values at the step's start, then all exchange"

    def step(self, t: float, h: float) -> StepStatus:
        plans = self.plans
        for plan in plans:
            plan.hold()
        for plan in plans:
            plan.do_step(t, h)
        for plan in plans:  # before any read, so every input stays extrapolated
            plan.refresh()
        for plan in plans:
            plan.read()
        return DONE


class Iterative(Algorithm):
    """Strong coupling with state rollback: every FMU's state is saved at t_n; the step is
    repeated (restored, a Gauss-Seidel sweep in the given order) with the latest iterate of every
    exchanged value at t_{n+1} as the fresh sample, until two successive iterates differ by less
    than ``atol + rtol*|value|`` on every connection. With linear extrapolation the held value is
    the trapezoidal mean (y_n + y_{n+1})/2, a second-order implicit coupling; with constant it is
    y_{n+1} (first order, implicit). With output refresh, converged outputs also solve the
    algebraic loops of feedthrough couplings."""

    title = "iterative"
    description = "Gauss-Seidel sweeps with state rollback until the exchanged values converge"
    options = ("rtol", "atol", "max_iterations")
    needs_rollback = True
    iterates = True

    def __init__(
        self,
        order: Sequence[str] | None = None,
        rtol: float = 1e-9,
        atol: float = 1e-12,
        max_iterations: int = 50,
    ) -> None:
        super().__init__(order)
        if max_iterations < 1:
            raise MasterError(f"max_iterations = {max_iterations}: the iterative scheme needs at least 1")
        self.rtol = rtol
        self.atol = atol
        self.max_iterations = max_iterations

    def step(self, t: float, h: float) -> StepStatus:
        coupling, plans = self.coupling, self.plans
        assert coupling is not None
        coupling.predict()
        states: list[Any] = []
        try:
            for plan in plans:  # one by one: a failed save still frees those saved before it
                states.append(plan.save_state())
            change = 0.0
            for iteration in range(1, self.max_iterations + 1):
                previous = coupling.exchanged()
                for plan, state in zip(plans, states, strict=True):
                    if iteration > 1:
                        plan.restore_state(state)
                    plan.hold()
                    plan.do_step(t, h, rollback=True)
                    plan.refresh()
                    plan.read()
                change = coupling.change(previous, self.rtol, self.atol)
                if change <= 1.0:
                    return StepStatus(iteration, True, change)
            return StepStatus(self.max_iterations, False, change)
        finally:
            for plan, state in zip(plans, states, strict=False):
                plan.free_state(state)


#: Every coupling scheme, by the name a run and the command line take. The only list of them:
#: the command line's choices, the studies' schemes and the report's rows are read from here.
ALGORITHMS: dict[str, type[Algorithm]] = {
    "gauss-seidel": GaussSeidel,
    "jacobi": Jacobi,
    "iterative": Iterative,
}

#: The scheme a run takes unless told otherwise.
DEFAULT_ALGORITHM = "gauss-seidel"


def algorithm_class(name: str) -> type[Algorithm]:
    """The class registered as ``name`` (case and ``_``/``-`` do not matter)."""
    algorithm = ALGORITHMS.get(name.lower().replace("_", "-"))
    if algorithm is None:
        raise MasterError(f"unknown algorithm '{name}'; choose {', '.join(ALGORITHMS)}")
    return algorithm


def make_algorithm(name: str, order: Sequence[str] | None = None, **options: Any) -> Algorithm:
    """An instance of the algorithm registered as ``name``, with its `options`."""
    algorithm = algorithm_class(name)(order, **options)
    algorithm.name = name.lower().replace("_", "-")
    return algorithm


def divergence_advice(name: str) -> str:
    """What else than a smaller step to try when a run of ``name`` diverges: the iterating
    schemes, unless it is one."""
    if algorithm_class(name).iterates:
        return ""
    iterating = [n for n, a in ALGORITHMS.items() if a.iterates]
    return f" or the {' or '.join(iterating)} algorithm" if iterating else ""
