"""Direct feed-through of a unit, from its symbolic derivation: the ``ModelStructure`` it declares.

An FMI 2.0 Co-Simulation output *depends* on an input when setting that input at a communication
point changes the output without a ``fmi2DoStep`` (direct feed-through). A unit's derivation
(``fmus/<unit>/derive.py``) states every output as a sympy expression of the state, the
parameters and the inputs; the inputs an output's expression contains are exactly its
dependencies, and an output that is a state, or a function of the state alone, depends on no
input. Tools need the list: without it they must assume that every output feeds through from
every input (so every coupling of two units looks like an algebraic loop and no Gauss-Seidel
order can be derived).

What the modelDescription says, per the FMI 2.0 standard (sec. 2.2.8, ``fmi2VariableDependency``):

* ``<Outputs>`` lists every variable of causality ``output``. Its ``dependencies`` are the
  ScalarVariable indices (1-based positions in ``ModelVariables``, ascending) of the *Knowns* the
  output depends on at a communication point: inputs, exposed continuous states and the
  independent variable. These FMUs expose no continuous states (no ``<Derivatives>``) and no
  independent variable, so the list holds inputs only; an empty list says "depends on no input".
* ``dependenciesKind`` gives, per listed input ``v``, how it enters: ``constant`` (``c v``, ``c``
  a number), ``fixed`` (``p v``, ``p`` of fixed parameters), ``tunable`` (``p v``, ``p`` of
  parameters of which one is tunable: it changes only at communication points), ``dependent``
  (anything else: nonlinear, or a factor that moves with the state or another input). The factor
  is the derivative of the expression with respect to ``v``.
* ``<InitialUnknowns>`` lists the outputs again (their ``initial`` is ``calculated``), without
  ``dependencies``: in Initialization Mode the Knowns include every parameter (``initial =
  exact``), and the initial state is the static equilibrium of nearly all of them, so the
  standard's default ("depends on all Knowns") is the exact answer.

The declared set holds for every parameter value (a term switched off by a parameter, such as
the slip-velocity term of the tire's lateral slip, is still declared): the modelDescription is
one for all parameter sets.

The derivation is read through ``derive()``'s public result. A unit whose derivation states its
FMU outputs directly (``outputs``: a mapping or a matrix in the module's ``OUTPUT_NAMES`` order,
``u`` the input symbols named as the FMU inputs, ``x`` the state symbols named as the states,
optionally ``constant_symbols``/``constants`` to substitute) needs nothing else; a unit whose
FMU outputs are assembled from the derivation's terms (the tire, the suspension) provides
``fmu_outputs(d) -> DerivedOutputs`` in its ``derive`` module. Build-time only (sympy): not
shipped inside the pythonfmu FMUs.
"""

from __future__ import annotations

import importlib
import xml.etree.ElementTree as ET
from collections.abc import Mapping
from dataclasses import dataclass
from types import ModuleType

import sympy as sp

from .unit import UnitModel

#: The dependenciesKind values of FMI 2.0 that a Co-Simulation output's Real Known can have here
#: (``discrete`` needs a discrete-time variable as the factor; these units have none).
KINDS = ("dependent", "constant", "fixed", "tunable")


@dataclass(frozen=True)
class DerivedOutputs:
    """A unit's FMU outputs as sympy expressions of its state, parameters and FMU inputs."""

    outputs: Mapping[str, sp.Expr]  # FMU output name -> expression
    inputs: Mapping[str, sp.Symbol]  # FMU input name -> its symbol in the expressions
    states: frozenset[sp.Symbol]  # the state symbols (everything else is a parameter or constant)


@dataclass(frozen=True)
class Dependency:
    """One input an output depends on directly, and how it enters (one of :data:`KINDS`)."""

    input: str
    kind: str


def derivation_module(model: type[UnitModel]) -> ModuleType:
    """The ``derive`` module beside the unit's equations (``fmus.<unit>.derive``)."""
    package = model.__module__.rsplit(".", 1)[0]
    return importlib.import_module(f"{package}.derive")


def derived_outputs(model: type[UnitModel], module: ModuleType | None = None) -> DerivedOutputs:
    """The FMU outputs of ``model`` from its derivation (see the module docstring)."""
    module = derivation_module(model) if module is None else module
    d = module.derive()
    if hasattr(module, "fmu_outputs"):
        return module.fmu_outputs(d)
    return _from_derivation(model, module, d)


