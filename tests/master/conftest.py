"""The toy two-mass system of the master tests, built once per session."""

from pathlib import Path

import pytest
from toy_support import toy


@pytest.fixture(scope="session")
def toy_fmus(tmp_path_factory) -> dict[str, Path]:
    return toy.build_toy_fmus(tmp_path_factory.mktemp("toy_fmus"))
