"""FMU variables as the master sees them: name, value reference, type, causality, unit, start;
grouping by FMI type for the typed get/set calls, and conversion of a value to a variable's type."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from .errors import ParameterError
from .ssp import ParameterValue


@dataclass(frozen=True)
class Variable:
    name: str
    value_reference: int
    type: str  # Real | Integer | Boolean | String | Enumeration
    causality: str
    variability: str
    unit: str | None
    start: str | None = None
    minimum: float | None = None  # declared min/max of a Real or Integer (inclusive, as in FMI)
    maximum: float | None = None


def _bound(text: Any) -> float | None:
    try:
        value = float(text)
    except (TypeError, ValueError):
        return None
    return value if math.isfinite(value) else None


def variables_of(description: Any) -> dict[str, Variable]:
    """The variables of an FMPy ``ModelDescription`` by name."""
    return {
        v.name: Variable(
            v.name,
            v.valueReference,
            v.type,
            v.causality,
            v.variability,
            v.unit,
            v.start,
            _bound(getattr(v, "min", None)),
            _bound(getattr(v, "max", None)),
        )  # fmt: skip
        for v in description.modelVariables
    }


def describe_minimum(minimum: float) -> str:
    """``>= m``; ``> 0`` for the smallest positive double (FMI's min is inclusive, so "> 0" is
    declared as that number, see fmus.packaging.pythonfmu_fmu)."""
    return "> 0" if minimum == math.ulp(0.0) else f">= {minimum:g}"


def check_range(value: float, variable: Variable, key: str) -> None:
    """Refuse a value outside the variable's declared min/max, naming the limit (and its unit)."""
    unit = f" {variable.unit}" if variable.unit not in (None, "", "1") else ""
    if variable.minimum is not None and value < variable.minimum:
        limit = describe_minimum(variable.minimum)
        raise ParameterError(f"{key} = {value!r} is invalid: it must be {limit}{unit} (declared minimum)")
    if variable.maximum is not None and value > variable.maximum:
        limit = f"<= {variable.maximum:g}{unit}"
        raise ParameterError(f"{key} = {value!r} is invalid: it must be {limit} (declared maximum)")


def by_type(variables: Sequence[Variable]) -> list[tuple[str, list[int], list[int]]]:
    """[(FMI type, value references, positions)]; one group when all are Real (the usual case)."""
    if all(v.type == "Real" for v in variables):
        return [("Real", [v.value_reference for v in variables], list(range(len(variables))))]
    groups: dict[str, tuple[list[int], list[int]]] = {}
    for index, variable in enumerate(variables):
        vrs, positions = groups.setdefault(variable.type, ([], []))
        vrs.append(variable.value_reference)
        positions.append(index)
    return [(type_name, vrs, positions) for type_name, (vrs, positions) in groups.items()]


def convert(value: Any, variable: Variable, key: str) -> Any:
    """Convert a parameter value to the FMU variable's type, refusing lossy conversions."""
    if isinstance(value, ParameterValue):
        if value.unit is not None and variable.unit is not None and value.unit != variable.unit:
            raise ParameterError(
                f"parameter '{key}': value given in '{value.unit}' but the FMU variable is in "
                f"'{variable.unit}' (no unit conversion is done)"
            )
        if value.type not in (variable.type, "Real", "Integer") and not (
            value.type == "String" and variable.type == "String"
        ):
            raise ParameterError(f"parameter '{key}': {value.type} value for a {variable.type} variable")
        value = value.value
    try:
        if variable.type == "Real":
            if isinstance(value, (bool, str)):
                raise TypeError
            number = float(value)
            if not math.isfinite(number):
                raise ParameterError(f"{key} = {value!r} is invalid: it must be a finite number")
            check_range(number, variable, key)
            return number
        if variable.type in ("Integer", "Enumeration"):
            if isinstance(value, (bool, str)) or float(value) != int(value):
                raise TypeError
            check_range(int(value), variable, key)
            return int(value)
        if variable.type == "Boolean":
            if isinstance(value, str):
                if value.lower() not in ("true", "false", "1", "0"):
                    raise TypeError
                return value.lower() in ("true", "1")
            if value not in (0, 1):  # accepts bools and 0/1
                raise TypeError
            return bool(value)
        if variable.type == "String":
            return str(value)
    except (TypeError, ValueError, OverflowError):
        pass
    raise ParameterError(f"parameter '{key}': value {value!r} cannot be used for a {variable.type} variable")
