"""One instance's part of a run's exchange (`Plan`): the calls an algorithm makes, in plain floats.

An algorithm (master.algorithms) steps the system through the plans of its instances:

* ``hold()``: set the instance's inputs to the values they hold over the step. An input whose
  source has been read in this step (``read()``) is *fresh*: it sees the value at t_{n+1}; the
  others extrapolate from the samples up to t_n (master.extrapolation);
* ``do_step(t, h, rollback=False)``: its fmi2DoStep from t over h; ``rollback``: an earlier
  state may still be restored (``save_state``, ``restore_state``, ``free_state``);
* ``refresh()``: set its inputs to their end-of-step values, so that outputs with direct
  feedthrough are consistent at t_{n+1} (nothing to set when inputs hold their latest value,
  or without output refresh);
* ``read()``: read its linked outputs (checked; they become the connections' latest values) and
  its recorded variables, in one call per FMI type;
* ``advance(t, h)``: the four in a row, one Gauss-Seidel stage.

Everything is prepared once per run by `bind`: the ctypes arguments (value arrays, the step's C
doubles from `Clock`) stay in here and in master.ports.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from ctypes import c_double, sizeof
from operator import itemgetter
from struct import Struct
from typing import TYPE_CHECKING, Any, Protocol

from .extrapolation import History
from .links import DivergenceGuard, Link
from .ports import FMI2_FALSE, FMI2_TRUE
from .variables import Variable

if TYPE_CHECKING:
    from .execution import Instance


class Clock:
    """The macro step under way: the index of its end (n + 1) and its end time, the start time
    and the step with their C forms (made once per step by ``Coupling.begin_step``, used by every
    instance's doStep)."""

    __slots__ = ("index", "end", "t", "h", "c_t", "c_h")

    def __init__(self) -> None:
        self.at(0, 0.0)

    def at(self, index: int, time: float) -> None:
        """No step under way: values read now are the samples at ``index``, time ``time``."""
        self.index, self.end, self.t, self.h = index, time, time, 0.0
        self.c_t, self.c_h = c_double(time), c_double(0.0)


class Exchange(Protocol):
    """What a plan shares with the others of its run (``master.coupling.Coupling``)."""

    latest: list
    clock: Clock
    history: History
    guard: DivergenceGuard
    refresh_outputs: bool

    def source_plan(self, link: Link) -> Plan: ...

    def check(self, plan: Plan, outputs: Sequence) -> None: ...

    def bounds(self, plan: Plan) -> tuple[list[float], list[float]] | None: ...


def _gather(indices: list[int]) -> Callable[[Sequence], Sequence]:
    """A function picking the values at `indices` out of a vector, as a sequence."""
    if len(indices) == 1:
        index = indices[0]
        return lambda vector: (vector[index],)
    return itemgetter(*indices) if indices else (lambda _vector: ())


def nothing(*_args: Any) -> None:
    return None


class Plan:
    """One instance's part of the exchange (see the module docstring for its calls): `name` (its
    component), `inputs` and `outputs` (its connections, each a `Link` with its label
    ``"source.variable -> dest.variable"``; `start`:`stop` are its outputs' positions in the
    connections' values).

    `held` is what its inputs held over the last step (the energy monitor reads it); `recorded()`
    gives its recorded variables as last read; `raw` is its read buffer's bytes when they are all
    Reals, from which a recorder copies them without making Python floats."""

    def __init__(
        self, instance: Instance, inputs: list[Link], outputs: list[Link], extra: Sequence[Variable]
    ):
        self.instance = instance
        self.name = instance.name  # its component's
        self.inputs = inputs
        self.gather = _gather([k.index for k in inputs])
        self.input_port = instance.port([k.dest_variable for k in inputs])
        self.outputs = outputs
        self.start = outputs[0].index if outputs else 0
        self.stop = self.start + len(outputs)
        self.read_port = instance.port([k.source_variable for k in outputs] + list(extra))
        self.read_index = -1  # the step whose outputs were read last (fresh for the inputs after it)
        self.held: Sequence = ()
        self.extras: Sequence = ()  # its recorded variables as last read (several FMI types)
        self.recorded: Callable[[], Sequence] = lambda: self.extras
        self.raw: tuple[memoryview, int, int] | None = None  # (buffer bytes, linked outputs, size)
        self.bounds: tuple[list[float], list[float]] | None = None  # see Coupling.bounds
        self.bounds_known = False
        self.hold: Callable[[], None] = nothing
        self.refresh: Callable[[], None] = nothing
        self.read: Callable[[], None] = nothing
        self.do_step: Callable[..., None] = nothing
        self.advance: Callable[[float, float], None] = nothing
        #: fmi2GetFMUstate: the instance's state now, to ``restore_state`` (fmi2SetFMUstate) and
        #: then ``free_state`` (fmi2FreeFMUstate; nothing once the instance has failed) later
        self.save_state: Callable[[], Any] = instance.get_state
        self.restore_state: Callable[[Any], None] = instance.set_state
        self.free_state: Callable[[Any], None] = instance.free_state

    # --- the calls of the stepping loop ----------------------------------------------------

    def bind(self, exchange: Exchange) -> None:
        """Prepare the calls of the stepping loop (see the module docstring)."""
        holds_latest = exchange.history.extrapolation.holds_latest
        self.read = self._reader(exchange, marks=not holds_latest)
        self.do_step = self._stepper(exchange.clock)
        if self.inputs:
            self.hold = self._latest_holder(exchange) if holds_latest else self._holder(exchange)
            if exchange.refresh_outputs and not holds_latest:
                self.refresh = self._refresher(exchange)
        prepared = self.input_port.prepared
        if holds_latest and (prepared is not None or not self.inputs):
            self.advance = self._latest_stage(exchange)
        else:
            hold, do_step, refresh, read = self.hold, self.do_step, self.refresh, self.read

            def advance(t: float, h: float) -> None:
                hold()
                do_step(t, h)
                refresh()
                read()

            self.advance = advance

    def _fresh(self, exchange: Exchange) -> list[tuple[int, Plan, bool]]:
        """Per input: its connection's index, the plan of its source, whether it is numeric."""
        return [(k.index, exchange.source_plan(k), k.numeric) for k in self.inputs]

    def _latest_holder(self, exchange: Exchange) -> Callable[[], None]:
        """``hold()`` when every input holds its connection's latest value."""
        latest, gather, port, plan = exchange.latest, self.gather, self.input_port, self
        one = port.prepared
        if one is None:

            def hold() -> None:
                values = plan.held = gather(latest)
                port.set(values)

            return hold
        put, setter, fail = one.set, one.setter, self.instance.calls.fail
        component, refs, count, buffer = one.component, one.refs, one.count, one.buffer

        def hold_one_type() -> None:  # the port's C call made here: no call in between
            buffer[:] = plan.held = gather(latest)
            status = put(component, refs, count, buffer)
            if status > 1:
                fail(setter, status)

        return hold_one_type

    def _holder(self, exchange: Exchange) -> Callable[[], None]:
        latest, clock, history, port, plan = (
            exchange.latest,
            exchange.clock,
            exchange.history,
            self.input_port,
            self,
        )
        stale, base, inputs = history.held_stale, history.fresh_base, self._fresh(exchange)

        def hold() -> None:
            now, gain = clock.index, history.fresh_gain
            values = [
                (base[k] + gain * latest[k] if numeric else latest[k])
                if source.read_index == now
                else stale[k]
                for k, source, numeric in inputs
            ]
            plan.held = values
            port.set(values)

        return hold

    def _refresher(self, exchange: Exchange) -> Callable[[], None]:
        latest, clock, port = exchange.latest, exchange.clock, self.input_port
        end, inputs = exchange.history.end_stale, self._fresh(exchange)

        def refresh() -> None:
            now = clock.index
            port.set(
                [
                    latest[k] if source.read_index == now or not numeric else end[k]
                    for k, source, numeric in inputs
                ]
            )

        return refresh

    def _stepper(self, clock: Clock) -> Callable[..., None]:
        instance, calls = self.instance, self.instance.calls
        function, component, fail = calls.function("fmi2DoStep"), calls.component, instance.fail

        def do_step(t: float, h: float, rollback: bool = False) -> None:
            if t == clock.t and h == clock.h:  # the step under way: its C arguments are made
                c_t, c_h = clock.c_t, clock.c_h
            else:
                c_t, c_h = c_double(t), c_double(h)
            instance.time = t
            status = function(component, c_t, c_h, FMI2_FALSE if rollback else FMI2_TRUE)
            if status > 1:
                fail("fmi2DoStep", status, h)

        return do_step

    def _latest_stage(self, exchange: Exchange) -> Callable[[float, float], None]:
        """`advance` when inputs hold their latest value and are of one FMI type: hold, doStep
        and read with no call in between (refresh has nothing to set)."""
        instance, latest, gather, read, clock, plan = (
            self.instance, exchange.latest, self.gather, self.read, exchange.clock, self,
        )  # fmt: skip
        calls = instance.calls
        component, fail, do_step = calls.component, calls.fail, calls.function("fmi2DoStep")
        one = self.input_port.prepared
        put, refs, count, buffer, setter = (
            (one.set, one.refs, one.count, one.buffer, one.setter) if one is not None else (None,) * 5
        )
        inputs = bool(self.inputs)

        def advance(t: float, h: float) -> None:
            if inputs:
                buffer[:] = plan.held = gather(latest)
                status = put(component, refs, count, buffer)
                if status > 1:
                    fail(setter, status)
            if t == clock.t and h == clock.h:
                c_t, c_h = clock.c_t, clock.c_h
            else:
                c_t, c_h = c_double(t), c_double(h)
            instance.time = t
            status = do_step(component, c_t, c_h, FMI2_TRUE)
            if status > 1:
                fail("fmi2DoStep", status, h)
            read()

        return advance

    def _reader(self, exchange: Exchange, marks: bool) -> Callable[[], None]:
        """``read()``; ``marks``: it records the step it read (fresh inputs need it)."""
        plan, latest, clock = self, exchange.latest, exchange.clock
        start, stop, count = self.start, self.stop, self.stop - self.start
        reference_steps, check, bounds_of = exchange.guard.reference_steps, exchange.check, exchange.bounds

        def checked(outputs: Sequence) -> None:
            if not plan.bounds_known and clock.index > reference_steps:
                plan.bounds, plan.bounds_known = bounds_of(plan), True
            bounds = plan.bounds
            if bounds is None:
                check(plan, outputs)
                return
            # strict=False: the lists have one length by construction (strict costs here)
            for low, value, high in zip(bounds[0], outputs, bounds[1], strict=False):
                if not low <= value <= high:  # also NaN
                    check(plan, outputs)
                    return

        one = self.read_port.prepared
        if one is None:  # several FMI types: a list in the variables' order
            fetch = self.read_port.get

            def read() -> None:
                values = fetch()
                plan.extras = values[count:]
                if count:
                    outputs = values[:count]
                    checked(outputs)
                    latest[start:stop] = outputs
                if marks:
                    plan.read_index = clock.index

            return read
        get, getter, fail = one.get, one.getter, self.instance.calls.fail
        component, refs, n, buffer = one.component, one.refs, one.count, one.buffer
        unpack_outputs = Struct(f"{count}{one.code}").unpack_from
        unpack_extras = Struct(f"{self.read_port.size - count}{one.code}").unpack_from
        offset = count * sizeof(buffer._type_)
        self.recorded = lambda: unpack_extras(buffer, offset)  # the buffer holds the last read
        if one.code == "d":
            self.raw = (memoryview(buffer).cast("B"), count, self.read_port.size)

        def read() -> None:
            status = get(component, refs, n, buffer)
            if status > 1:
                fail(getter, status)
            if count:
                outputs = unpack_outputs(buffer)
                if plan.bounds_known and plan.bounds is not None:  # the usual case, inline
                    bounds = plan.bounds
                    for low, value, high in zip(bounds[0], outputs, bounds[1], strict=False):
                        if not low <= value <= high:  # also NaN
                            check(plan, outputs)
                            break
                else:
                    checked(outputs)
                latest[start:stop] = outputs
            if marks:
                plan.read_index = clock.index

        return read
