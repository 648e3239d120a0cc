"""What the suspension unit declares, read from the tables of ``declarations.md``: the Table 4.1
hard points, the FMU parameters (Table 4.2 masses, inertias, bushings, spring and damper; the
model switches of the thesis set) and the outputs; here the generalized coordinates of App. C
and the states. The equations are in `equations.py`.

Klca unit. Table 4.2 prints Klca = 497,500 "N/mm". We take N/m: (1) it is the same order as
Kuca = 303,000 N/m printed in N/m, (2) the thesis says the bushings are ~30x stiffer radially
than axially; 497.5 kN/mm axially would mean ~1.5e10 N/m radially, far beyond any rubber
bushing, while 0.5 kN/mm axial / 15 kN/mm radial is a typical control-arm bushing, (3) the
modal analysis (nibble/studies/suspension.py): with N/m the fore-aft modes are an overdamped
pole at 10.6 Hz and a 16.9 Hz mode with damping ratio 0.90 (no resonant peak), consistent
with the thesis's "no suspension resonance below 20 Hz"; N/mm moves them to 13/58 Hz (overdamped) and adds a
lightly damped 738 Hz bushing mode, and leaves the 1-20 Hz picture unchanged, so only (1) and
(2) discriminate. The 14.8 Hz toe (kingpin) mode with the rack held (2 % damping) is not a
Klca effect: it is the wheel assembly's It = 1.2 kg.m2 on the tie rod; App. C's listing omits
the wheel assembly, which puts that mode at 53 Hz (results/suspension/summary.md).

Defaults are the F-150 case (nibble/parameter_sets.py ``F150``; docs/DECISIONS.md): the App. C
switches off (wheel assembly on the knuckle, Fy at the contact point, damper on its axis) and the
calibrated toe-path stiffness ``Ktr = 1.54 MN/m``; the thesis set turns the switches on and uses
Table 4.2's 650 kN/m.
"""

from __future__ import annotations

from pathlib import Path

from ..common import tables
from ..common.roles import SUSPENSION
from ..common.variables import Param, Signal

#: The tables of this unit's declarations (what each variable is, with its source).
DECLARATIONS = Path(__file__).with_name("declarations.md")
MM = tables.CONVERSIONS["mm"]  # Table 4.1 is in mm

Q_NAMES = ("alpha_uca", "DX_uca", "alpha_lca", "DX_lca", "theta", "phi", "psi")
Q_UNITS = ("rad", "m", "rad", "m", "rad", "rad", "rad")
PSI = 6  # index of the toe coordinate


def _geometry_params() -> tuple[Param, ...]:
    """One parameter per coordinate of each Table 4.1 hard point, in m."""
    out = []
    for row in tables.read_tables(DECLARATIONS)["Hard points"]:
        for axis in "xyz":
            description = f"{row['description']}, {axis} (Table 4.1)"
            out.append(Param(f"{row['point']}_{axis}", float(row[axis]) * MM, "m", description))
    return tuple(out)


PARAMETERS: tuple[Param, ...] = (*_geometry_params(), *tables.parameters(DECLARATIONS))

INPUTS = SUSPENSION.all_inputs

#: The physical range of each coordinate and rate (the table "Coordinates").
_RANGES = {
    row["name"]: tables.signal_limits(row["limits"], f"{DECLARATIONS.name}, coordinate {row['name']}")
    for row in tables.read_tables(DECLARATIONS)["Coordinates"]
}

OUTPUTS = (
    *SUSPENSION.all_outputs,
    *tables.signals(DECLARATIONS, "Outputs"),
    *(
        Signal(n, u, f"generalized coordinate {n} (App. C)", **_RANGES[n])
        for n, u in zip(Q_NAMES, Q_UNITS, strict=True)
    ),
)

STATES = tuple(
    Signal(n, u, f"coordinate {n}", **_RANGES[n]) for n, u in zip(Q_NAMES, Q_UNITS, strict=True)
) + tuple(
    Signal(f"d_{n}", u + "/s", f"rate of {n}", **_RANGES[f"d_{n}"])
    for n, u in zip(Q_NAMES, Q_UNITS, strict=True)
)
