"""Atomic writes for results: a reader never sees a half-written file, a crash keeps the old one.

Everything the project writes (results, generated code, FMUs, SSP files) goes through
:func:`master.atomic.atomic_path`.
"""

from __future__ import annotations

import csv
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from master.atomic import atomic_path

__all__ = [
    "atomic_path",
    "save_figure_atomic",
    "write_bytes_atomic",
    "write_columns_csv",
    "write_text_atomic",
]


def write_text_atomic(path: Path, text: str) -> None:
    with atomic_path(path) as tmp:
        tmp.write_text(text)


def write_bytes_atomic(path: Path, data: bytes) -> None:
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)


def write_columns_csv(
    path: Path, columns: Mapping[str, Sequence[float] | np.ndarray], header: str = ""
) -> None:
    """Write equal-length columns as CSV (optional ``# ...`` comment lines first), atomically."""
    names = list(columns)
    data = np.column_stack([np.asarray(columns[n], dtype=float) for n in names])
    with atomic_path(path) as tmp, tmp.open("w", newline="") as f:
        for line in header.splitlines():
            f.write(f"# {line}\n")
        writer = csv.writer(f)
        writer.writerow(names)
        writer.writerows(data.tolist())


def save_figure_atomic(fig: object, path: Path, dpi: int = 120) -> None:
    """Save a matplotlib figure (format from the suffix of ``path``) atomically."""
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=dpi, bbox_inches="tight", format=path.suffix.lstrip("."))
