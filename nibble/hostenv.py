"""The environment a non-Python FMI host needs to run this project's pythonfmu FMUs.

A pythonfmu FMU's ``binaries/linux64/<Model>.so`` calls the Python C API but is not linked
against libpython: inside a Python process it uses the interpreter already loaded, while a C
or C++ host (the ``ecos`` CLI, a program on libcosim's C API, ...) crashes with a segmentation
fault when the FMU is instantiated unless libpython is loaded first. The embedded interpreter
then has to import numpy and scipy (the units' only run-time dependencies) and the FMU's own
``resources/`` packages; pythonfmu adds ``resources/`` itself.

So a non-Python host needs, for the Python that built the FMUs (the one running this module):

* ``LD_PRELOAD`` = that Python's shared library (``libpython3.X.so.1.0``), which must be a
  ``--enable-shared`` build: a static interpreter cannot be preloaded, and another build of the
  same version (Debian's ``libpython3.11`` beside a pyenv 3.11) would load a different
  standard library than the one numpy was installed for;
* ``PYTHONHOME`` = that Python's base prefix, so the embedded interpreter finds its standard
  library wherever the host binary lives;
* ``PYTHONPATH`` = the site-packages that hold numpy and scipy (a virtual environment's site
  is not seen by an embedded interpreter, which starts as the base installation).

`host_environment` computes these settings; `describe` prints them (``nibble env``).
"""

from __future__ import annotations

import os
import sys
import sysconfig
from pathlib import Path

#: Packages the units import at FMU run time.
RUNTIME_PACKAGES = ("numpy", "scipy")


class HostEnvironmentError(RuntimeError):
    """This Python cannot serve a non-Python host (no shared libpython, missing package)."""


def libpython_path() -> Path:
    """Absolute path of the shared libpython of the running interpreter.

    Raises HostEnvironmentError when the interpreter is not built with ``--enable-shared``
    or its library cannot be found.
    """
    config = sysconfig.get_config_vars()
    version = f"{sys.version_info.major}.{sys.version_info.minor}"
    if not config.get("Py_ENABLE_SHARED"):
        raise HostEnvironmentError(
            f"Python {sys.version.split()[0]} at {sys.executable} is built without --enable-shared: "
            "there is no libpython to preload into a non-Python host. Rebuild it shared "
            "(pyenv: PYTHON_CONFIGURE_OPTS=--enable-shared pyenv install ...) and rebuild the FMUs with it."
        )
    names = [n for n in (config.get("INSTSONAME"), config.get("LDLIBRARY")) if n]
    directories = [d for d in (config.get("LIBDIR"), str(Path(sys.base_prefix) / "lib")) if d]
    for directory in directories:
        for name in names:
            candidate = Path(directory) / name
            if candidate.is_file():
                return candidate.resolve() if candidate.is_symlink() else candidate
    raise HostEnvironmentError(
        f"libpython{version} not found: looked for {', '.join(names)} in {', '.join(directories)}"
    )


def runtime_site_dirs() -> list[Path]:
    """The directories from which the units' run-time packages are imported here, in order."""
    import importlib.util

    directories: list[Path] = []
    for package in RUNTIME_PACKAGES:
        spec = importlib.util.find_spec(package)
        if spec is None or spec.origin is None:
            raise HostEnvironmentError(f"{package} is not importable in {sys.executable}; the FMUs need it")
        site = Path(spec.origin).resolve().parent.parent  # <site>/<package>/__init__.py
        if site not in directories:
            directories.append(site)
    return directories


def host_environment() -> dict[str, str]:
    """Environment variables a non-Python FMI host needs for this project's FMUs on this machine.

    Keys: LD_PRELOAD, PYTHONHOME, PYTHONPATH. Merge them with `merged_environment` rather
    than overwriting an existing LD_PRELOAD or PYTHONPATH.
    """
    home = (
        sys.base_prefix
        if sys.base_prefix == sys.base_exec_prefix
        else (f"{sys.base_prefix}{os.pathsep}{sys.base_exec_prefix}")
    )
    return {
        "LD_PRELOAD": str(libpython_path()),
        "PYTHONHOME": home,
        "PYTHONPATH": os.pathsep.join(str(d) for d in runtime_site_dirs()),
    }


def merged_environment(base: dict[str, str] | None = None) -> dict[str, str]:
    """`base` (default os.environ) with `host_environment` put in front of what it already has."""
    env = dict(os.environ if base is None else base)
    for key, value in host_environment().items():
        previous = env.get(key)
        if key == "PYTHONHOME" or not previous:
            env[key] = value
        elif key == "LD_PRELOAD":  # the loader accepts space- or colon-separated lists
            env[key] = f"{value} {previous}"
        else:
            env[key] = f"{value}{os.pathsep}{previous}"
    return env


def describe() -> str:
    """Readable text: what a non-Python host needs and the exact settings for this machine."""
    lines = [
        "The FMUs of this project are pythonfmu FMUs: their binaries run Python code.",
        f"They were built for Python {sys.version.split()[0]} ({sys.base_prefix}).",
        "",
        "A Python host (FMPy, the nibble master, libcosimpy, ecospy) needs nothing more than numpy and",
        "scipy importable in its interpreter.",
        "",
    ]
    try:
        env = host_environment()
    except HostEnvironmentError as error:
        lines += ["A non-Python (C/C++) host cannot run them with this Python:", f"  {error}"]
        return "\n".join(lines) + "\n"
    lines += [
        "A non-Python (C/C++) host, e.g. the ecos CLI or a program on libcosim's C API, needs:",
        "",
    ]
    lines += [f"  export {key}={_shell_quote(value)}" for key, value in env.items()]
    lines += [
        "",
        "LD_PRELOAD loads the interpreter (without it the host crashes when it instantiates the FMU);",
        "PYTHONHOME points it at its standard library; PYTHONPATH makes numpy and scipy importable.",
        "A host that loads several of the FMUs should start that interpreter itself before loading them",
        "(Py_InitializeEx(0), then PyEval_SaveThread): each FMU otherwise starts and stops Python on its",
        "own, which can corrupt the heap (docs/THIRD_PARTY_TOOLS.md, Known problems).",
    ]
    return "\n".join(lines) + "\n"


def _shell_quote(value: str) -> str:
    import shlex

    return shlex.quote(value)


if __name__ == "__main__":
    print(describe(), end="")
