"""The command starts fast: its parser is built without the heavy libraries (scipy, Dask,
matplotlib, sympy, the engines), which are imported where they are used. What that saves in time
is measured by ``nibble bench --startup`` (results/STARTUP.md), not asserted here."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]

#: Imported only by the commands that use them.
HEAVY = ("scipy", "dask", "distributed", "matplotlib", "sympy", "libcosimpy", "ecospy", "tqdm")


def _modules_after(code: str) -> set[str]:
    """Top-level packages imported in a fresh interpreter after ``code``."""
    probe = f"import json, sys\n{code}\nprint(json.dumps(sorted({{m.split('.')[0] for m in sys.modules}})))"
    done = subprocess.run(
        [sys.executable, "-c", probe], capture_output=True, text=True, cwd=REPO, timeout=120, check=True
    )
    return set(json.loads(done.stdout.splitlines()[-1]))


@pytest.mark.subprocess
def test_the_command_line_parser_imports_no_heavy_library():
    loaded = _modules_after("import nibble.cli\nnibble.cli.build_parser()")
    assert not loaded & set(HEAVY), sorted(loaded & set(HEAVY))


def test_the_unit_constants_are_scipys_to_the_bit():
    """mph, lbf and the degree without importing scipy.constants: the same float, so no value
    derived from them (a default in a declarations table, a generated C constant) changes."""
    import scipy.constants

    from fmus.common.tables import degree, lbf, mph

    assert (mph, lbf, degree) == (scipy.constants.mph, scipy.constants.lbf, scipy.constants.degree)
