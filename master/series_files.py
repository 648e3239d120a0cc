"""The files a run's time series goes to, a chunk of rows at a time, and their readers.

Columns are ``time`` plus ``component.variable`` (component names from the SSD). Two formats,
chosen by the file's suffix:

* CSV (any suffix but ``.npy``)::

      # status: complete
      time,tire.Fx_hub,...
      0.0,...

  The first line is the run's status: ``running`` while the run is under way, then
  ``complete``, or ``inaccurate``, ``diverged``, ``failed``, ``interrupted`` followed by ``:``
  and the reason. The line has a fixed width so that it is rewritten in place when the run ends
  (which needs no free space: a run that fills the disk still ends marked ``failed``); a file
  whose first line still says ``running`` belongs to a run that was killed. Values are the
  shortest text that reads back to the same double (as Python's ``repr``), formatted a chunk at
  a time by orjson (its Ryu formatter, ~10x faster than ``repr`` per value).
* NPY (``.npy``): numpy's own format, one structured record per row with a float64 field per
  column (``np.load(path, mmap_mode="r")["steering.sw_acc"]``). Rows are appended as raw bytes
  and the header's row count is rewritten in place after every chunk, so the file is readable
  while the run is under way and after it was killed, like the CSV; the status is in the
  sidecar only.

Beside either file, ``<name>.json`` holds the status as JSON (``status``, ``reason``, ``rows``,
``last_time``, ``columns`` and what the run adds, e.g. the coupling error), written atomically
when the run ends and removed when a new run starts at that path.
"""

from __future__ import annotations

import csv
import io
import json
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .atomic import atomic_path

#: Bytes reserved for the CSV's status line (with its newline): rewritten in place at the end.
STATUS_LINE_BYTES = 512
STATUSES = ("complete", "inaccurate", "diverged", "failed", "interrupted")
#: Rows encoded at a time: the CSV text of 1024 rows of 40 columns is ~0.8 MB (and its copies).
ENCODE_ROWS = 1024


def status_path(path: Path) -> Path:
    return Path(path).with_name(Path(path).name + ".json")


def status_text(status: str, reason: str | None) -> str:
    """The status as the CSV's first line says it (without ``# status: ``), on one line."""
    return status if status == "complete" or not reason else f"{status}: {' '.join(reason.split())}"


