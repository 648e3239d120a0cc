"""The toy two-mass system of the master and engine tests (tests/master/toy/), loaded once."""

import importlib.util
from pathlib import Path


def _load_toy_system():
    path = Path(__file__).resolve().parent / "master" / "toy" / "toy_system.py"
    spec = importlib.util.spec_from_file_location("nibble_master_toy_system", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


toy = _load_toy_system()
