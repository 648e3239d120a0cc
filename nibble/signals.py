"""Signal processing shared by the studies, the demo and the run summaries."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np


def harmonic_amplitude(time: np.ndarray, signal: np.ndarray, frequency: float) -> float:
    """Amplitude of the ``frequency`` component of ``signal`` by least squares over whole data.

    Fits ``a cos + b sin + c`` so that a mean offset (a static load, say) does not leak in; call
    it on a steady-state window that spans several periods.
    """
    w = 2.0 * np.pi * frequency * time
    basis = np.column_stack([np.cos(w), np.sin(w), np.ones_like(time)])
    coefficients, *_ = np.linalg.lstsq(basis, signal, rcond=None)
    return float(np.hypot(coefficients[0], coefficients[1]))


def power_spectrum(
    time: np.ndarray, signal: np.ndarray, segment: int = 4096, max_hz: float | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Welch power spectral density of a uniformly sampled signal (Hann segments of at most
    ``segment`` samples, mean removed); frequencies above ``max_hz`` are dropped."""
    from scipy.signal import welch  # here, not at import: scipy.signal takes ~1 s to import

    dt = float(np.median(np.diff(time)))
    f, psd = welch(signal, fs=1.0 / dt, nperseg=min(segment, len(signal)), window="hann", detrend="constant")
    if max_hz is not None:
        keep = f <= max_hz
        f, psd = f[keep], psd[keep]
    return f, psd


def parabolic_peak(frequencies: Sequence[float], values: Sequence[float]) -> float:
    """Frequency of the maximum: vertex of the parabola through the largest sample and its neighbours."""
    f = np.asarray(frequencies, dtype=float)
    v = np.asarray(values, dtype=float)
    i = int(np.argmax(v))
    if i == 0 or i == len(v) - 1:
        return float(f[i])
    coefficients = np.polyfit(f[i - 1 : i + 2], v[i - 1 : i + 2], 2)
    if coefficients[0] >= 0.0:
        return float(f[i])
    return float(-coefficients[1] / (2.0 * coefficients[0]))
