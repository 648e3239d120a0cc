"""FMI 2.0 Co-Simulation adapter of the playback tire: all behaviour is in equations.py."""

from ..common.slave import UnitSlave
from .equations import PlaybackTireModel


class PlaybackTire(UnitSlave):
    """pythonfmu slave exposing :class:`PlaybackTireModel` as the ``PlaybackTire`` FMU."""

    MODEL = PlaybackTireModel
