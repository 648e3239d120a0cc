"""The suite's own scheduling on xdist workers (tests/conftest.py): a module fixture is made on
one worker only, as each one can take seconds (a set of reference runs, a derivation)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
from worker_groups import module_fixtures_of_its_own


def test_the_tests_of_a_module_fixture_share_one_worker_group(request):
    groups: dict[str, set[str]] = {}
    checked = 0
    for item in request.session.items:
        for fixture in module_fixtures_of_its_own(item):
            names = {m.args[0] for m in item.iter_markers("xdist_group")}
            assert names, f"{item.nodeid} uses the module fixture {fixture} and has no worker group"
            groups.setdefault(f"{item.module.__name__}.{fixture}", set()).update(names)
            checked += 1
    assert checked, "no test with a module fixture collected (this module has one)"
    # each fixture's tests in one group, unless a derivation's group already holds some
    split = {
        f: g for f, g in groups.items() if len(g) > 1 and not any(n.startswith("derivation-") for n in g)
    }
    assert not split, split


@pytest.fixture(scope="module")
def one_per_worker() -> int:
    return 1


def test_this_module_fixtures_test_is_in_this_modules_group(request, one_per_worker):
    names = {m.args[0] for m in request.node.iter_markers("xdist_group")}
    assert one_per_worker == 1 and names == {"tests/common/test_worker_groups.py"}


@pytest.mark.subprocess
def test_a_run_without_xdist_collects_the_grouped_tests(tmp_path):
    """``-p no:xdist`` (one process, e.g. under a debugger): the group marker the conftest adds is
    declared in the project's own configuration, so ``--strict-markers`` does not refuse it."""
    done = subprocess.run(
        [sys.executable, "-m", "pytest", "-p", "no:xdist", "-p", "no:randomly", "-p", "no:cacheprovider",
         "--collect-only", "-q", __file__],
        cwd=Path(__file__).resolve().parents[2], capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-2000:]
    assert "test_this_module_fixtures_test_is_in_this_modules_group" in done.stdout
