"""Generic pythonfmu adapter: turns a :class:`~.unit.UnitModel` into an FMI 2.0 CS slave.

The adapter holds no physics. It registers the unit's declared parameters, inputs, outputs and
states as FMI variables, builds the model (validating parameters) when initialization ends,
and on each ``fmi2DoStep`` checks the inputs, advances the state vector and evaluates outputs.

Errors are logged with category ``logStatusError``, the message naming the variable, its value
and its limit. pythonfmu 0.7.0 turns any Python exception into ``fmi2Fatal`` and then releases
the instance's Python objects a second time when the host frees it, which corrupts the host
process (a crash a few instances later). No exception may therefore leave this adapter:

* a bad input or a failed internal step makes ``fmi2DoStep`` return ``fmi2Discard`` and leaves
  the state at the last good communication point: the master can retry with a smaller step
  or stop with a readable message;
* bad parameters are reported when initialization ends (an error-level log message) and make
  every ``fmi2DoStep`` return ``fmi2Discard`` with that message; ``fmi2ExitInitializationMode``
  itself returns ``fmi2OK`` because a Python slave has no safe way to return ``fmi2Error``.

FMU state: ``fmi2GetFMUstate`` captures time, the full state vector, inputs, parameters and the
last outputs, so a rollback (iterative coupling) restores the unit exactly.

Process exit: pythonfmu 0.7.0's binary corrupts the heap at the exit of any process that still
has it loaded (Linux); each instantiation therefore calls
:func:`.exit_guard.guard_export_layer_exit`, which makes that harmless (the cause is explained
there and in docs/THIRD_PARTY_TOOLS.md).
"""

from __future__ import annotations

import math
from typing import Any, ClassVar

import numpy as np
from pythonfmu import Boolean, DefaultExperiment, Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real
from pythonfmu.enums import Fmi2Initial, Fmi2Status

from .errors import InvalidValueError, StepFailedError, UnsolvableParametersError
from .exit_guard import guard_export_layer_exit
from .step_checks import check_restored, check_step
from .unit import UnitModel
from .variables import Param, Signal, check_ranges

_FMI_TYPE = {float: Real, int: Integer, bool: Boolean}

# pythonfmu 0.7.0's C loader (findClass) imports the entry script, executes its source once
# more and then releases a reference it does not own to the script module's globals, on every
# fmi2Instantiate. An entry script that defines no functions has nothing else holding that
# dict, so it is freed and the next instantiation in the process fails ("module has no
# attribute"). The entry script calls this each time it is executed, taking back the reference.
_ENTRY_MODULE_GLOBALS: list[dict[str, Any]] = []


def retain_entry_globals(module_globals: dict[str, Any]) -> None:
    """Keep one more reference to the entry script's globals (see above)."""
    _ENTRY_MODULE_GLOBALS.append(module_globals)


def _describe(error: Exception) -> str:
    """The message of an expected error; type and traceback of an unexpected one (a bug)."""
    if isinstance(error, (InvalidValueError, StepFailedError)):
        return str(error)
    import traceback

    return "internal error: " + "".join(traceback.format_exception(error)).strip()


