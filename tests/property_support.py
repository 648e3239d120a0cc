"""Hypothesis strategies over the units' declared parameters.

A sampled parameter stays inside its declared limits (``fmus.common.variables.Param``): its
default times a factor of ``2**u``, ``u`` uniform in [-1, 1], clipped to the declared range, so
the examples are physically different units, not degenerate ones the unit would refuse.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from hypothesis import strategies as st

from fmus.common.unit import UnitModel


def _declared(model: type[UnitModel], name: str):
    for parameter in model.PARAMETERS:
        if parameter.name == name:
            return parameter
    raise KeyError(f"{model.MODEL_NAME} declares no parameter {name}")


def _inside(parameter, value: float) -> float:
    low, high = parameter.minimum, parameter.maximum
    if low is not None:
        value = max(value, math.nextafter(low, math.inf) if parameter.exclusive_minimum else low)
    if high is not None:
        value = min(value, high)
    return value


def scaled_parameters(model: type[UnitModel], names: Sequence[str], factor: float = 2.0) -> st.SearchStrategy:
    """``{name: value}`` with each named Real parameter its default scaled by up to ``factor``
    either way (log-uniform), inside its declared limits."""
    exponent = math.log2(factor)

    def one(name: str) -> st.SearchStrategy:
        parameter = _declared(model, name)
        default = float(parameter.default)
        return st.floats(-exponent, exponent).map(lambda u: _inside(parameter, default * 2.0**u))

    return st.fixed_dictionaries({name: one(name) for name in names})