class SeriesFile:
    """One file of a run's time series: every ``every``-th row (and the last) of the columns
    named in ``columns`` (default: all recorded). `start` removes what an earlier run left at
    the path (``companions`` too) and opens the file; a failed write leaves whole rows, marks
    the file broken (later rows are dropped) and raises OSError naming the path."""

    def __init__(
        self,
        path: Path | str,
        every: int = 1,
        columns: Sequence[str] | None = None,
        companions: Sequence[Path] = (),
    ) -> None:
        if every < 1:
            raise ValueError(f"the output interval must be a whole number >= 1, got {every}")
        self.path = Path(path)
        self.every = int(every)
        self.wanted = None if columns is None else list(columns)
        self.companions = tuple(Path(p) for p in companions)
        self.columns: list[str] = []
        self.rows = 0
        self.last_time: float | None = None
        self.broken: OSError | None = None
        self._index: list[int] | None = None
        self._fd: int | None = None
        self._size = 0  # bytes written
        self._pending_last: tuple[int, np.ndarray] | None = None  # a last row the interval skipped

    def start(self, recorded: Sequence[str]) -> None:
        recorded = list(recorded)
        if self.wanted is not None:
            missing = [c for c in self.wanted if c not in recorded]
            if missing:
                raise ValueError(f"{self.path}: columns {', '.join(missing)} are not recorded")
            self._index = [recorded.index(c) for c in self.wanted]
        self.columns = list(self.wanted if self.wanted is not None else recorded)
        for old in (status_path(self.path), *self.companions):  # no earlier run's file survives
            old.unlink(missing_ok=True)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._fd = os.open(self.path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o666)
        self._append(self._prologue())

    def write(self, first: int, time: np.ndarray, rows: np.ndarray) -> None:
        """Rows ``first``, ``first + 1``, ... of the run (0: the start row)."""
        if self.broken is not None or not len(time):
            return
        offset = (-first) % self.every
        table = np.column_stack([time, rows if self._index is None else rows[:, self._index]])
        last = first + len(time) - 1
        self._pending_last = None if (last % self.every == 0) else (last, table[-1:].copy())
        if offset < len(table):
            self._append_rows(table[offset :: self.every])

    def finish(self, status: str, reason: str | None = None, extra: Mapping[str, Any] | None = None) -> None:
        """Write the last row (when the interval skipped it), the final status and the sidecar.
        A file that could not take every row ends ``failed``, whatever the run's status."""
        if self._fd is None:
            return
        try:
            if self._pending_last is not None and self.broken is None:
                self._append_rows(self._pending_last[1])
        except OSError:
            pass  # the file keeps its whole rows; its status says why it ends early
        if self.broken is not None:
            status, reason = "failed", f"{self.broken.strerror} writing {self.path}"
        try:
            self._conclude(status, reason)
        finally:
            os.close(self._fd)
            self._fd = None
        sidecar = {
            "status": status,
            "reason": None if status == "complete" else (" ".join(reason.split()) if reason else None),
            "rows": self.rows,
            "last_time": self.last_time,
            "columns": ["time", *self.columns],
            **dict(extra or {}),
        }
        try:
            with atomic_path(status_path(self.path)) as tmp:
                tmp.write_text(json.dumps(sidecar, indent=2) + "\n")
        except OSError:
            if self.broken is None:
                raise  # else the disk is full: the file's own status says what happened

    def _append_rows(self, table: np.ndarray) -> None:
        for start in range(0, len(table), ENCODE_ROWS):  # a bounded text at a time
            part = table[start : start + ENCODE_ROWS]
            self._append(self._encode(part))
            self.rows += len(part)
            self.last_time = float(part[-1, 0])
        self._rows_written()

    def _append(self, data: bytes | memoryview) -> None:
        view = memoryview(data).cast("B")
        done = 0
        try:
            while done < len(view):
                done += os.write(self._fd, view[done:])  # type: ignore[arg-type]
        except OSError as error:
            os.ftruncate(self._fd, self._size)  # type: ignore[arg-type]  # whole rows only
            self.broken = OSError(error.errno, error.strerror, str(self.path))
            raise self.broken from None
        self._size += done

    # --- the format ------------------------------------------------------------------------------
    def _prologue(self) -> bytes:
        raise NotImplementedError

    def _encode(self, table: np.ndarray) -> bytes | memoryview:
        raise NotImplementedError

    def _rows_written(self) -> None:
        """After rows were appended (the NPY header's count)."""

    def _conclude(self, status: str, reason: str | None) -> None:
        raise NotImplementedError


class CsvFile(SeriesFile):
    """The CSV format of the module docstring."""

    def _prologue(self) -> bytes:
        header = io.StringIO()  # csv quotes a name with a comma (FMI's structured a[1,2])
        csv.writer(header, lineterminator="\n").writerow(["time", *self.columns])
        return (self._status_line("running") + header.getvalue()).encode()

    @staticmethod
    def _status_line(text: str) -> str:
        line = f"# status: {text}".encode("ascii", "replace").decode()
        if len(line) > STATUS_LINE_BYTES - 1:
            line = line[: STATUS_LINE_BYTES - 4] + "..."
        return line.ljust(STATUS_LINE_BYTES - 1) + "\n"

    def _encode(self, table: np.ndarray) -> bytes:
        return format_rows(table)

    def _conclude(self, status: str, reason: str | None) -> None:
        os.pwrite(self._fd, self._status_line(status_text(status, reason)).encode(), 0)  # type: ignore[arg-type]


def format_rows(table: np.ndarray) -> bytes:
    """CSV lines of a 2-D float array, each value the shortest text that reads back to it."""
    if not table.size:
        return b""
    if np.isfinite(table).all():
        import orjson  # Ryu: the shortest round-trip digits, as repr, without a Python call per value

        text = orjson.dumps(np.ascontiguousarray(table, dtype=np.float64), option=orjson.OPT_SERIALIZE_NUMPY)
        return (
            b"\n".join(text[2:-2].split(b"],[")) + b"\n"
        )  # [[a,b],[c,d]] -> a,b\nc,d\n (faster than replace)
    # orjson writes NaN and inf as null; repr keeps them
    return ("\n".join(",".join(map(repr, row)) for row in table.tolist()) + "\n").encode()


