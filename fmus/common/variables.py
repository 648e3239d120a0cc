"""Declarations of a unit's parameters, inputs and outputs, with SI units and limits.

A unit model lists its variables once, as tuples of :class:`Param` and :class:`Signal`; the FMI
adapter, the modelDescription post-processing, the SSP files and the master all read them from
there, so a name or a unit is written in exactly one place.

Unit strings follow the FMI/Modelica convention: factors joined by ``.``, one ``/``, integer
exponents written after the symbol (``N.m/rad``, ``kg.m2``, ``m/s2``). ``"1"`` is dimensionless.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field

from .errors import InvalidValueError, StepFailedError

#: How far (a factor either way) a Real parameter may go from its nonzero default (see Param).
SPAN = 1e6


def after_number(unit: str) -> str:
    """The unit as a limit shows it after its number: `` m/s``; nothing when dimensionless."""
    return "" if unit in ("", "1") else f" {unit}"


@dataclass(frozen=True)
class Param:
    """A physical parameter of a unit.

    ``minimum``/``maximum`` bound the value; ``exclusive_minimum`` makes the lower bound strict
    (masses, inertias, radii must be > 0; stiffness and damping only >= 0). ``choices`` lists the
    admissible values of an Integer enumeration such as ``friction_model``.

    A Real parameter with a nonzero default is also kept within `SPAN` times its default either
    way (a bound it does not have gets one; "> 0" becomes ">= default / SPAN"): six orders of
    magnitude off the nominal is no longer this kind of vehicle, and there the equations overflow
    or divide by an underflowed zero instead of refusing the value. So every value the declared
    limits admit is one the equations can take, and the modelDescription declares exactly that.
    """

    name: str
    default: float | int | bool
    unit: str
    description: str
    minimum: float | None = None
    maximum: float | None = None
    exclusive_minimum: bool = False
    choices: tuple[int, ...] | None = None
    kind: type = float  # float -> FMI Real, int -> Integer, bool -> Boolean
    tunable: bool = False

    def __post_init__(self) -> None:
        if self.kind is not float or not self.default:
            return
        scale = abs(float(self.default))
        if self.minimum is None:
            object.__setattr__(self, "minimum", -SPAN * scale)
        elif self.exclusive_minimum and self.minimum == 0.0:
            object.__setattr__(self, "minimum", scale / SPAN)
            object.__setattr__(self, "exclusive_minimum", False)
        if self.maximum is None:
            object.__setattr__(self, "maximum", SPAN * scale)

    def check(self, value: float | int | bool) -> float | int | bool:
        """Return ``value`` converted to the parameter's type, or raise naming the limit."""
        if self.kind is bool:
            return bool(value)
        if self.kind is int:
            if isinstance(value, float) and not value.is_integer():
                raise InvalidValueError(self.name, value, "an integer")
            value = int(value)
            if self.choices is not None and value not in self.choices:
                raise InvalidValueError(self.name, value, f"one of {list(self.choices)}")
        else:
            value = float(value)
            if not math.isfinite(value):
                raise InvalidValueError(self.name, value, "a finite number")
        if self.minimum is not None:
            if self.exclusive_minimum and not value > self.minimum:
                raise InvalidValueError(self.name, value, f"> {self.minimum:g}{after_number(self.unit)}")
            if not self.exclusive_minimum and not value >= self.minimum:
                raise InvalidValueError(self.name, value, f">= {self.minimum:g}{after_number(self.unit)}")
        if self.maximum is not None and not value <= self.maximum:
            raise InvalidValueError(self.name, value, f"<= {self.maximum:g}{after_number(self.unit)}")
        return value


def positive(name: str, default: float, unit: str, description: str, **kw: object) -> Param:
    """A parameter that must be strictly positive (mass, inertia, radius, stiffness of a joint)."""
    return Param(name, default, unit, description, minimum=0.0, exclusive_minimum=True, **kw)


