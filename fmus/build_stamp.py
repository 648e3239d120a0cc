"""The build stamp: a hash of the sources a build of ``dist/`` was made from, kept beside it.

``nibble build`` writes the stamp when it has built everything; a reader of ``dist/`` (the test
fixtures) compares it with the hash of the sources as they are now, so an edit under ``fmus/`` or
``ssp/`` that has not been built yet is seen instead of silently testing the old FMUs.

Standard library only, so the build code and its readers share it wherever they live.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

#: The stamp's file name inside the built folder.
STAMP_NAME = "BUILD-STAMP"
#: What a build reads, relative to the repository: the units with their build code (fmus/), the
#: system description (ssp/) and what packs dist/ from them (nibble/dist.py, nibble/system.py).
SOURCES = ("fmus", "ssp", "nibble/dist.py", "nibble/system.py")
#: Files that are products of running the sources, not sources.
_SKIPPED_SUFFIXES = {".pyc", ".pyo", ".so", ".o"}


def _source_files(repo: Path) -> list[Path]:
    files: list[Path] = []
    for name in SOURCES:
        path = repo / name
        candidates = [path] if path.is_file() else sorted(path.rglob("*")) if path.is_dir() else []
        for f in candidates:
            if f.is_file() and "__pycache__" not in f.parts and f.suffix not in _SKIPPED_SUFFIXES:
                files.append(f)
    return files


def source_hash(repo: Path) -> str:
    """SHA-256 over the relative path and content of every source file of a build."""
    digest = hashlib.sha256()
    for f in _source_files(repo):
        digest.update(f.relative_to(repo).as_posix().encode() + b"\0" + f.read_bytes() + b"\0")
    return digest.hexdigest()


def write_stamp(repo: Path, dist: Path) -> Path:
    """Record in ``dist`` that it was built from the sources of ``repo`` as they are now."""
    stamp = Path(dist) / STAMP_NAME
    partial = stamp.with_name(f".{STAMP_NAME}.tmp")  # renamed over the stamp: never half written
    partial.write_text(source_hash(Path(repo)) + "\n")
    os.replace(partial, stamp)
    return stamp


def stamp_is_current(repo: Path, dist: Path) -> bool:
    """True when ``dist`` holds a stamp of the sources of ``repo`` as they are now."""
    stamp = Path(dist) / STAMP_NAME
    return stamp.is_file() and stamp.read_text().strip() == source_hash(Path(repo))
