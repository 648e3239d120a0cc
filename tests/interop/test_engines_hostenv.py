"""`nibble.hostenv`: the settings a non-Python host needs point at this Python and its packages."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from nibble.hostenv import describe, host_environment, merged_environment

pytestmark = pytest.mark.interop  # the environment the engines' hosts run in


def test_host_environment_names_this_pythons_shared_library_home_and_packages():
    env = host_environment()
    library = Path(env["LD_PRELOAD"])
    assert library.is_file()
    assert library.name.startswith(f"libpython{sys.version_info.major}.{sys.version_info.minor}")
    assert env["PYTHONHOME"] == sys.base_prefix
    import numpy
    import scipy

    sites = [Path(p) for p in env["PYTHONPATH"].split(":")]
    assert Path(numpy.__file__).resolve().parent.parent in sites
    assert Path(scipy.__file__).resolve().parent.parent in sites


def test_an_interpreter_started_with_the_settings_imports_the_same_numpy(tmp_path):
    # The base interpreter (not this venv) with only PYTHONHOME/PYTHONPATH set sees the venv's
    # numpy and scipy, as the embedded interpreter of a pythonfmu FMU in a C host does.
    env = merged_environment({"PATH": "/usr/bin:/bin"})
    base_python = Path(sys.base_prefix) / "bin" / f"python{sys.version_info.major}.{sys.version_info.minor}"
    import numpy
    import scipy

    done = subprocess.run(
        [str(base_python), "-c", "import numpy, scipy; print(numpy.__file__); print(scipy.__file__)"],
        env={k: v for k, v in env.items() if k != "LD_PRELOAD"},
        capture_output=True,
        text=True,
        cwd=tmp_path,
        timeout=60,
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == [numpy.__file__, scipy.__file__]


def test_merged_environment_keeps_what_was_there_after_the_host_settings():
    env = merged_environment({"LD_PRELOAD": "/x/libfoo.so", "PYTHONPATH": "/x/site"})
    assert env["LD_PRELOAD"] == f"{host_environment()['LD_PRELOAD']} /x/libfoo.so"
    assert env["PYTHONPATH"].endswith(":/x/site")


def test_describe_prints_the_exports():
    text = describe()
    for key, value in host_environment().items():
        assert f"export {key}=" in text and value in text


def test_all_engines_are_available_on_this_machine():
    from nibble.engines import ENGINES, engine_problems

    assert engine_problems() == dict.fromkeys(ENGINES)