def non_negative(name: str, default: float, unit: str, description: str, **kw: object) -> Param:
    """A parameter that must be >= 0 (stiffness, damping, nonuniformity amplitudes)."""
    return Param(name, default, unit, description, minimum=0.0, **kw)


@dataclass(frozen=True)
class Signal:
    """An input, output or state of a unit (FMI causality input/output, variability continuous).

    ``minimum``/``maximum`` (inclusive) are its physical range. The unit refuses an input outside
    it (the modelDescription declares an input's range, so a master refuses it first), and a step
    or an initialization that would take an output or a state outside it (`check_ranges`): beyond
    it the equations describe no real corner, so no value there is ever returned as a result.
    """

    name: str
    unit: str
    description: str
    start: float = 0.0
    kind: type = float
    minimum: float | None = None
    maximum: float | None = None


@dataclass(frozen=True)
class ParameterSet:
    """Validated parameter values of one unit, read by attribute: ``p.Isw``."""

    values: Mapping[str, float | int | bool] = field(default_factory=dict)

    def __getattr__(self, name: str) -> float:
        try:
            return self.values[name]
        except KeyError:
            raise AttributeError(name) from None

    def as_dict(self) -> dict[str, float | int | bool]:
        return dict(self.values)


def resolve_parameters(specs: Iterable[Param], overrides: Mapping[str, object] | None = None) -> ParameterSet:
    """Defaults of ``specs`` with ``overrides`` applied, each checked against its limits.

    An override naming no parameter is an error too: a misspelt name in a study would
    otherwise silently run the default.
    """
    specs = tuple(specs)
    by_name = {p.name: p for p in specs}
    overrides = dict(overrides or {})
    unknown = sorted(set(overrides) - set(by_name))
    if unknown:
        raise InvalidValueError(unknown[0], overrides[unknown[0]], f"one of the parameters {sorted(by_name)}")
    values = {p.name: p.check(overrides.get(p.name, p.default)) for p in specs}
    return ParameterSet(values)


def check_finite_inputs(signals: Iterable[Signal], values: Mapping[str, float]) -> None:
    """Raise naming the first input that is NaN or infinite, or outside its declared limits."""
    for s in signals:
        v = values[s.name]
        if not math.isfinite(v):
            raise InvalidValueError(s.name, v, "a finite number")
        if s.minimum is not None and not v >= s.minimum:
            raise InvalidValueError(s.name, v, f">= {s.minimum:g}{after_number(s.unit)}")
        if s.maximum is not None and not v <= s.maximum:
            raise InvalidValueError(s.name, v, f"<= {s.maximum:g}{after_number(s.unit)}")


def outside(s: Signal, value: float) -> bool:
    """Whether ``value`` lies outside the range of ``s`` (NaN lies outside any range)."""
    below = s.minimum is not None and not value >= s.minimum
    return below or (s.maximum is not None and not value <= s.maximum)


def range_text(s: Signal) -> str:
    """``[lo, hi] unit``, ``>= lo unit`` or ``<= hi unit``: the range of ``s`` as messages show it."""
    unit = after_number(s.unit)
    if s.minimum is not None and s.maximum is not None:
        return f"[{s.minimum:g}, {s.maximum:g}]{unit}"
    return f">= {s.minimum:g}{unit}" if s.minimum is not None else f"<= {s.maximum:g}{unit}"


def check_ranges(signals: Iterable[Signal], values: Iterable[float], in_step: bool) -> None:
    """Raise StepFailedError naming the first value outside its signal's range; ``in_step`` words it
    as a step that would take the value there (the state then stays at the step's start)."""
    for s, value in zip(signals, values, strict=True):
        if outside(s, value):
            if in_step:
                raise StepFailedError(
                    f"the step would take {s.name} to {float(value)!r}, outside its physical range"
                    f" {range_text(s)}; the state stays at the start of the step"
                )
            raise StepFailedError(
                f"{s.name} = {float(value)!r} is outside its physical range {range_text(s)}"
            )
