"""The thesis set at the thesis's 250 Hz communication step (4 ms), 30 g at 70 mph.

The thesis set must run there without silently diverging. Each coupling scheme
the master offers, the tire's other way of reading its held hub inputs (the unit default: the
start of the step, a forward path; the set reads them as the end) and the thesis's own scheme
run the case at 4 ms; the outcome is put beside the default-step run:

* stops: the run ends with a named divergence or failure;
* flagged: it completes, its energy monitor marks it inaccurate, and it is more than 35 % (the
  acceptance band of the thesis set) from the default-step run or unstable;
* silent: it says ``complete`` but is more than 35 % off, or unstable;
* runs: it completes within 35 % of the default-step run (``runs, flagged inaccurate`` when its
  energy monitor, whose 5 % limit is far inside that band, marks it).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any

from ..defaults import ALGORITHM, ALGORITHMS
from ..nvh import NibbleSummary
from ..sweep.cache import RESULT_STATUSES
from .runs import Runner
from .validation import WITHIN_30G as BAND  # the thesis set's +-35 % acceptance band

THESIS_STEP_S = 0.004  # Ch. 6: 250 Hz

#: (label, algorithm, extra parameters): every scheme of the master on the set as it is, then the
#: default scheme with the tire's forward hub path (the unit default) and as the thesis's own scheme
_DEFAULT = ALGORITHMS[ALGORITHM].title
_AS_SET = " (the set: hub inputs read as the step's end)"
SCHEMES: tuple[tuple[str, str, tuple[tuple[str, bool], ...]], ...] = (
    *((s.title + (_AS_SET if name == ALGORITHM else ""), name, ()) for name, s in ALGORITHMS.items()),
    (f"{_DEFAULT}, hub path forward from the step's start (the unit default)", ALGORITHM,
     (("tire.hub_inputs_at_step_end", False),)),
    (f"{_DEFAULT}, hub held over the step (the thesis's scheme)", ALGORITHM,
     (("tire.hub_held_over_step", True), ("tire.hub_inputs_at_step_end", False))),
)  # fmt: skip

_COMPARED = ("sw_acc_deg_s2", "tie_rod_force_lbf", "fx_hub_n", "fz_hub_n")


def verdict(record: Mapping[str, Any], reference: NibbleSummary) -> tuple[str, str]:
    """(outcome, why) for the record of a 4 ms run against the default step's (module docstring)."""
    status = record.get("status")
    if status not in RESULT_STATUSES:
        return "stops", f"{status}: {record.get('message', '')}".strip()
    summary = NibbleSummary.from_dict(record["summary"])
    off = [
        f"{name} {getattr(summary, name) / getattr(reference, name):.2f}x"
        for name in _COMPARED
        if abs(getattr(summary, name) / getattr(reference, name) - 1.0) > BAND
    ]
    flag = f"inaccurate: {record.get('message', '')}" if status == "inaccurate" else "complete"
    if off or not summary.stable:
        return ("flagged" if status == "inaccurate" else "silent"), (
            (", ".join(off) if off else "unstable") + f"; {flag}"
        )
    if status == "inaccurate":
        return "runs, flagged inaccurate", f"within {BAND * 100:.0f} % of the default step; {flag}"
    return "runs", f"complete, within {BAND * 100:.0f} % of the default step"


def thesis_step_section(runner: Runner, reference: NibbleSummary | None) -> tuple[str, list]:
    """Section 8 and its two acceptance items (no silent divergence; runs at 4 ms)."""
    base = runner.case("Thesis", 70.0, 30.0)
    cases = [
        dataclasses.replace(base, step=THESIS_STEP_S, algorithm=algorithm, extra=base.extra + extra)
        for _, algorithm, extra in SCHEMES
    ]
    records = runner.records(cases, "thesis set at 4 ms")
    lines = [
        "## 8. The thesis set at the thesis's 250 Hz step (30 g, 70 mph)",
        "",
        "Each coupling scheme at 4 ms beside the default-step run of section 1. *Stops*: a named"
        " divergence or failure; *flagged*: its energy monitor marks it inaccurate and it is more"
        " than 35 % off; *silent*: it says complete but is more than 35 % off; *runs*: it completes"
        " within 35 % (the monitor's 5 % limit, far inside that band, may still flag it).",
        "",
        "| scheme | outcome | SW acc. [deg/s2] | tie rod [lbf] | Fx_hub [N] | Fz_hub [N]"
        " | what the run says |",
        "|---|---|---|---|---|---|---|",
    ]
    if reference is None:
        lines = [*lines[:3], "", "The default-step run failed: nothing to compare with.", ""]
        return "\n".join(lines), [
            ("thesis set at 4 ms: no scheme diverges silently", False, "no default-step run"),
            ("thesis set runs at 4 ms within 35 % of the default step", False, "no default-step run"),
        ]
    outcomes = []
    for (label, _, _), record in zip(SCHEMES, records, strict=True):
        kind, why = verdict(record, reference)
        outcomes.append((label, kind))
        lines.append(f"| {label} | {kind} | {_values(record)} | {_short(why)} |")
    ref = " | ".join(f"{getattr(reference, n):.3g}" for n in _COMPARED)
    lines += [f"| default step, {_DEFAULT} (section 1) | reference | {ref} | |", ""]
    silent = [label for label, kind in outcomes if kind == "silent"]
    running = [f"{label} ({kind})" for label, kind in outcomes if kind.startswith("runs")]
    items = [
        (
            "thesis set at 4 ms: no scheme diverges silently",
            not silent,
            "silent: " + ", ".join(silent) if silent else f"none of {len(outcomes)} schemes is silent",
        ),
        (
            "thesis set runs at 4 ms within 35 % of the default step",
            bool(running),
            ", ".join(running) if running else "no scheme (each stops or is flagged)",
        ),
    ]
    return "\n".join(lines), items


def _values(record: Mapping[str, Any]) -> str:
    if "summary" not in record:
        return " | ".join("-" for _ in _COMPARED)
    s = NibbleSummary.from_dict(record["summary"])
    return " | ".join(f"{getattr(s, n):.3g}" for n in _COMPARED)


def _short(text: str, limit: int = 160) -> str:
    text = " ".join(text.split()).replace("|", "/")
    return text if len(text) <= limit else text[: limit - 3] + "..."
