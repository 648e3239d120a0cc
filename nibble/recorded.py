"""The summary variables of a run at every step, kept as the run goes: its summary and its plot
read them, not the output file (which may hold other columns, every n-th step only, as NPY).

`SummaryRows` is a sink of the master's rows (``master.observers.Sink``). It keeps the
variables of ``nibble.nvh.SUMMARY_VARIABLES`` in memory up to `MEMORY_ROWS` rows and the rest
in an unnamed temporary file (the system removes it however the process ends), so memory does
not grow with the simulated duration; the summary and the plot read them back a chunk at a time.
"""

from __future__ import annotations

import tempfile
from collections import deque
from collections.abc import Iterator, Mapping, Sequence
from typing import Any

import numpy as np

from .nvh import SUMMARY_VARIABLES, Chunk, NibbleSummary, summary_from_chunks

#: Rows kept in memory (time and 8 variables: 72 bytes a row, ~1.2 MB: 8 s at the default
#: 0.5 ms step); later rows go to a file.
MEMORY_ROWS = 1 << 14
#: Rows read back at a time.
READ_ROWS = 1 << 12


class SummaryRows:
    """Sink of the summary variables (see the module docstring)."""

    def __init__(self, memory_rows: int = MEMORY_ROWS) -> None:
        self.memory_rows = memory_rows
        self.rows = 0
        self._index: list[int] = []
        self._memory: list[np.ndarray] = []  # rows of (time, variables...)
        self._file: Any = None  # the rows beyond memory_rows, as float64 bytes

    @classmethod
    def of(cls, time: np.ndarray, columns: Mapping[str, np.ndarray]) -> SummaryRows:
        """The summary variables of a run held in memory (the monolithic reference)."""
        rows = cls()
        rows.start(list(columns))
        rows.write(
            0,
            np.asarray(time, dtype=float),
            np.column_stack([np.asarray(v, float) for v in columns.values()]),
        )
        return rows

    def start(self, columns: Sequence[str]) -> None:
        missing = [k for k in SUMMARY_VARIABLES if k not in columns]
        if missing:
            raise ValueError(f"the summary needs {', '.join(missing)} recorded")
        self._index = [list(columns).index(k) for k in SUMMARY_VARIABLES]

    def write(self, first: int, time: np.ndarray, rows: np.ndarray) -> None:
        table = np.column_stack([time, rows[:, self._index]])
        if self.rows + len(table) <= self.memory_rows:
            self._memory.append(table)
        else:
            if self._file is None:
                self._file = tempfile.TemporaryFile(prefix="nibble-summary-")  # noqa: SIM115 - read after the run
            self._file.write(table.tobytes())
        self.rows += len(table)

    def finish(self, status: str, reason: str | None, extra: Mapping[str, Any]) -> None:
        return None

    def chunks(self) -> Iterator[Chunk]:
        """(times, variables) from the first row, a chunk at a time."""
        for table in self._memory:
            yield table[:, 0], table[:, 1:]
        if self._file is None:
            return
        self._file.flush()
        self._file.seek(0)
        width = 8 * (len(SUMMARY_VARIABLES) + 1)
        while data := self._file.read(READ_ROWS * width):
            table = np.frombuffer(data, dtype=np.float64).reshape(-1, len(SUMMARY_VARIABLES) + 1)
            yield table[:, 0], table[:, 1:]

    def summary(self, fraction: float = 0.5) -> NibbleSummary:
        return summary_from_chunks(self.chunks, fraction)

    def plot_data(
        self, points: int, window_start: float, psd_samples: int
    ) -> tuple[np.ndarray, dict[str, np.ndarray], tuple[np.ndarray, np.ndarray]]:
        """Every n-th row (about ``points`` of them) of each variable, and the last
        ``psd_samples`` of the SW acceleration from ``window_start`` on, at every step."""
        every = max(1, self.rows // points)
        acc = SUMMARY_VARIABLES.index("steering.sw_acc")
        kept: list[np.ndarray] = []
        tail: deque[np.ndarray] = deque()
        in_tail, seen = 0, 0
        for t, table in self.chunks():
            offset = (-seen) % every
            kept.append(np.column_stack([t, table])[offset::every])
            seen += len(t)
            late = t >= window_start
            if late.any():
                tail.append(np.column_stack([t[late], table[late, acc]]))
                in_tail += int(late.sum())
                while in_tail - len(tail[0]) >= psd_samples:
                    in_tail -= len(tail.popleft())
        histories = np.concatenate(kept)
        psd = np.concatenate(tail)[-psd_samples:] if tail else np.empty((0, 2))
        columns = {k: histories[:, j + 1] for j, k in enumerate(SUMMARY_VARIABLES)}
        return histories[:, 0], columns, (psd[:, 0], psd[:, 1])
