"""The variable declarations both toy FMUs make (shipped in each as a project file)."""

from exit_guard import guard_export_layer_exit
from pythonfmu import Fmi2Causality, Fmi2Variability, Real


def declare_reals(slave, parameters: dict, inputs: tuple = (), outputs: tuple = ()) -> None:
    """Tunable Real parameters with their start values, then Real inputs and outputs (attributes
    of ``slave`` under the same names, starting at 0)."""
    for name, value in parameters.items():
        setattr(slave, name, value)
        tunable = Real(name, causality=Fmi2Causality.parameter, variability=Fmi2Variability.tunable)
        slave.register_variable(tunable)
    for name in (*inputs, *outputs):
        setattr(slave, name, 0.0)
        causality = Fmi2Causality.input if name in inputs else Fmi2Causality.output
        slave.register_variable(Real(name, causality=causality))


class ToyFmu:
    """What both toy FMUs share: the author, the guard against pythonfmu's abort at process exit
    (as in the units' FMUs: without it a C host that exits normally could abort after its run,
    depending on the heap layout), and fmi2Get/SetFMUstate of the attributes named in ``STATE``
    (pythonfmu's default saves the registered variables only, not private state such as a step
    counter)."""

    author = "nibble"
    STATE: tuple[str, ...] = ()

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        guard_export_layer_exit(self.resources)

    def _get_fmu_state(self):
        return {name: getattr(self, name) for name in self.STATE}

    def _set_fmu_state(self, state):
        for name in self.STATE:
            setattr(self, name, state[name])