class UnitSlave(Fmi2Slave):
    """Base class of the three unit slaves; a subclass only sets ``MODEL``."""

    MODEL: ClassVar[type[UnitModel]]
    author = "nibble project"
    license = "MIT"
    version = "0.1.0"

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        guard_export_layer_exit(self.resources)  # see the module docstring
        model = self.MODEL
        self.modelName = model.MODEL_NAME
        self.description = model.DESCRIPTION
        self.default_experiment = DefaultExperiment(
            start_time=0.0, stop_time=model.DEFAULT_STOP, step_size=model.DEFAULT_STEP
        )
        self._parameters: dict[str, Any] = {p.name: p.default for p in model.PARAMETERS}
        self._inputs: dict[str, float] = model.default_inputs()
        self._outputs: dict[str, float] = {s.name: s.start for s in model.OUTPUTS}
        self._state_names = tuple(s.name for s in model.STATES)
        self._time = 0.0
        self._x: np.ndarray = np.zeros(len(model.STATES))
        self._model: UnitModel | None = None
        self._model_stale = True
        self._failure: str | None = None  # set when initialization failed; every step then refuses
        self._outputs_stale = False
        self._initialized = False  # initialization ended (until then reads see _initial_values)
        self._initial_stale = True  # something was set since _initial_values last ran
        for p in model.PARAMETERS:
            self._register_parameter(p)
        for s in model.INPUTS:
            self.register_variable(
                Real(
                    s.name,
                    causality=Fmi2Causality.input,
                    variability=Fmi2Variability.continuous,
                    description=f"{s.description} [{s.unit}]",
                    getter=lambda n=s.name: self._inputs[n],
                    setter=lambda v, n=s.name: self._set_input(n, v),
                )
            )
        for s in model.OUTPUTS:
            output = lambda n=s.name: self._output(n)  # noqa: E731
            self._register_calculated(s, Fmi2Causality.output, s.description, output)
        output_names = {s.name for s in model.OUTPUTS}
        for i, s in enumerate(model.STATES):
            if s.name not in output_names:  # a state that is an output is visible as one already
                state = lambda i=i: self._state(i)  # noqa: E731
                self._register_calculated(s, Fmi2Causality.local, f"state: {s.description}", state)

    def _register_calculated(self, s: Signal, causality: Fmi2Causality, description: str, getter) -> None:
        """An output or a state: continuous, calculated, read through ``getter``."""
        self.register_variable(
            Real(
                s.name,
                causality=causality,
                variability=Fmi2Variability.continuous,
                initial=Fmi2Initial.calculated,
                description=f"{description} [{s.unit}]",
                getter=getter,
            )
        )

    # --- variables -------------------------------------------------------------------------

    def _register_parameter(self, p: Param) -> None:
        variable_type = _FMI_TYPE[p.kind]
        self.register_variable(
            variable_type(
                p.name,
                causality=Fmi2Causality.parameter,
                variability=Fmi2Variability.tunable if p.tunable else Fmi2Variability.fixed,
                description=f"{p.description} [{p.unit}]",
                getter=lambda n=p.name: self._parameters[n],
                setter=lambda v, n=p.name: self._set_parameter(n, v),
            )
        )

    def _set_input(self, name: str, value: float) -> None:
        value = float(value)
        self._initial_stale = True
        if value != self._inputs[name]:
            self._inputs[name] = value
            self._outputs_stale = True

    def _output(self, name: str) -> float:
        """Outputs follow inputs set since the last step (direct feed-through), evaluated lazily."""
        self._initial_values()
        if self._outputs_stale and self._model is not None and self._failure is None:
            try:
                self._model.check_inputs(self._inputs)  # a bad input keeps the last good outputs
                x = self._model.resample(self._x)
                outputs = self._finite_outputs(self._model, self._time, x)
                self._check_outputs(outputs, in_step=False)  # nor do outputs beyond their range
                self._x, self._outputs = x, outputs
            except Exception as error:  # noqa: BLE001 - see module docstring
                self.log(f"{self.instance_name}: outputs not updated: {_describe(error)}", Fmi2Status.warning)
        self._outputs_stale = False
        return self._outputs[name]

    def _state(self, index: int) -> float:
        self._initial_values()
        return float(self._x[index])

    def _initial_values(self) -> None:
        """Before initialization ends, reads see the initial state and outputs of the values set so
        far (computed again after each set), not the modelDescription's start values; when those
        values give none, NaN (pythonfmu cannot refuse a read) and an error-level message."""
        if self._initialized or not self._initial_stale:
            return
        self._initial_stale = False
        self._outputs_stale = False
        try:
            model = self._build_model()
            x, outputs = self._initial_state_and_outputs(model)
        except Exception as error:  # noqa: BLE001 - see module docstring
            self._x = np.full(len(self.MODEL.STATES), math.nan)
            self._outputs = dict.fromkeys(self._outputs, math.nan)
            why = _describe(error)
            self.log(
                f"{self.instance_name}: outputs cannot be computed in Initialization Mode: {why}",
                Fmi2Status.error,
            )
            return
        self._model, self._model_stale = model, False
        self._x, self._outputs = x, outputs

    def _initial_state_and_outputs(self, model: UnitModel) -> tuple[np.ndarray, dict[str, float]]:
        """What initialization gives with the values set: the initial state and its outputs, each
        finite and within its physical range (raises otherwise)."""
        model.check_inputs(self._inputs)
        x = np.asarray(model.initial_state(self._time, self._inputs), dtype=float)
        outputs = self._finite_outputs(model, self._time, x)
        check_ranges(self.MODEL.STATES, x, in_step=False)
        self._check_outputs(outputs, in_step=False)
        return x, outputs

    def _finite_outputs(self, model: UnitModel, time: float, x: np.ndarray) -> dict[str, float]:
        outputs = model.outputs(time, x, self._inputs)
        for s in self.MODEL.OUTPUTS:
            if not math.isfinite(outputs[s.name]):
                raise StepFailedError(f"output {s.name} is not finite (or not computed)")
        return outputs

    def _check_outputs(self, outputs: dict[str, float], in_step: bool) -> None:
        check_ranges(self.MODEL.OUTPUTS, [outputs[s.name] for s in self.MODEL.OUTPUTS], in_step)

    def _set_parameter(self, name: str, value: Any) -> None:
        self._parameters[name] = value
        self._model_stale = True
        self._initial_stale = True

    # --- FMI calls -------------------------------------------------------------------------

    def setup_experiment(self, start_time: float, stop_time: float | None, tolerance: float | None) -> None:
        self._time = float(start_time)
        self._initial_stale = True

    def exit_initialization_mode(self) -> None:
        self._failure = None
        self._initialized = True
        try:
            self._initialize()
        except Exception as error:  # noqa: BLE001 - see module docstring: nothing may reach pythonfmu
            self._fail(f"{self.instance_name}: initialization failed: {_describe(error)}")

    def do_step(self, current_time: float, step_size: float) -> bool:
        if self._failure is not None:
            self.log(self._failure, Fmi2Status.error)
            return False
        try:
            self._step(current_time, step_size)
        except Exception as error:  # noqa: BLE001 - see module docstring
            self.log(
                f"{self.instance_name} at t = {current_time:.6g} s: {_describe(error)}", Fmi2Status.error
            )
            return False
        return True

    def log(
        self, msg: str, status: Fmi2Status = Fmi2Status.ok, category: str | None = None, debug=None
    ) -> None:
        """pythonfmu passes the message to the host's logger as its printf format (FMI 2.0 sec.
        2.1.5); a '%' of a host-chosen string in it (the instance name) would make a C logger read
        arguments that were never passed. Written '%%', it prints as '%'."""
        super().log(msg.replace("%", "%%"), status, category, debug)

    def _fail(self, message: str) -> None:
        self._failure = message
        self.log(message, Fmi2Status.error)

    def _initialize(self) -> None:
        if not math.isfinite(self._time):  # the native build refuses it in fmi2SetupExperiment
            raise InvalidValueError("startTime", self._time, "a finite number")
        self._model = self._build_model()
        self._model_stale = False
        self._x, self._outputs = self._initial_state_and_outputs(self._model)
        self._outputs_stale = False

    def _build_model(self) -> UnitModel:
        """The equations with the parameters set. Values each within their limits may still leave
        no valid model together (a degenerate geometry): then the changed ones are named, not a
        traceback of the arithmetic that failed."""
        try:
            return self.MODEL(self._parameters)
        except (InvalidValueError, StepFailedError):
            raise
        except (ArithmeticError, ValueError, np.linalg.LinAlgError) as error:
            defaults = {p.name: p.default for p in self.MODEL.PARAMETERS}
            changed = [f"{k} = {v!r}" for k, v in self._parameters.items() if defaults.get(k) != v]
            raise UnsolvableParametersError(", ".join(changed) or "the default parameters", error) from error

    def _step(self, current_time: float, step_size: float) -> None:
        if self._model is None or self._model_stale:  # a tunable parameter changed
            self._model = self._build_model()
            self._model_stale = False
        check_step(self.MODEL, self._time, current_time, step_size, self._parameters.get("max_substep"))
        self._model.check_inputs(self._inputs)
        x = self._model.step(current_time, self._x, self._inputs, step_size)
        if not np.all(np.isfinite(x)):
            bad = self._state_names[int(np.argmin(np.isfinite(x)))]
            raise StepFailedError(f"state {bad} became non-finite; try a smaller communication step")
        # nothing is kept unless the new state and its outputs are within their physical ranges
        end = current_time + step_size
        check_ranges(self.MODEL.STATES, x, in_step=True)
        outputs = self._finite_outputs(self._model, end, x)
        self._check_outputs(outputs, in_step=True)
        self._x, self._time, self._outputs = x, end, outputs
        self._outputs_stale = False

    # --- FMU state ---------------------------------------------------------------------------

    def _get_fmu_state(self) -> dict[str, Any]:
        return {
            "time": self._time,
            "x": [float(v) for v in self._x],
            "inputs": dict(self._inputs),
            "parameters": dict(self._parameters),
            "outputs": dict(self._outputs),
            "outputs_stale": self._outputs_stale,
        }

    def _set_fmu_state(self, state: dict[str, Any]) -> None:
        try:
            self._restore(state)
        except Exception as error:  # noqa: BLE001 - see module docstring
            self._fail(f"{self.instance_name}: cannot restore FMU state: {_describe(error)}")

    def _restore(self, state: dict[str, Any]) -> None:
        check_restored(self.MODEL, state)
        self._initial_stale = True
        parameters_changed = state["parameters"] != self._parameters
        self._time = float(state["time"])
        self._x = np.array(state["x"], dtype=float)
        self._inputs = dict(state["inputs"])
        self._parameters = dict(state["parameters"])
        self._outputs = dict(state["outputs"])
        self._outputs_stale = bool(state["outputs_stale"])
        if parameters_changed or self._model is None:
            self._model = self.MODEL(self._parameters)
        self._model_stale = False
