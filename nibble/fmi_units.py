"""Unit strings (``N.m/rad``, ``kg.m2``, ``m/s2``) to FMI 2.0 ``BaseUnit`` exponents."""

from __future__ import annotations

import re
from collections import Counter

SI_BASE = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")

# Derived symbols used in this project, as exponents of the SI base units.
DERIVED: dict[str, dict[str, int]] = {
    "N": {"kg": 1, "m": 1, "s": -2},
    "Hz": {"s": -1},
    "Pa": {"kg": 1, "m": -1, "s": -2},
    "J": {"kg": 1, "m": 2, "s": -2},
    "W": {"kg": 1, "m": 2, "s": -3},
    "g": {"kg": 1},  # with factor 1e-3, see FACTORS
    "deg": {"rad": 1},
}
FACTORS = {"g": 1e-3, "deg": 3.141592653589793 / 180.0}

_FACTOR = re.compile(r"^([A-Za-z]+)(-?\d+)?$")


def base_exponents(unit: str) -> tuple[dict[str, int], float]:
    """Exponents of the SI base units and the factor to SI for a unit string."""
    if unit in ("", "1"):
        return {}, 1.0
    numerator, _, denominator = unit.partition("/")
    exponents: Counter[str] = Counter()
    factor = 1.0
    for part, sign in ((numerator, 1), (denominator, -1)):
        if not part or part == "1":
            continue
        for token in part.split("."):
            match = _FACTOR.match(token)
            if not match:
                raise ValueError(f"cannot parse unit {unit!r} (factor {token!r})")
            symbol, power = match.group(1), int(match.group(2) or 1)
            if symbol in SI_BASE:
                exponents[symbol] += sign * power
            elif symbol in DERIVED:
                for base, e in DERIVED[symbol].items():
                    exponents[base] += sign * power * e
                factor *= FACTORS.get(symbol, 1.0) ** (sign * power)
            else:
                raise ValueError(f"unknown unit symbol {symbol!r} in {unit!r}")
    return {k: v for k, v in exponents.items() if v}, factor
