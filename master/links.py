"""The connections of a running system and what guards them: `Link` (one SSD connection),
`DivergenceGuard` and the range check protocol. See master.algorithms for the conventions,
master.coupling for the exchange."""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Protocol

from .errors import DivergenceError
from .variables import Variable

if TYPE_CHECKING:
    from .execution import Instance


class RangeCheck(Protocol):
    """Sees every exchanged value as it is read (``master.monitor.RangeMonitor``)."""

    def check(self, key: str, value: float, time: float) -> None: ...

    def bounds(self, key: str) -> tuple[float, float] | None:
        """The interval within which ``check`` does nothing (None: no range for ``key``)."""
        ...


@dataclass
class Link:
    """One SSD connection; its values live in the `Coupling` at position `index`."""

    label: str  # "source.var -> dest.var"
    source: Instance
    source_variable: Variable
    dest: Instance
    dest_variable: Variable
    index: int = -1

    @property
    def numeric(self) -> bool:
        return self.source_variable.type == "Real"

    @property
    def source_key(self) -> str:
        return f"{self.source.name}.{self.source_variable.name}"


@dataclass
class DivergenceGuard:
    """Stops a run whose exchanged values become non-finite or explode.

    Limit per connection: ``factor * (largest |value| seen up to step `reference_steps`) +
    floor`` (defaults 1e3, 10 steps, 1e6 in the connection's SI unit). The start value (step
    0) only sets the scale; during the first steps a value is checked against the scale of
    the steps before it, so an instability that explodes at once is caught as well. A
    coupling instability grows geometrically, so it crosses the limit within a few steps of
    leaving the physical range, while a physical transient 1000x larger than its start
    values is rare; the floor covers values that start at zero (a displacement from
    equilibrium, a force on a system at rest). Non-finite values always stop the run.
    """

    factor: float = 1e3
    floor: float = 1e6
    reference_steps: int = 10
    step_size: float = 0.0
    advice: str = ""  # what else to try besides a smaller step, e.g. " or the iterative algorithm"
    reference: dict[str, float] = field(default_factory=dict)

    def check(self, link: Link, value: float, step_index: int, time: float) -> None:
        if not link.numeric:
            return
        if not math.isfinite(value):
            self._fail(link, step_index, time, f"the exchanged value is {value}")
        scale = self.reference.get(link.label)
        if scale is not None:
            limit = self.factor * scale + self.floor
            if abs(value) > limit:
                self._fail(
                    link,
                    step_index,
                    time,
                    f"|value| = {abs(value):.3g} exceeds {limit:.3g} ({self.factor:g} x the largest "
                    f"|value| of the first {self.reference_steps} steps + {self.floor:g})",
                )
        if step_index <= self.reference_steps:
            self.reference[link.label] = max(scale or 0.0, abs(value))

    def limit(self, link: Link) -> float:
        """After the reference steps: the largest |value| that `check` lets pass (the largest
        finite float when the connection has no scale, so only non-finite values fail)."""
        scale = self.reference.get(link.label)
        return sys.float_info.max if scale is None else self.factor * scale + self.floor

    def _fail(self, link: Link, step_index: int, time: float, what: str) -> None:
        raise DivergenceError(
            f"co-simulation diverged on connection {link.label} at step {step_index} (t = {time:.9g} s): "
            f"{what}. The communication step {self.step_size:g} s is probably too large for this "
            f"coupling: try a smaller step (e.g. {self.step_size / 4:g} s){self.advice}."
        )
