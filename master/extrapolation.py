"""What an input holds over a communication step, as data: the extrapolation of its connection's
samples (`Extrapolation`) and, for the step under way, the values that follow from them
(`History`). The conventions are master.algorithms'.

A connection's value held over [t_n, t_{n+1}] is the mean over the step of the polynomial
through its latest samples; its end-of-step value is that polynomial at t_{n+1}. Both are fixed
sums of the samples with weights that depend only on where the samples are (`hold_weights`,
`extrapolation_weights`), so each step's values come from the samples of every connection at
once, before any instance steps. An input whose source has already been read in the step (a
*fresh* input) takes its latest value as the sample at t_{n+1}: its held value is then a base
from the earlier samples plus a gain times that latest value.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache

import numpy as np


@dataclass(frozen=True)
class Extrapolation:
    """How many of a connection's latest samples its held and end-of-step values go through."""

    name: str
    samples: int

    @property
    def holds_latest(self) -> bool:
        """Through one sample: the held and the end-of-step value are the connection's latest value."""
        return self.samples == 1


#: The extrapolations by name (the polynomial through 1, 2 or 3 samples).
EXTRAPOLATIONS = {
    e.name: e
    for e in (Extrapolation("constant", 1), Extrapolation("linear", 2), Extrapolation("quadratic", 3))
}


@lru_cache(maxsize=256)
def hold_weights(positions: tuple[float, ...]) -> tuple[float, ...]:
    """Weights w_j so that sum(w_j y_j) is the mean over s in [0, 1] of the polynomial through
    the samples (s_j, y_j), s = (t - t_n)/h. Exact for polynomials of degree len(positions)-1."""
    weights = []
    for j, s_j in enumerate(positions):
        basis = np.poly1d([1.0])
        for m, s_m in enumerate(positions):
            if m != j:
                basis *= np.poly1d([1.0, -s_m]) / (s_j - s_m)
        antiderivative = basis.integ()
        weights.append(float(antiderivative(1.0) - antiderivative(0.0)))
    return tuple(weights)


@lru_cache(maxsize=256)
def extrapolation_weights(positions: tuple[float, ...], s: float) -> tuple[float, ...]:
    """Lagrange weights of the polynomial through samples at `positions`, evaluated at `s`."""
    weights = []
    for j, s_j in enumerate(positions):
        w = 1.0
        for m, s_m in enumerate(positions):
            if m != j:
                w *= (s - s_m) / (s_j - s_m)
        weights.append(w)
    return tuple(weights)


class History:
    """The committed samples of every connection (value vectors, the last three steps) and what
    follows from them for the macro step under way (`begin`), per connection index k:

    * ``held_stale[k]``: the value held by an input whose source has not been read yet;
    * ``end_stale[k]``: that input's end-of-step value (the extrapolation to t_{n+1});
    * ``fresh_base[k] + fresh_gain * latest``: the value held by a fresh input.

    A connection that is not numeric (Integer, Boolean) holds its latest value. The lists are
    changed in place, so a reader may keep a reference to them."""

    def __init__(self, extrapolation: Extrapolation, numeric: Sequence[bool]) -> None:
        self.extrapolation = extrapolation
        self.numeric = list(numeric)
        #: the numeric connections' indices, None when every connection is numeric
        self._numeric_indices = None if all(numeric) else [k for k, n in enumerate(numeric) if n]
        self.samples: deque[tuple[int, list]] = deque(maxlen=3)  # (step index, values)
        self.held_stale: list = []
        self.end_stale: list = []
        self.fresh_base: list = []
        self.fresh_gain = 1.0

    def commit(self, step_index: int, values: Sequence) -> None:
        self.samples.append((step_index, list(values)))

    def begin(self, n: int) -> None:
        """The values of macro step `n` from the samples up to t_n (nothing to prepare when
        inputs hold their latest value)."""
        if self.extrapolation.holds_latest:
            return
        order = self.extrapolation.samples - 1
        committed = [(i, v) for i, v in self.samples if i <= n][-(order + 1) :]
        stale = tuple(float(i - n) for i, _ in committed)
        vectors = [v for _, v in committed]
        keep = max(0, len(stale) - order)  # with the fresh sample: the last `order` before it
        w_stale, w_end = hold_weights(stale), extrapolation_weights(stale, 1.0)
        w_fresh = hold_weights((*stale[keep:], 1.0))
        recent, last = vectors[keep:], vectors[-1]
        self.held_stale[:] = self._combine(w_stale, vectors, last)
        self.end_stale[:] = self._combine(w_end, vectors, last)
        self.fresh_base[:] = self._combine(w_fresh[:-1], recent, [0] * len(last))
        self.fresh_gain = w_fresh[-1]

    def _combine(self, weights: Sequence[float], vectors: Sequence[Sequence], otherwise: Sequence) -> list:
        """Per connection, the sum of w_j * v_j[k] over the samples (added in their order); for
        a connection that is not numeric, ``otherwise[k]``."""
        numeric = self._numeric_indices
        if numeric is None:  # every connection is numeric: whole vectors
            columns: Sequence[Sequence] = vectors
        else:
            columns = [[v[k] for k in numeric] for v in vectors]
        combined: list = [0] * (len(columns[0]) if columns else 0)
        for w, column in zip(weights, columns, strict=True):
            combined = [c + w * x for c, x in zip(combined, column, strict=False)]
        if numeric is None:
            return combined
        result = list(otherwise)
        for k, value in zip(numeric, combined, strict=True):
            result[k] = value
        return result
