"""pythonfmu 0.7.0's abort at process exit, and the guard against it (Linux).

A standalone module (standard library only): the units' adapter (:mod:`.slave`) calls
:func:`guard_export_layer_exit` in every ``fmi2Instantiate``, and a pythonfmu FMU built outside
the units (the master's toy FMUs in the tests) can ship this file as a project file and do the
same. Cause, evidence and measurements: docs/THIRD_PARTY_TOOLS.md, "Process exit".
"""

from __future__ import annotations

import ctypes
import os
import sys
from pathlib import Path

# The binaries whose exit is already guarded in this process (resolved paths).
_GUARDED_LIBRARIES: set[str] = set()


def guard_export_layer_exit(resources: str | None) -> list[str]:
    """Make the exit of this process safe for the FMU binary next to ``resources`` (Linux).

    pythonfmu 0.7.0's export layer releases its interpreter guard twice at process exit (its
    static destructor, then ``onLibraryUnload``), which corrupts the heap and aborts the process.
    This registers the binary's own ``finalizePythonInterpreter`` with ``__cxa_atexit`` so that it
    runs first and the other two find nothing to release; the binary is pinned (``RTLD_NODELETE``)
    so the handler stays mapped. Cause, evidence and measurements: docs/THIRD_PARTY_TOOLS.md,
    "Process exit".

    Returns the libraries guarded by this call (none when already guarded, not loaded, or on
    any error: it never raises, since an exception must not reach pythonfmu).
    """
    guarded: list[str] = []
    if resources is None or not sys.platform.startswith("linux"):
        return guarded
    try:
        libraries = sorted((Path(resources).parent / "binaries" / "linux64").glob("*.so"))
        for library in libraries:
            path = str(library.resolve())
            if path not in _GUARDED_LIBRARIES and _register_exit_handler(path):
                _GUARDED_LIBRARIES.add(path)
                guarded.append(path)
    except Exception:  # noqa: BLE001 - the exit then stays as unsafe as without the guard
        pass
    return guarded


def _register_exit_handler(path: str) -> bool:
    """Pin the loaded library ``path`` and register its ``finalizePythonInterpreter`` at exit."""
    try:
        library = ctypes.CDLL(path, mode=os.RTLD_NOW | os.RTLD_NOLOAD | os.RTLD_NODELETE)
        finalize = ctypes.cast(library["finalizePythonInterpreter"], ctypes.c_void_p)
    except (OSError, AttributeError):
        return False  # not loaded in this process, or not pythonfmu's export layer
    cxa_atexit = ctypes.CDLL(None)["__cxa_atexit"]
    cxa_atexit.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p]
    cxa_atexit.restype = ctypes.c_int
    return cxa_atexit(finalize, None, None) == 0
