"""Shared fixtures: the built FMUs and SSPs in dist/, rebuilt when their sources have changed."""

from __future__ import annotations

import fcntl
import os
import subprocess
import sys
import tempfile
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest
from cli_support import Completed
from hypothesis import settings
from worker_groups import module_fixtures_of_its_own

from fmus.build_stamp import stamp_is_current

REPO = Path(__file__).resolve().parent.parent
DIST = REPO / "dist"
_built = {"checked": False, "building": False}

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
            _built["building"] = True  # the build's child is not the test's (see pytest_runtest_call)
            try:
                done = subprocess.run(
                    [sys.executable, "-m", "nibble.cli", "build"],
                    cwd=REPO,
                    env=env,
                    capture_output=True,
                    text=True,
                )
            finally:
                _built["building"] = False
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


@pytest.fixture(scope="session")
def native_archive(front_corner_archive: Path) -> Path:
    """``dist/FrontCorner-native.ssp`` as ``nibble build`` packs it from the current sources (the
    build of ``front_corner_archive`` makes it when there is a C compiler): the same system and
    sets as the pythonfmu archive, units equal to its to 1e-9 (tests/native), steps 100x cheaper;
    the checks of a tool's reading of the SSD and its sets run on it."""
    from fmus.packaging import native_fmu
    from nibble.defaults import NATIVE_SYSTEM

    if native_fmu.compiler() is None:
        pytest.skip("no C compiler: no native FMUs")
    if not NATIVE_SYSTEM.exists():
        pytest.fail(f"{NATIVE_SYSTEM} is missing: run nibble build (with a C compiler)")
    return NATIVE_SYSTEM


@pytest.fixture
def nibble_main(tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capfd: pytest.CaptureFixture) -> Callable:
    """``nibble_main("run", "--duration", "0.2")``: ``nibble.cli.main`` called in this process,
    from ``tmp_path`` (or ``cwd``), with an empty temporary folder of its own
    (``Completed.tmpdir``: what the command leaves there) and its exit status, standard output and
    error (captured at the file descriptors: an FMU's own writes included). A refusal of the
    option parser (SystemExit) is its exit status, as for the command."""
    from nibble.cli import main

    tmpdir = tmp_path / "tmpdir"
    tmpdir.mkdir()
    monkeypatch.setenv("TMPDIR", str(tmpdir))
    monkeypatch.setattr(tempfile, "tempdir", str(tmpdir))  # gettempdir() caches it at first use
    monkeypatch.setenv("MPLBACKEND", "Agg")

    def run(*args: object, cwd: Path | None = None) -> Completed:
        monkeypatch.chdir(cwd or tmp_path)
        capfd.readouterr()  # what came before is not this command's
        try:
            code = main([str(arg) for arg in args])
        except SystemExit as exit:
            code = exit.code if isinstance(exit.code, int) else 1
        stdout, stderr = capfd.readouterr()
        return Completed(code, stdout, stderr, tmpdir)

    return run


#: Fixtures whose tests get a marker: the nibble command in a child process
#: (tests/reliability/conftest.py) and a Dask cluster (tests/studies/test_sweep_cluster.py).
MARKER_OF_FIXTURE = {"cli": "subprocess", "start": "subprocess", "cluster": "cluster"}


@pytest.hookimpl(wrapper=True, tryfirst=True)
def pytest_collection_modifyitems(items: list[pytest.Item]) -> Iterator[None]:
    for item in items:
        for fixture in getattr(item, "fixturenames", ()):
            if fixture in MARKER_OF_FIXTURE:
                item.add_marker(MARKER_OF_FIXTURE[fixture])
        # A module fixture (a derivation, a set of reference runs) is made once per worker that
        # runs one of its tests: the module's tests that use one share a worker (--dist loadgroup).
        if item.get_closest_marker("xdist_group") is None and module_fixtures_of_its_own(item):
            item.add_marker(pytest.mark.xdist_group(item.nodeid.split("::")[0]))
    yield  # -m deselects, pytest-randomly shuffles
    # The tests of 5 s or more first, each tier in its random order: the two workers then end
    # together, not on a long test drawn last.
    items.sort(key=lambda item: item.get_closest_marker("slow") is None)


def _starts_python(args: object) -> bool:
    argv = [args] if isinstance(args, (str, bytes, os.PathLike)) else list(args)  # type: ignore[call-overload]
    return sys.executable in map(os.fsdecode, argv)


@pytest.hookimpl(wrapper=True)
def pytest_runtest_call(item: pytest.Item):
    """A test without the ``subprocess`` marker that starts a Python child (the nibble command, a
    script, under valgrind or unshare) fails, naming the marker: the tier without it (make
    test-fast) is then sure to start none. Fixtures (the build, the toy FMUs) may."""
    if item.get_closest_marker("subprocess") is not None:
        return (yield)
    popen_init = subprocess.Popen.__init__

    def guarded(self: subprocess.Popen, args: object, *rest: object, **options: object) -> None:
        if _starts_python(args) and not _built["building"]:
            pytest.fail(f"{item.nodeid} starts a Python child process: mark it @pytest.mark.subprocess")
        popen_init(self, args, *rest, **options)

    subprocess.Popen.__init__ = guarded  # type: ignore[method-assign]
    try:
        return (yield)
    finally:
        subprocess.Popen.__init__ = popen_init  # type: ignore[method-assign]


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
