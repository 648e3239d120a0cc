"""FMI 2.0 Co-Simulation adapter of the tire unit: all behaviour is in equations.py."""

from ..common.slave import UnitSlave
from .equations import TireModel


class Tire(UnitSlave):
    """pythonfmu slave exposing :class:`TireModel` as the ``Tire`` FMU."""

    MODEL = TireModel
