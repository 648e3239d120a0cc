"""The registry of this project's units: model identifier -> folder, role, equations, adapter.

The one table the build, the contract check, the monolithic reference, the benchmarks and the
tests read. Each unit lives in ``fmus/<folder>/`` (equations, derivation, generated code,
adapter); its role (``fmus.common.roles``) says which contract signals it carries.
"""

from __future__ import annotations

import importlib
from collections.abc import Mapping
from dataclasses import dataclass

from .common.roles import ROLES, STEERING, SUSPENSION, TIRE, Role
from .common.unit import UnitModel
from .common.variables import Param
from .playback_tire.equations import PlaybackTireModel
from .steering.equations import SteeringModel
from .suspension.equations import SuspensionModel
from .tire.equations import TireModel


@dataclass(frozen=True)
class Unit:
    """One unit: its FMI model identifier, folder under ``fmus/``, role and equations class."""

    model_identifier: str
    folder: str
    role: Role
    model: type[UnitModel]

    @property
    def package(self) -> str:
        return f"fmus.{self.folder}"

    def slave_class(self) -> type:
        """The pythonfmu adapter class (``fmus/<folder>/slave.py``; imports pythonfmu)."""
        return getattr(importlib.import_module(f"{self.package}.slave"), self.model_identifier)


#: Every unit, the reference implementation of each role first.
UNITS = (
    Unit("Tire", "tire", TIRE, TireModel),
    Unit("Suspension", "suspension", SUSPENSION, SuspensionModel),
    Unit("Steering", "steering", STEERING, SteeringModel),
    Unit("PlaybackTire", "playback_tire", TIRE, PlaybackTireModel),
)
BY_IDENTIFIER = {u.model_identifier: u for u in UNITS}


def unit(model_identifier: str) -> Unit:
    """The unit with this FMI model identifier; KeyError naming the known ones."""
    try:
        return BY_IDENTIFIER[model_identifier]
    except KeyError:
        known = ", ".join(BY_IDENTIFIER)
        raise KeyError(
            f"no unit with model identifier {model_identifier!r}; this project has {known}"
        ) from None


def reference_unit(role: str) -> Unit:
    """This project's own implementation of a role (``Tire`` for ``tire``), the SSD's default."""
    if role not in ROLES:
        raise KeyError(f"no role {role!r}; roles are {', '.join(ROLES)}")
    return next(u for u in UNITS if u.role.name == role)


def equations(model_identifier: str, parameters: Mapping[str, object] | None = None) -> UnitModel:
    """The equations of one of this project's FMUs with ``parameters`` applied (for the monolithic
    reference: an FMU of another vendor has no equations here, and this raises KeyError)."""
    return unit(model_identifier).model(parameters)


def declared_parameter(key: str) -> Param:
    """The declaration of ``role.name`` in the role's reference unit (e.g. ``steering.Isw``)."""
    role, name = key.split(".", 1)
    return next(p for p in reference_unit(role).model.PARAMETERS if p.name == name)
