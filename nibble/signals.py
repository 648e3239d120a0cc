"""Signal processing shared by studies, the demo and the master's summaries."""

from __future__ import annotations

import numpy as np

LBF = 4.4482216152605  # N per lbf
MPH = 0.44704  # m/s per mph


def harmonic_amplitude(time: np.ndarray, signal: np.ndarray, frequency: float) -> float:
    """Amplitude of the ``frequency`` component of ``signal`` by least squares over whole data.

    Fits ``a cos + b sin + c`` so that a mean offset (a static load, say) does not leak in; call
    it on a steady-state window that spans several periods.
    """
    w = 2.0 * np.pi * frequency * time
    basis = np.column_stack([np.cos(w), np.sin(w), np.ones_like(time)])
    coefficients, *_ = np.linalg.lstsq(basis, signal, rcond=None)
    return float(np.hypot(coefficients[0], coefficients[1]))


def steady_window(time: np.ndarray, frequency: float, periods: int) -> np.ndarray:
    """Boolean mask of the last whole ``periods`` periods of ``frequency`` in ``time``."""
    span = periods / frequency
    return time >= time[-1] - span - 1e-12
