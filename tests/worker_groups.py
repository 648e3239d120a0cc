"""Which tests share an xdist worker (tests/conftest.py, tests/common/test_worker_groups.py)."""

from __future__ import annotations

import pytest


def module_fixtures_of_its_own(item: pytest.Item) -> list[str]:
    """The module-scoped fixtures that ``item`` uses and its own module defines: each is made once
    per worker that runs one of their tests."""
    module = getattr(getattr(item, "module", None), "__name__", None)
    definitions = getattr(getattr(item, "_fixtureinfo", None), "name2fixturedefs", {})
    return [
        d.argname
        for defs in definitions.values()
        for d in defs
        if d.scope == "module" and getattr(d.func, "__module__", None) == module
    ]
