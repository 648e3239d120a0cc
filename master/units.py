"""FMI-style unit strings (``N.m/rad``, ``kg.m2``, ``m/s2``) as SI base-unit exponents.

One parser for every place that declares units: the modelDescriptions ``nibble build``
completes (FMI 2.0 ``BaseUnit``) and the SSDs the writer produces (SSP ``ssc:BaseUnit``).
Factors join with ``.``, one ``/`` divides, integer exponents follow the symbol; ``"1"`` is
dimensionless.
"""

from __future__ import annotations

import re

BASE_UNITS = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")

# Symbol -> (SI base-unit exponents, factor).
UNIT_SYMBOLS: dict[str, tuple[dict[str, int], float]] = {
    "kg": ({"kg": 1}, 1.0),
    "g": ({"kg": 1}, 1e-3),
    "m": ({"m": 1}, 1.0),
    "mm": ({"m": 1}, 1e-3),
    "s": ({"s": 1}, 1.0),
    "A": ({"A": 1}, 1.0),
    "K": ({"K": 1}, 1.0),
    "mol": ({"mol": 1}, 1.0),
    "cd": ({"cd": 1}, 1.0),
    "rad": ({"rad": 1}, 1.0),
    "deg": ({"rad": 1}, 3.141592653589793 / 180.0),
    "ms": ({"s": 1}, 1e-3),
    "mrad": ({"rad": 1}, 1e-3),
    "rpm": ({"rad": 1, "s": -1}, 2.0 * 3.141592653589793 / 60.0),
    "N": ({"kg": 1, "m": 1, "s": -2}, 1.0),
    "kN": ({"kg": 1, "m": 1, "s": -2}, 1e3),
    "Pa": ({"kg": 1, "m": -1, "s": -2}, 1.0),
    "J": ({"kg": 1, "m": 2, "s": -2}, 1.0),
    "W": ({"kg": 1, "m": 2, "s": -3}, 1.0),
    "Hz": ({"s": -1}, 1.0),
    "1": ({}, 1.0),
}

_TOKEN = re.compile(r"^([A-Za-z]+|1)(-?\d+)?$")


def base_unit(unit: str) -> tuple[dict[str, int], float]:
    """SI base-unit exponents and factor of an FMI-style unit string ('N.m/rad' -> kg m2 s-2 rad-1)."""
    exponents: dict[str, int] = {}
    factor = 1.0
    for index, part in enumerate(unit.split("/")):
        sign = 1 if index == 0 else -1
        for token in part.split("."):
            match = _TOKEN.match(token)
            if not match or match.group(1) not in UNIT_SYMBOLS:
                raise ValueError(f"unit '{unit}': cannot interpret '{token}' (known: {sorted(UNIT_SYMBOLS)})")
            power = sign * int(match.group(2) or 1)
            symbol_exponents, symbol_factor = UNIT_SYMBOLS[match.group(1)]
            factor *= symbol_factor**power
            for base, exponent in symbol_exponents.items():
                exponents[base] = exponents.get(base, 0) + exponent * power
    return {b: e for b, e in exponents.items() if e != 0}, factor