class NpyFile(SeriesFile):
    """The NPY format of the module docstring: a header of fixed length, then raw records."""

    def _prologue(self) -> bytes:
        self._dtype = np.dtype([(name, "<f8") for name in ["time", *self.columns]])
        longest = self._header_text(10**18)
        version = 1 if len(longest) + 10 < 65536 else 2
        self._prefix = 10 if version == 1 else 12
        self._header_bytes = -(-(self._prefix + len(longest) + 1) // 64) * 64 - self._prefix
        return self._header(0)

    def _header_text(self, rows: int) -> str:
        return f"{{'descr': {self._dtype.descr!r}, 'fortran_order': False, 'shape': ({rows},), }}"

    def _header(self, rows: int) -> bytes:
        text = self._header_text(rows).ljust(self._header_bytes - 1) + "\n"
        size = self._header_bytes.to_bytes(2 if self._prefix == 10 else 4, "little")
        version = b"\x01\x00" if self._prefix == 10 else b"\x02\x00"
        return b"\x93NUMPY" + version + size + text.encode("latin1")

    def _encode(self, table: np.ndarray) -> memoryview:
        return memoryview(np.ascontiguousarray(table, dtype="<f8")).cast("B")

    def _rows_written(self) -> None:
        os.pwrite(self._fd, self._header(self.rows), 0)  # type: ignore[arg-type]

    def _conclude(self, status: str, reason: str | None) -> None:
        os.pwrite(self._fd, self._header(self.rows), 0)  # type: ignore[arg-type]


def series_file(
    path: Path | str, every: int = 1, columns: Sequence[str] | None = None, companions: Sequence[Path] = ()
) -> SeriesFile:
    """The file for ``path``: NPY for a ``.npy`` suffix, else CSV."""
    kind = NpyFile if Path(path).suffix.lower() == ".npy" else CsvFile
    return kind(path, every, columns, companions)


def mark_abandoned(path: Path, reason: str) -> None:
    """The file of a run whose process died without ending it: ``failed`` with ``reason`` (in
    a CSV's status line when it still says ``running``, and in the sidecar)."""
    path = Path(path)
    if path.suffix.lower() != ".npy" and read_status(path)[0] == "running":
        with open(path, "r+b") as f:
            f.write(CsvFile._status_line(status_text("failed", reason)).encode())
    sidecar = {"status": "failed", "reason": " ".join(reason.split()), "rows": None, "last_time": None}
    with atomic_path(status_path(path)) as tmp:
        tmp.write_text(json.dumps(sidecar, indent=2) + "\n")


def write_csv(
    path: Path,
    time: np.ndarray,
    columns: Mapping[str, np.ndarray],
    status: str = "complete",
    reason: str | None = None,
) -> Path:
    """Write whole arrays in the CSV format above (e.g. a monolithic reference)."""
    names = list(columns)
    out = CsvFile(path)
    out.start(names)
    table = np.column_stack([np.asarray(columns[n], dtype=float) for n in names]) if names else None
    out.write(0, np.asarray(time, dtype=float), table if table is not None else np.empty((len(time), 0)))
    out.finish(status, reason)
    return Path(path)


@dataclass
class CsvContent:
    status: str  # a status of STATUSES, "running" or "unknown"
    reason: str | None
    time: np.ndarray
    columns: dict[str, np.ndarray]


def read_status(path: Path) -> tuple[str, str | None]:
    """The status line of a CSV written here: ``(status, reason)`` (``unknown`` without one)."""
    with open(path, newline="") as f:
        first = f.readline().strip()
    if not first.startswith("#"):
        return "unknown", None
    text = first[1:].strip()
    if not text.startswith("status:"):
        return "unknown", None
    status, _, reason = text[len("status:") :].strip().partition(":")
    return status.strip(), reason.strip() or None


def read_csv(path: Path) -> CsvContent:
    """Read a CSV written by `CsvFile` (or any CSV with a time column), skipping '#' lines."""
    status, reason = read_status(path)
    rows: list[list[str]] = []
    header: list[str] | None = None
    with open(path, newline="") as f:
        for line in f:
            if line.startswith("#") or not line.strip():
                continue
            fields = next(csv.reader([line]))
            if header is None:
                header = fields
            else:
                rows.append(fields)
    if header is None:
        raise ValueError(f"{path}: no header line")
    data = np.array(rows, dtype=float).reshape(len(rows), len(header))
    columns = {name: data[:, i] for i, name in enumerate(header)}
    time = columns.pop("time") if "time" in columns else np.arange(len(rows), dtype=float)
    return CsvContent(status=status, reason=reason, time=time, columns=columns)
