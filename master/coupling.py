"""Connections of a running system: the latest value of each, the committed samples, the plans
of the instances (master.plan) and the checks of every exchanged value. See master.algorithms
for the conventions.

Everything per step is prepared once per run: the links are numbered so that each instance's
linked outputs are one contiguous block of the value vectors; each instance has a `Plan` with a
`master.ports.Port` for its inputs and one for its linked outputs plus recorded variables (one
getReal per instance and exchange); the committed samples are whole vectors (`History`). The
divergence guard's limits and the physical ranges are folded into one interval per linked
output once the guard's reference steps are over, so a value inside it costs two comparisons; a
value outside goes through the guard and the range check.

A run drives it as ``begin_step(n, t, h)``, the algorithm's step, ``commit()``.
"""

from __future__ import annotations

from collections.abc import Sequence
from ctypes import c_double

from .execution import Execution, Variable
from .extrapolation import Extrapolation, History
from .links import DivergenceGuard, Link, RangeCheck
from .plan import Clock, Plan

__all__ = ["Coupling", "DivergenceGuard", "Link", "Plan", "RangeCheck"]


class Coupling:
    """The links of a system grouped per instance (`plans`), with their values and samples."""

    def __init__(
        self,
        execution: Execution,
        extrapolation: Extrapolation,
        guard: DivergenceGuard,
        refresh: bool = True,
        ranges: RangeCheck | None = None,
        recorded: dict[str, list[Variable]] | None = None,
    ) -> None:
        self.execution = execution
        self.guard = guard
        self.refresh_outputs = refresh
        self.ranges = ranges
        position = {instance.name: p for p, instance in enumerate(execution.instances)}
        links = []
        for connection in execution.system.connections:
            source, source_variable = execution.resolve(
                f"{connection.start_element}.{connection.start_connector}"
            )
            dest, dest_variable = execution.resolve(f"{connection.end_element}.{connection.end_connector}")
            links.append(Link(connection.label, source, source_variable, dest, dest_variable))
        # numbered by source instance (SSD order within), so each instance's outputs are a block
        links.sort(key=lambda k: position[k.source.name])
        for index, link in enumerate(links):
            link.index = index
        self.links: list[Link] = links
        self.numeric = [k.index for k in links if k.numeric]
        recorded = recorded or {}
        self.plans: list[Plan] = [
            Plan(
                instance,
                [k for k in links if k.dest is instance],
                [k for k in links if k.source is instance],
                recorded.get(instance.name, []),
            )
            for instance in execution.instances
        ]
        self.plan_of = {plan.name: plan for plan in self.plans}
        # latest value of each link (the iterate at t_{n+1}); changed in place, never rebound
        self.latest: list = [None] * len(links)
        self.history = History(extrapolation, [k.numeric for k in links])
        self.samples = self.history.samples  # (step index, values) of the last three steps
        self.clock = Clock()
        self._extrapolates = not extrapolation.holds_latest
        for plan in self.plans:
            plan.bind(self)

    def source_plan(self, link: Link) -> Plan:
        return self.plan_of[link.source.name]

    # --- a step -------------------------------------------------------------------------------

    def begin_step(self, n: int, t: float, h: float) -> None:
        """Macro step `n` from `t` over `h` begins (the samples up to t_n are committed)."""
        clock = self.clock
        clock.index, clock.end, clock.t, clock.h = n + 1, t + h, t, h
        clock.c_t, clock.c_h = c_double(t), c_double(h)
        if self._extrapolates:
            self.history.begin(n)

    def commit(self) -> None:
        """The latest values become the samples at the end of the step under way."""
        self.history.samples.append((self.clock.index, self.latest[:]))

    def predict(self) -> None:
        """Latest values := their extrapolation to t_{n+1} from the samples up to t_n, fresh for
        every input (the first iterate of an iterating scheme)."""
        history = self.history
        if not self._extrapolates:  # the latest samples, fresh or not
            self.latest[:] = history.samples[-1][1]
            return
        self.latest[:] = history.end_stale
        for plan in self.plans:
            plan.read_index = self.clock.index

    def exchanged(self) -> list[float]:
        """The latest values of the numeric connections (in the order of `numeric`)."""
        latest = self.latest
        return [latest[k] for k in self.numeric]

    def change(self, previous: Sequence[float], rtol: float, atol: float) -> float:
        """The largest change of the numeric connections' latest values from ``previous`` (an
        earlier `exchanged()`), each over ``atol + rtol * |value|`` (0 without connections)."""
        latest = self.latest
        return max(
            (
                abs(latest[k] - p) / (atol + rtol * abs(latest[k]))
                for k, p in zip(self.numeric, previous, strict=True)
            ),
            default=0.0,
        )

    # --- checks of the exchanged values -------------------------------------------------------

    def check(self, plan: Plan, outputs: Sequence) -> None:
        """Every linked output of ``plan`` just read through the guard and the range check."""
        guard, ranges, step_index, time = self.guard, self.ranges, self.clock.index, self.clock.end
        for link, value in zip(plan.outputs, outputs, strict=True):
            guard.check(link, value, step_index, time)
            if ranges is not None:
                ranges.check(link.source_key, value, time)

    def bounds(self, plan: Plan) -> tuple[list[float], list[float]] | None:
        """Per linked output, the interval in which neither the guard nor the range check does
        anything (fixed once the guard's reference steps are over); None when the range check
        cannot say."""
        low, high = [], []
        for link in plan.outputs:
            limit = self.guard.limit(link) if link.numeric else float("inf")
            interval = (-limit, limit)
            if self.ranges is not None:
                bounds = getattr(self.ranges, "bounds", None)
                if bounds is None:
                    return None
                r = bounds(link.source_key)
                if r is not None:
                    interval = (max(interval[0], r[0]), min(interval[1], r[1]))
            low.append(interval[0])
            high.append(interval[1])
        return low, high

    # --- recording and start --------------------------------------------------------------------

    def raw_layout(self) -> list[tuple[memoryview, int, int]] | None:
        """Per plan (SSD order) its read buffer's bytes, linked outputs and size, when every
        plan reads Reals only (a recorder then copies the bytes); else None."""
        layout = [plan.raw for plan in self.plans if plan.read_port.size]
        return None if any(entry is None for entry in layout) else layout  # type: ignore[return-value]

    def row(self) -> list:
        """The recorded variables of every instance (SSD order), as last read."""
        row: list = []
        for plan in self.plans:
            row += plan.recorded()
        return row

    def initial_exchange(self, time: float, max_sweeps: int = 10) -> None:
        """After initialisation: read all outputs and set all inputs until the exchanged values
        stop changing (one sweep without output refresh); they become the samples at step 0."""
        self.clock.at(0, time)
        previous = None
        for _ in range(max_sweeps if self.refresh_outputs else 1):
            for plan in self.plans:
                plan.read()
            current = list(self.latest)
            for plan in self.plans:
                if plan.inputs:
                    plan.input_port.set(plan.gather(self.latest))
            if current == previous:
                break
            previous = current
        for plan in self.plans:
            plan.read_index = 0
        self.history.samples.clear()
        self.history.commit(0, self.latest)
