"""Observers: the rows of a run, gathered a chunk at a time and handed to sinks (memory, a file).

One row per step: the time and every recorded variable. `Recorder` copies the bytes of the
FMUs' read buffers into a chunk (``master.coupling.Coupling.raw_layout``: a copy per instance
and step, no float made in Python) and hands each full chunk of `CHUNK_ROWS` rows, as one 2-D
array, to its sinks: `MemorySink` (the arrays of `master.simulation.Result`), a file of
`master.series_files` (CSV or NPY, streamed: memory does not grow with the simulated duration),
and whatever else the caller adds (anything with the `Sink` methods, e.g. a summary computed as
the run goes). Nothing is opened before the run starts stepping: a run refused before leaves
every file as it was.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from .series_files import (
    STATUS_LINE_BYTES,
    STATUSES,
    CsvContent,
    SeriesFile,
    read_csv,
    read_status,
    series_file,
    status_path,
    status_text,
    write_csv,
)

__all__ = [
    "CHUNK_ROWS",
    "STATUSES",
    "STATUS_LINE_BYTES",
    "CsvContent",
    "MemorySink",
    "Output",
    "ProgressThrottle",
    "Recorder",
    "Sink",
    "read_csv",
    "read_status",
    "status_path",
    "status_text",
    "write_csv",
]

ProgressCallback = Callable[[int, int, float], None]  # (steps done, steps total, time)

#: Rows gathered before they are handed to the sinks (~1.3 MB for 40 columns).
CHUNK_ROWS = 4096


class Sink(Protocol):
    """Receives a run's rows: `start` when it starts stepping, `write` per chunk, `finish` once."""

    def start(self, columns: Sequence[str]) -> None: ...

    def write(self, first: int, time: np.ndarray, rows: np.ndarray) -> None:
        """Rows ``first``, ``first + 1``, ... (0: the start row); ``rows`` is not kept by the caller."""

    def finish(self, status: str, reason: str | None, extra: Mapping[str, Any]) -> None: ...


@dataclass(frozen=True)
class Output:
    """A file for a run's time series: CSV, or NPY for a ``.npy`` suffix (master.series_files);
    every ``every``-th step (the start row and the last always), the recorded ``columns`` to
    keep (None: all), and ``companions``: files of an earlier run at this place (a summary, a
    plot) removed when the run starts stepping, with the file's own status sidecar."""

    path: Path
    every: int = 1
    columns: tuple[str, ...] | None = None
    companions: tuple[Path, ...] = ()

    def sink(self) -> SeriesFile:
        return series_file(self.path, self.every, self.columns, self.companions)


class MemorySink:
    """Keeps every row (the arrays of a run's `Result`)."""

    def __init__(self, columns: Sequence[str] = ()) -> None:
        self.columns = list(columns)
        self._chunks: list[tuple[np.ndarray, np.ndarray]] = []

    def start(self, columns: Sequence[str]) -> None:
        self.columns = list(columns)

    def write(self, first: int, time: np.ndarray, rows: np.ndarray) -> None:
        self._chunks.append((time.copy(), rows.copy()))

    def finish(self, status: str, reason: str | None, extra: Mapping[str, Any]) -> None:
        return None

    def arrays(self) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        if not self._chunks:
            return np.empty(0), {name: np.empty(0) for name in self.columns}
        time = np.concatenate([t for t, _ in self._chunks])
        table = np.concatenate([r for _, r in self._chunks])
        self._chunks = [(time, table)]
        return time.copy(), {name: table[:, i].copy() for i, name in enumerate(self.columns)}


