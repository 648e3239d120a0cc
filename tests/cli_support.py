"""What a call of the ``nibble`` command gave: its exit status, its output, its TMPDIR."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path


@dataclass
class Completed:
    returncode: int
    stdout: str
    stderr: str
    tmpdir: Path
    max_rss_mb: float = 0.0  # peak resident memory of the command's process (its cli fixture)

    @property
    def output(self) -> str:
        return self.stdout + self.stderr
