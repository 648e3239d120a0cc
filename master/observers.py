"""Observers: record time series of a run and write them.

Columns are ``time`` plus ``component.variable`` (component names from the SSD).

CSV format written by `write_csv` (read back with `read_csv`, which skips ``#`` lines):

    # status: complete
    time,tire.Fx_hub,...
    0.0,...

A run that stopped early writes what it computed, with the first line
``# status: incomplete: <reason>`` (the reason on one line), so a truncated file can never be
mistaken for a finished run. Beside the CSV, ``<name>.csv.json`` holds the same status as
JSON: ``{"status": "complete"|"incomplete", "reason": str|null, "rows": int,
"last_time": float|null, "columns": [...]}``. Both files are written atomically (temporary
file in the same directory, then os.replace).
"""

from __future__ import annotations

import csv
import io
import json
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .atomic import atomic_path

ProgressCallback = Callable[[int, int, float], None]  # (steps done, steps total, time)


class TimeSeriesObserver:
    """Keeps rows of (time, values...) in memory."""

    def __init__(self, columns: list[str]) -> None:
        self.columns = list(columns)
        self._rows: list[list[float]] = []

    def record(self, time: float, values: list[float]) -> None:
        self._rows.append([time, *values])

    def __len__(self) -> int:
        return len(self._rows)

    def arrays(self) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        data = np.array(self._rows, dtype=float).reshape(len(self._rows), len(self.columns) + 1)
        return data[:, 0].copy(), {name: data[:, i + 1].copy() for i, name in enumerate(self.columns)}


def _write_text_atomically(path: Path, text: str) -> None:
    with atomic_path(path) as tmp, tmp.open("w", newline="") as f:
        f.write(text)


def status_path(csv_path: Path) -> Path:
    return Path(csv_path).with_name(Path(csv_path).name + ".json")


def write_csv(
    path: Path, time: np.ndarray, columns: dict[str, np.ndarray], complete: bool, reason: str | None = None
) -> Path:
    """Write the CSV and its JSON status sidecar (see the module docstring)."""
    path = Path(path)
    reason_line = " ".join((reason or "unknown reason").split())
    buffer = io.StringIO()
    buffer.write("# status: complete\n" if complete else f"# status: incomplete: {reason_line}\n")
    writer = csv.writer(buffer, lineterminator="\n")
    names = list(columns)
    writer.writerow(["time", *names])
    for i in range(len(time)):
        writer.writerow([repr(float(time[i]))] + [repr(float(columns[n][i])) for n in names])
    _write_text_atomically(path, buffer.getvalue())
    status = {
        "status": "complete" if complete else "incomplete",
        "reason": None if complete else reason_line,
        "rows": len(time),
        "last_time": float(time[-1]) if len(time) else None,
        "columns": ["time", *names],
    }
    _write_text_atomically(status_path(path), json.dumps(status, indent=2) + "\n")
    return path


@dataclass
class CsvContent:
    status: str  # "complete" | "incomplete" | "unknown"
    reason: str | None
    time: np.ndarray
    columns: dict[str, np.ndarray]


def read_csv(path: Path) -> CsvContent:
    """Read a CSV written by `write_csv` (or any CSV with a time column), skipping '#' lines."""
    status, reason = "unknown", None
    rows: list[list[str]] = []
    header: list[str] | None = None
    with open(path, newline="") as f:
        for line in f:
            if line.startswith("#"):
                text = line[1:].strip()
                if text.startswith("status:"):
                    value = text[len("status:") :].strip()
                    status, _, detail = value.partition(":")
                    status = status.strip()
                    reason = detail.strip() or None
                continue
            if not line.strip():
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


class ProgressThrottle:
    """Calls a progress callback at most ~`calls` times per run, and always at the end."""

    def __init__(self, callback: ProgressCallback | None, total: int, calls: int = 1000) -> None:
        self.callback = callback
        self.total = total
        self.every = max(1, total // calls)

    def __call__(self, done: int, time: float) -> None:
        if self.callback is not None and (done % self.every == 0 or done == self.total):
            self.callback(done, self.total, time)
