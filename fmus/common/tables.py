"""A unit's declarations read from the markdown tables beside its code (``<unit>/declarations.md``).

The tables are the one place a parameter, input, output or state is written: name, default or
start value, unit, limits, options and description with its source, as a reader of the thesis
expects a parameter table to look. `variables.Param` and `variables.Signal` are built from them.

Format: a ``## Heading`` names each table; a table is a header row, a separator row and one row
per variable, cells separated by ``|``. Columns (by header name, any order):

* ``name``; ``unit`` (FMI/Modelica unit string; empty or ``1`` for dimensionless);
* ``default`` (parameters) or ``start`` (signals): a number, ``true``/``false``, or a number
  followed by a conversion to SI: ``5 lbf`` (times lbf in N), ``0.0281 /lbf`` (per lbf),
  ``412 mm``, ``1 deg``;
* ``limits``: comma-separated ``> a``, ``>= a``, ``<= b`` or ``in {0, 1}`` (an Integer choice);
* ``options``: comma-separated ``tunable``, ``integer``, ``boolean``;
* ``description``.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping
from functools import cache
from pathlib import Path

from .variables import Param, Signal

# Unit constants as scipy.constants defines them, operation for operation (the same bits, so the
# derived values and the generated C do not change), without the half second its import takes:
# the international inch, foot, yard and mile, the avoirdupois pound (7000 grains) and standard
# gravity (both exact by definition, NIST SP 811 B.8), the degree.
_FOOT = 12 * 0.0254
mph = 1760 * (3 * _FOOT) / (60 * 60.0)  # m/s per mile per hour
lbf = 7000 * 64.79891e-6 * 9.80665  # N per pound-force
degree = math.pi / 180  # rad per degree

#: Conversions a default may name (value in SI per unit named).
CONVERSIONS: Mapping[str, float] = {"lbf": lbf, "mm": 1e-3, "mph": mph, "deg": degree}


class DeclarationError(ValueError):
    """A declarations table that cannot be read: names the file, the row and what is wrong."""


@cache
def read_tables(path: Path) -> dict[str, list[dict[str, str]]]:
    """Every table of the markdown file, by its heading: a list of ``{column: cell}`` rows (read
    once per file and shared: callers do not change them)."""
    tables: dict[str, list[dict[str, str]]] = {}
    heading, header = None, None
    for number, line in enumerate(path.read_text(encoding="utf-8").splitlines(), start=1):
        text = line.strip()
        if text.startswith("## "):
            heading, header = text[3:].strip(), None
            tables[heading] = []
        elif text.startswith("|") and heading is not None:
            cells = [c.strip() for c in text.strip("|").split("|")]
            if header is None:
                header = cells
            elif set(text) <= set("|-: "):
                continue  # the separator row
            elif len(cells) != len(header):
                raise DeclarationError(
                    f"{path.name}:{number}: {len(cells)} cells, the header has {len(header)}"
                )
            else:
                tables[heading].append(dict(zip(header, cells, strict=True)))
        elif not text:
            header = None  # a blank line ends a table
    return tables


def _number(text: str, where: str) -> float:
    match = re.fullmatch(r"([-+0-9.eE]+)\s*(/?)\s*([A-Za-z]*)", text)
    if match is None:
        raise DeclarationError(f"{where}: '{text}' is not a number")
    value = float(match.group(1))
    if match.group(3):
        if match.group(3) not in CONVERSIONS:
            known = ", ".join(sorted(CONVERSIONS))
            raise DeclarationError(f"{where}: unknown conversion '{match.group(3)}' (one of {known})")
        factor = CONVERSIONS[match.group(3)]
        value = value / factor if match.group(2) else value * factor
    return value


def limits(text: str, where: str) -> dict[str, object]:
    """The keyword arguments of a ``limits`` cell (see the module docstring)."""
    found: dict[str, object] = {}
    choice = re.fullmatch(r"in \{([^}]*)\}", text)
    if choice:
        return {"choices": tuple(int(c) for c in choice.group(1).split(","))}
    for condition in filter(None, (c.strip() for c in text.split(","))):
        operator, _, value = condition.partition(" ")
        bound = _number(value, where)
        if operator in (">", ">="):
            found.update(minimum=bound, exclusive_minimum=operator == ">")
        elif operator == "<=":
            found["maximum"] = bound
        else:
            raise DeclarationError(f"{where}: limit '{condition}' (use > a, >= a, <= b or in {{...}})")
    return found


def signal_limits(text: str, where: str) -> dict[str, float]:
    """The range of a signal's ``limits`` cell: ``minimum`` and ``maximum``, both inclusive."""
    bounds = limits(text, where)
    bounds.pop("exclusive_minimum", None)
    return bounds  # type: ignore[return-value]


def _unit(row: Mapping[str, str]) -> str:
    return row.get("unit", "") or ""


def parameters(path: Path, heading: str = "Parameters") -> tuple[Param, ...]:
    """The parameters of the table ``heading`` of ``path``."""
    out = []
    for row in read_tables(path)[heading]:
        where = f"{path.name}, parameter {row['name']}"
        options = {o.strip() for o in row.get("options", "").split(",") if o.strip()}
        unknown = options - {"tunable", "integer", "boolean"}
        if unknown:
            raise DeclarationError(f"{where}: unknown option {sorted(unknown)[0]!r}")
        default: float | int | bool
        if "boolean" in options:
            kind: type = bool
            default = {"true": True, "false": False}[row["default"].lower()]
        elif "integer" in options:
            kind, default = int, int(row["default"])
        else:
            kind, default = float, _number(row["default"], where)
        out.append(
            Param(
                row["name"],
                default,
                _unit(row),
                row["description"],
                kind=kind,
                tunable="tunable" in options,
                **limits(row.get("limits", ""), where),  # type: ignore[arg-type]
            )
        )
    return tuple(out)


def signals(path: Path, heading: str) -> tuple[Signal, ...]:
    """The inputs, outputs or states of the table ``heading`` of ``path``."""
    out = []
    for row in read_tables(path)[heading]:
        where = f"{path.name}, {heading} {row['name']}"
        start = _number(row["start"], where) if row.get("start") else 0.0
        bounds = signal_limits(row.get("limits", ""), where)
        out.append(Signal(row["name"], _unit(row), row["description"], start, **bounds))  # type: ignore[arg-type]
    return tuple(out)


def constants(path: Path, heading: str) -> dict[str, float]:
    """The ``name``/``value`` rows of the table ``heading`` of ``path`` (a value may name a
    conversion, as a default does)."""
    rows = read_tables(path)[heading]
    return {row["name"]: _number(row["value"], f"{path.name}, {heading} {row['name']}") for row in rows}