def _from_derivation(model: type[UnitModel], module: ModuleType, d: Mapping[str, object]) -> DerivedOutputs:
    """Read ``outputs``, ``u``, ``x`` (and ``constants``) of a derivation that states the outputs."""
    raw = d["outputs"]
    if not isinstance(raw, Mapping):  # a matrix in the module's OUTPUT_NAMES order
        raw = dict(zip(module.OUTPUT_NAMES, list(raw), strict=True))
    constants = dict(zip(d.get("constant_symbols", ()), list(d.get("constants", ())), strict=True))
    states = {s.name: s for s in d["x"]}
    outputs: dict[str, sp.Expr] = {}
    for signal in model.OUTPUTS:
        if signal.name in raw:
            outputs[signal.name] = sp.sympify(raw[signal.name]).xreplace(constants)
        elif signal.name in states:
            outputs[signal.name] = states[signal.name]
        else:
            raise KeyError(
                f"{model.MODEL_NAME}: output {signal.name} is neither an output nor a state of "
                f"{module.__name__}.derive(): its dependencies cannot be derived"
            )
    return DerivedOutputs(outputs, {s.name: s for s in d["u"]}, frozenset(states.values()))


def _kind(factor: sp.Expr, derived: DerivedOutputs, model: type[UnitModel]) -> str:
    """How an input with derivative ``factor`` enters: a factor free of state and inputs is a
    number (``constant``) or a function of parameters (``fixed``/``tunable``)."""
    moving = derived.states | frozenset(derived.inputs.values())
    symbols = factor.free_symbols
    if factor == 0 or symbols & moving or factor.has(sp.Derivative, sp.Subs):
        return "dependent"  # nonlinear, discontinuous (only in a condition), or state-dependent
    if not symbols:
        return "constant"
    declared = {p.name: p.tunable for p in model.PARAMETERS}
    unit_has_tunable = any(declared.values())
    # A derivation constant that is not itself an FMU parameter is computed from several: it may
    # change at a communication point whenever the unit has a tunable parameter.
    if any(declared.get(s.name, unit_has_tunable) for s in symbols):
        return "tunable"
    return "fixed"


def direct_dependencies(derived: DerivedOutputs, model: type[UnitModel]) -> dict[str, tuple[Dependency, ...]]:
    """Output name -> the inputs it depends on directly, in the unit's input order."""
    result: dict[str, tuple[Dependency, ...]] = {}
    for name, expression in derived.outputs.items():
        symbols = expression.free_symbols
        found = []
        for signal in model.INPUTS:
            symbol = derived.inputs.get(signal.name)
            if symbol is None or symbol not in symbols:
                continue
            factor = sp.diff(expression, symbol)
            if factor == 0 and not _in_condition(expression, symbol):
                continue  # the symbol cancels
            found.append(Dependency(signal.name, _kind(factor, derived, model)))
        result[name] = tuple(found)
    return result


def _in_condition(expression: sp.Expr, symbol: sp.Symbol) -> bool:
    """Whether ``symbol`` enters a Piecewise condition (a switch: a dependency with zero slope)."""
    return any(symbol in c.free_symbols for p in expression.atoms(sp.Piecewise) for _, c in p.args)


def output_dependencies(model: type[UnitModel]) -> dict[str, tuple[Dependency, ...]]:
    """The direct dependencies of every output of ``model``, from its derivation."""
    dependencies = direct_dependencies(derived_outputs(model), model)
    missing = [s.name for s in model.OUTPUTS if s.name not in dependencies]
    if missing:
        raise KeyError(f"{model.MODEL_NAME}: the derivation gives no expression for {', '.join(missing)}")
    return dependencies


def write_model_structure(
    root: ET.Element, model: type[UnitModel], dependencies: Mapping[str, tuple[Dependency, ...]] | None = None
) -> ET.Element:
    """Replace the ``ModelStructure`` of the modelDescription ``root``: every output with its
    dependencies and their kinds, and every output as an initial unknown (see the module
    docstring). ``dependencies`` default to :func:`output_dependencies`."""
    dependencies = output_dependencies(model) if dependencies is None else dependencies
    variables = list(root.find("ModelVariables"))
    index = {v.get("name"): i for i, v in enumerate(variables, start=1)}
    outputs = [v.get("name") for v in variables if v.get("causality") == "output"]
    structure = root.find("ModelStructure")
    if structure is None:
        structure = ET.SubElement(root, "ModelStructure")
    for child in list(structure):
        structure.remove(child)
    if not outputs:
        return structure
    outputs_element = ET.SubElement(structure, "Outputs")
    for name in outputs:
        listed = sorted(dependencies[name], key=lambda d: index[d.input])
        ET.SubElement(
            outputs_element,
            "Unknown",
            index=str(index[name]),
            dependencies=" ".join(str(index[d.input]) for d in listed),
            dependenciesKind=" ".join(d.kind for d in listed),
        )
    initial = ET.SubElement(structure, "InitialUnknowns")
    for name in outputs:
        ET.SubElement(initial, "Unknown", index=str(index[name]))
    return structure
