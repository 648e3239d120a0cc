"""FMI 2.0 Co-Simulation adapter of the suspension unit: all behaviour is in equations.py."""

from ..common.slave import UnitSlave
from .equations import SuspensionModel


class Suspension(UnitSlave):
    """pythonfmu slave exposing :class:`SuspensionModel` as the ``Suspension`` FMU."""

    MODEL = SuspensionModel
