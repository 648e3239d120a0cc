"""The interface contract (docs/CONTRACT.md) as declarations: each role's signals and parameters.

Written once. Every unit of a role (the rigid-ring ``Tire`` and the ``PlaybackTire`` for the
tire role, ``Suspension``, ``Steering``) declares its contract inputs and outputs from here and
adds its own internal outputs after them; ``nibble check`` compares an FMU (ours or an OEM's)
with the same declarations. Signals exchanged between two roles (hub kinematics, hub forces,
rack motion) are declared once and used by both sides, so their names, units and start values
cannot drift apart. Frame: ISO 8855 (X forward, Y left = outboard for the front-left corner,
Z up); displacements from the static equilibrium of the design configuration.

*Optional* signals were added to the contract after units were written against it: a unit
without them still connects (the receiving input keeps its start value) and ``nibble check``
reports them as missing, not as an error.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from . import tables
from .variables import Signal

#: The contract's tables (each signal and parameter with its unit and meaning).
CONTRACT = Path(__file__).with_name("contract.md")

#: Static wheel load of the design case: the start value of ``Fz_hub`` on both sides.
FZ_STATIC_N = 6500.0
HUB_KINEMATICS = tables.signals(CONTRACT, "Hub kinematics")
HUB_FORCES = tables.signals(CONTRACT, "Hub forces")
RACK_MOTION = tables.signals(CONTRACT, "Rack motion")
(RACK_FORCE,) = tables.signals(CONTRACT, "Rack force")
#: Optional signals (docs/CONTRACT.md): the road's moment on the tire about the contact
#: normal, and the lateral velocity of the contact point that the tire's transient slip needs.
CONTACT_MOMENT, CONTACT_VELOCITY = tables.signals(CONTRACT, "Contact")


@dataclass(frozen=True)
class ContractParameter:
    """A parameter every unit of a role has under this name (studies and SSV files set it)."""

    name: str
    unit: str
    kind: type = float  # float -> Real, int -> Integer, bool -> Boolean
    minimum: float | None = None  # a unit of the role declares the same limits
    maximum: float | None = None

    @property
    def fmi_type(self) -> str:
        return {float: "Real", int: "Integer", bool: "Boolean"}[self.kind]


def _parameters(role: str) -> tuple[ContractParameter, ...]:
    kinds = {"Real": float, "Integer": int, "Boolean": bool}
    out = []
    for row in tables.read_tables(CONTRACT)[f"{role} parameters"]:
        limits = tables.limits(row.get("limits", ""), f"contract, parameter {row['name']}")
        limits.pop("exclusive_minimum", None)
        out.append(ContractParameter(row["name"], row["unit"], kinds[row["type"]], **limits))  # type: ignore[arg-type]
    return tuple(out)


@dataclass(frozen=True)
class Role:
    """What the contract requires of a unit in one place of the front corner."""

    name: str  # also the SSD component name
    inputs: tuple[Signal, ...]
    outputs: tuple[Signal, ...]
    parameters: tuple[ContractParameter, ...]
    optional_inputs: tuple[Signal, ...] = ()
    optional_outputs: tuple[Signal, ...] = ()

    @property
    def all_inputs(self) -> tuple[Signal, ...]:
        """The contract inputs, optional ones last (what a unit of this project declares)."""
        return (*self.inputs, *self.optional_inputs)

    @property
    def all_outputs(self) -> tuple[Signal, ...]:
        return (*self.outputs, *self.optional_outputs)


TIRE = Role(
    "tire",
    inputs=(*tables.signals(CONTRACT, "Tire inputs"), *HUB_KINEMATICS),
    outputs=(*HUB_FORCES, *tables.signals(CONTRACT, "Tire outputs")),
    parameters=_parameters("Tire"),
    optional_inputs=(CONTACT_VELOCITY,),
    optional_outputs=(CONTACT_MOMENT,),
)
SUSPENSION = Role(
    "suspension",
    inputs=(*HUB_FORCES, *RACK_MOTION),
    outputs=(*HUB_KINEMATICS, *tables.signals(CONTRACT, "Suspension outputs"), RACK_FORCE),
    parameters=_parameters("Suspension"),
    optional_inputs=(CONTACT_MOMENT,),
    optional_outputs=(CONTACT_VELOCITY,),
)
STEERING = Role(
    "steering",
    inputs=(RACK_FORCE,),
    outputs=(*RACK_MOTION, *tables.signals(CONTRACT, "Steering outputs")),
    parameters=_parameters("Steering"),
)

#: Rack travel either side of centre [m]: a suspension refuses a rack position beyond it.
RACK_TRAVEL_M = float(RACK_MOTION[0].maximum)  # type: ignore[arg-type]
#: Highest vehicle speed a tire accepts [m/s] (the contract's limit of ``speed``).
MAX_SPEED_M_S = float(TIRE.inputs[0].maximum)  # type: ignore[arg-type]
#: Largest imbalance (or counterbalance) mass a tire accepts [kg] (the contract's limit).
MAX_IMBALANCE_KG = float(next(p.maximum for p in TIRE.parameters if p.name == "imbalance_mass"))  # type: ignore[arg-type]

#: The roles by name, in the thesis's Gauss-Seidel order (tire, suspension, steering).
ROLES = {role.name: role for role in (TIRE, SUSPENSION, STEERING)}

#: Power bonds between roles: (effort role, effort signal, flow role, flow signal). The force of
#: the wheel on the spindle times the spindle's velocity, and the tie rod's force on the rack times
#: the rack's velocity, are the power one unit passes to the other (master.monitor checks it).
POWER_BONDS = (
    ("tire", "Fx_hub", "suspension", "vx_hub"),
    ("tire", "Fz_hub", "suspension", "vz_hub"),
    ("suspension", "F_rack", "steering", "vy_rack"),
)
