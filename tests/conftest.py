"""Shared fixtures: the built FMUs in dist/ (rebuilt when their sources are newer)."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
DIST = REPO / "dist"


def _newest_source(folder: str) -> float:
    sources = [*(REPO / "fmus" / "common").glob("*.py"), *(REPO / "fmus" / folder).glob("*.py")]
    sources.append(REPO / "fmus" / "packaging" / "pythonfmu_fmu.py")
    return max(p.stat().st_mtime for p in sources)


def built_fmu(model_name: str) -> Path:
    """``dist/<Model>.fmu``, built first if it is missing or older than its sources."""
    from fmus.registry import unit
    from nibble.dist import build_fmu

    entry = unit(model_name)
    path = DIST / f"{model_name}.fmu"
    if not path.exists() or path.stat().st_mtime < _newest_source(entry.folder):
        build_fmu(entry, DIST)
    return path


@pytest.fixture(scope="session")
def fmu_path() -> Callable[[str], Path]:
    """``fmu_path("Steering")`` -> path of the built FMU."""
    return built_fmu


@pytest.fixture(scope="session")
def front_corner_archive() -> Path:
    """``dist/FrontCorner.ssp`` as ``nibble build`` packs it, repacked when an FMU or ssp/ is newer."""
    from nibble.system import SYSTEM_NAME, pack_front_corner

    members = [built_fmu(m) for m in ("Tire", "Suspension", "Steering")]
    members += [p for p in (REPO / "ssp").rglob("*") if p.suffix in (".ssd", ".ssv")]
    archive = DIST / f"{SYSTEM_NAME}.ssp"
    if not archive.exists() or archive.stat().st_mtime < max(p.stat().st_mtime for p in members):
        pack_front_corner(DIST)
    return archive


_exit_status = {"code": 0}


def pytest_sessionfinish(session: pytest.Session, exitstatus: int) -> None:
    _exit_status["code"] = int(exitstatus)


@pytest.hookimpl(trylast=True)
def pytest_unconfigure(config: pytest.Config) -> None:
    """Leave without the interpreter teardown that pythonfmu 0.7.0 corrupts (see exit_process)."""
    from nibble.fmu_run import exit_process, pythonfmu_loaded

    if pythonfmu_loaded():
        exit_process(_exit_status["code"])
