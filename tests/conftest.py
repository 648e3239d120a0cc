"""Shared fixtures: the built FMUs and SSPs in dist/, rebuilt when their sources have changed."""

from __future__ import annotations

import fcntl
import os
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import pytest
from hypothesis import settings

from fmus.build_stamp import stamp_is_current

REPO = Path(__file__).resolve().parent.parent
DIST = REPO / "dist"
_built = {"checked": False}

# No per-example deadline: the machine is shared, and a slow example is not a wrong one.
settings.register_profile("nibble", deadline=None, print_blob=True)
settings.load_profile("nibble")


def ensure_built() -> Path:
    """``dist/`` as ``nibble build`` makes it from the sources as they are now.

    The build's stamp (fmus.build_stamp) names the sources dist/ was built from; when they have
    changed since, ``nibble build`` runs again in a child process (pythonfmu's builder cannot
    build in a process where a pythonfmu FMU has run) under a lock the xdist workers share. A
    build that fails fails the test with "run nibble build"."""
    if _built["checked"]:
        return DIST
    DIST.mkdir(exist_ok=True)
    with (DIST / ".build.lock").open("w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if not stamp_is_current(REPO, DIST):
            env = dict(
                os.environ,
                PYTHONPATH=os.pathsep.join(filter(None, [str(REPO), os.environ.get("PYTHONPATH")])),
            )
            done = subprocess.run(
                [sys.executable, "-m", "nibble.cli", "build"],
                cwd=REPO,
                env=env,
                capture_output=True,
                text=True,
            )
            if done.returncode != 0 or not stamp_is_current(REPO, DIST):
                pytest.fail(
                    "dist/ is stale (built from other sources than fmus/ and ssp/ hold now) and "
                    f"rebuilding it failed: run nibble build\n{done.stdout[-2000:]}{done.stderr[-4000:]}"
                )
    _built["checked"] = True
    return DIST


def built_fmu(model_name: str) -> Path:
    """``dist/<Model>.fmu``, built from the current sources."""
    return ensure_built() / f"{model_name}.fmu"


@pytest.fixture(scope="session")
def built_dist() -> Path:
    """``dist/`` built from the current sources (see ensure_built)."""
    return ensure_built()


@pytest.fixture(scope="session")
def fmu_path() -> Callable[[str], Path]:
    """``fmu_path("Steering")`` -> path of the built FMU."""
    return built_fmu


@pytest.fixture(scope="session")
def front_corner_archive() -> Path:
    """``dist/FrontCorner.ssp`` as ``nibble build`` packs it from the current sources."""
    from nibble.system import SYSTEM_NAME

    return ensure_built() / f"{SYSTEM_NAME}.ssp"


#: Fixtures whose tests get a marker: the nibble command in a child process
#: (tests/reliability/conftest.py) and a Dask cluster (tests/studies/test_sweep_cluster.py).
MARKER_OF_FIXTURE = {"cli": "subprocess", "start": "subprocess", "cluster": "cluster"}


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    for item in items:
        for fixture in getattr(item, "fixturenames", ()):
            if fixture in MARKER_OF_FIXTURE:
                item.add_marker(MARKER_OF_FIXTURE[fixture])


_exit_status = {"code": 0}


def pytest_sessionfinish(session: pytest.Session, exitstatus: int) -> None:
    _exit_status["code"] = int(exitstatus)


@pytest.hookimpl(trylast=True)
def pytest_unconfigure(config: pytest.Config) -> None:
    """Leave without the interpreter teardown that pythonfmu 0.7.0 corrupts (see exit_process);
    not under mutmut, which runs pytest in its own process and ends that itself."""
    from nibble.fmu_run import exit_process, pythonfmu_loaded

    if pythonfmu_loaded() and "mutmut" not in sys.modules:
        exit_process(_exit_status["code"])
