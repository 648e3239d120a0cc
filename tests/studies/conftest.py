"""The studies read dist/ (the default system, the unit FMUs): built from the current sources."""

from pathlib import Path

import pytest


@pytest.fixture(scope="session", autouse=True)
def _dist_is_built(built_dist: Path) -> Path:
    return built_dist
