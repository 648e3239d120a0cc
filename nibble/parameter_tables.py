"""The tables of PARAMETER_SETS.md, rendered from the data (`nibble.parameter_sets`) and the units'
declarations, so that the document cannot drift from what the sets hold (a test compares them)."""

from __future__ import annotations

from fmus.registry import declared_parameter

from .parameter_sets import PARAMETER_SETS, Setting, Value


def _shown(value: Value, unit: str) -> str:
    if isinstance(value, bool):
        return str(value).lower()
    text = f"{value:g}"
    return f"{text} {unit}" if unit and unit != "1" else text


def table(name: str) -> str:
    """The markdown table of parameter set ``name``: variable, value, unit default, why."""
    rows = ["| variable | value | unit default | why (source) |", "|---|---|---|---|"]
    settings: dict[str, Setting] = PARAMETER_SETS[name]
    for key, setting in settings.items():
        p = declared_parameter(key)
        value, default = _shown(setting.value, p.unit), _shown(p.default, p.unit)
        rows.append(f"| {key} | {value} | {default} | {setting.why} |")
    return "\n".join(rows)