class Recorder:
    """Gathers rows into chunks and hands them to ``sinks`` (see the module docstring)."""

    def __init__(self, columns: Sequence[str], sinks: Sequence[Sink], chunk_rows: int = CHUNK_ROWS) -> None:
        self.columns = list(columns)
        self.sinks = list(sinks)
        self.chunk_rows = chunk_rows
        self.rows = 0  # rows handed to the sinks
        self._times: list[float] = []
        self._data = bytearray()  # the chunk's rows as float64 bytes (buffer layout)
        self._values: list[list[float]] = []  # ... or as lists (no buffer layout)
        self._started = False
        self.failure: OSError | None = None  # the first write a sink refused

    def start(
        self,
        time: float,
        first: Sequence[float],
        layout: Sequence[tuple[memoryview, int, int]] | None,
        row: Callable[[], list],
    ) -> Callable[[float], None]:
        """Start the sinks (files are opened now), take the start row; returns the per-step
        ``record(time)``: it copies the read buffers of ``layout`` (each ``(bytes, linked
        outputs, size)``: the recorded values follow the linked outputs), or calls ``row()``
        when there is no layout (a variable that is not a Real)."""
        for sink in self.sinks:
            sink.start(self.columns)
        self._started = True
        times, chunk_rows, flush = self._times, self.chunk_rows, self.flush
        self._values.append([float(v) for v in first])
        times.append(time)
        if layout is None or sum(size - count for _, count, size in layout) != len(self.columns):
            values = self._values

            def record_values(t: float) -> None:
                values.append(row())
                times.append(t)
                if len(times) >= chunk_rows:
                    flush()

            return record_values
        self._flush_values()
        extend = self._data.extend
        views = [view[8 * count : 8 * size] for view, count, size in layout if size > count]

        def record(t: float) -> None:
            for view in views:
                extend(view)
            times.append(t)
            if len(times) >= chunk_rows:
                flush()

        return record

    def _flush_values(self) -> None:
        """Rows gathered as lists (the start row) go to the sinks on their own."""
        if self._values:
            table = np.array(self._values, dtype=float).reshape(len(self._values), len(self.columns))
            self._hand_on(np.array(self._times[: len(table)]), table)
            del self._times[: len(table)]
            self._values.clear()

    def flush(self) -> None:
        """Hand the rows gathered so far to the sinks."""
        if not self._started:
            return
        if self._values:
            self._flush_values()
            return
        if self._times:
            n = len(self._times)
            table = np.frombuffer(self._data, dtype=np.float64).reshape(n, len(self.columns)).copy()
            del self._data[:]
            time = np.array(self._times)
            self._times.clear()
            self._hand_on(time, table)

    def _hand_on(self, time: np.ndarray, table: np.ndarray) -> None:
        """To every sink, also when one fails (its error is raised after, and again by `finish`)."""
        first, self.rows = self.rows, self.rows + len(time)
        failure = None
        for sink in self.sinks:
            try:
                sink.write(first, time, table)
            except OSError as error:
                failure = failure or error
        if failure is not None:
            self.failure = self.failure or failure
            raise failure

    def finish(self, status: str, reason: str | None = None, extra: Mapping[str, Any] | None = None) -> None:
        """Hand on what is left and finish every sink, also when a sink fails (its error is
        raised after the others finished)."""
        if not self._started:
            return
        with contextlib.suppress(OSError):  # a file that cannot take the rows says so in its status
            self.flush()
        failure = self.failure
        for sink in self.sinks:
            try:
                sink.finish(status, reason, dict(extra or {}))
            except OSError as error:
                failure = failure or error
        self._started = False
        if failure is not None:
            raise failure


class ProgressThrottle:
    """Calls a progress callback at most ~`calls` times per run, and always at the end."""

    def __init__(self, callback: ProgressCallback | None, total: int, calls: int = 1000) -> None:
        self.callback = callback
        self.total = total
        self.every = max(1, total // calls)

    def __call__(self, done: int, time: float) -> None:
        if self.callback is not None and (done % self.every == 0 or done == self.total):
            self.callback(done, self.total, time)


def as_output(out: Path | str | Output) -> Output:
    """``out_csv`` of a run as an `Output` (a path: every step, every recorded column)."""
    return out if isinstance(out, Output) else Output(Path(out))
