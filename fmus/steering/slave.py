"""FMI 2.0 Co-Simulation adapter of the steering unit: all behaviour is in equations.py."""

from ..common.slave import UnitSlave
from .equations import SteeringModel


class Steering(UnitSlave):
    """pythonfmu slave exposing :class:`SteeringModel` as the ``Steering`` FMU."""

    MODEL = SteeringModel
