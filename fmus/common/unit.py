"""The contract every unit's equations module fulfils (no FMI in here).

A unit is a pure function of an explicit state vector ``x``: the model object holds only
validated parameters, never mutable state. That one choice makes

* fmi2GetFMUstate/SetFMUstate a copy of ``(t, x)`` (nothing hidden in an integrator),
* the monolithic reference solver possible (it calls :meth:`UnitModel.derivatives` and
  :meth:`UnitModel.outputs` of all three units inside one stiff ODE), and
* unit tests plain numpy.

Every entry of ``x`` is named in ``STATES`` (with its unit), including auxiliary states such as
an online amplitude estimator or a friction bristle deflection, so that the full state is exposed
and saved.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Mapping

import numpy as np

from . import tables
from .roles import CONTRACT
from .variables import Param, ParameterSet, Signal, check_finite_inputs, resolve_parameters

Inputs = Mapping[str, float]

#: How much work one fmi2DoStep of a unit may do (the contract's "Work per step" table).
WORK_PER_STEP = tables.constants(CONTRACT, "Work per step")


class UnitModel(ABC):
    """Equations of one unit. Subclasses set the class attributes and implement the methods."""

    #: FMI model identifier (``Tire``, ``Suspension``, ``Steering``).
    MODEL_NAME: str
    DESCRIPTION: str = ""
    PARAMETERS: tuple[Param, ...] = ()
    INPUTS: tuple[Signal, ...] = ()
    #: Outputs of the contract plus the unit's internal quantities worth plotting.
    OUTPUTS: tuple[Signal, ...] = ()
    #: One Signal per entry of the state vector, in order (exposed as FMU locals/outputs).
    STATES: tuple[Signal, ...] = ()
    #: Communication step of the DefaultExperiment and of stand-alone runs [s].
    DEFAULT_STEP: float = 1e-3
    DEFAULT_STOP: float = 1.0
    #: Longest communication step an FMU of the unit takes [s], and most substeps of its
    #: ``max_substep`` parameter in one step (both builds refuse beyond: the host's wait is bounded).
    MAX_COMMUNICATION_STEP: float = WORK_PER_STEP["max_communication_step"]
    MAX_SUBSTEPS: int = int(WORK_PER_STEP["max_substeps"])

    def __init__(self, parameters: Mapping[str, object] | None = None) -> None:
        self.p: ParameterSet = resolve_parameters(self.PARAMETERS, parameters)
        self.check_parameters()

    def check_parameters(self) -> None:  # noqa: B027 - optional hook
        """Cross-parameter checks beyond each parameter's own limits; raise InvalidValueError."""

    @classmethod
    def default_inputs(cls) -> dict[str, float]:
        return {s.name: s.start for s in cls.INPUTS}

    def check_inputs(self, u: Inputs) -> None:
        """Raise InvalidValueError naming the first bad input (NaN/inf, or a physical limit)."""
        check_finite_inputs(self.INPUTS, u)

    @abstractmethod
    def initial_state(self, t0: float, u: Inputs) -> np.ndarray:
        """Consistent initial state: with no excitation the outputs stay constant from ``t0``."""

    @abstractmethod
    def derivatives(self, t: float, x: np.ndarray, u: Inputs) -> np.ndarray:
        """dx/dt for the monolithic reference solver (inputs as given at time ``t``)."""

    @abstractmethod
    def outputs(self, t: float, x: np.ndarray, u: Inputs) -> dict[str, float]:
        """Every name in ``OUTPUTS`` (a quantity depending on ``u`` is direct feed-through)."""

    @abstractmethod
    def step(self, t: float, x: np.ndarray, u: Inputs, dt: float) -> np.ndarray:
        """The state at ``t + dt`` with ``u`` held over the step (stable implicit substeps)."""

    def resample(self, x: np.ndarray) -> np.ndarray:
        """The state to evaluate outputs with when new inputs are set at the current time.

        Default: unchanged. A unit whose state remembers how long its inputs have been held
        (the tire extrapolates the hub path over a step) resets that here.
        """
        return x
