"""What the steering unit declares, read from the tables of ``declarations.md``: the Table 5.1
parameters with the K&C-test values of the F-150 set, the column element of eq. 5.6/5.7, the
friction switches, the driver and the opposite corner, and the outputs and states. The equations
are in `equations.py`.
"""

from __future__ import annotations

from pathlib import Path

from ..common import tables
from ..common.roles import STEERING
from . import driver
from . import opposite_corner as oc

#: The tables of this unit's declarations (what each variable is, with its source).
DECLARATIONS = Path(__file__).with_name("declarations.md")

OUTPUTS = (*STEERING.outputs, *tables.signals(DECLARATIONS, "Outputs"), *oc.OUTPUTS)
#: The state vector in order (equations.I_Y_RACK ...); states that are outputs share their declaration.
_BY_NAME = {o.name: o for o in OUTPUTS}
STATES = (
    *(
        _BY_NAME[name]
        for name in (
            "y_rack", "y_housing", "sw_angle", "vy_rack",
            "vy_housing", "sw_rate", "z_rack_housing", "z_column",
        )
    ),
    *tables.signals(DECLARATIONS, "Estimator states"),
    *oc.STATES,
    *tables.signals(DECLARATIONS, "Assist states"),
)  # fmt: skip

PARAMETERS = (*tables.parameters(DECLARATIONS), *driver.PARAMETERS, *oc.PARAMETERS)
