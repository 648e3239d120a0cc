"""Each unit's sympy derivation and the code generated from it, once per test process.

A derivation with its common-subexpression elimination takes seconds (the suspension's, with its
generated Python, ~20 s), and the tests of the generated Python, of the generated C and of the
unit's mechanics read the same one. Those tests carry ``same_derivation(package)``, one xdist
group per unit: with ``--dist loadgroup`` (make test) one worker runs them all and derives the
unit once."""

from __future__ import annotations

import functools
import importlib
from typing import Any

import pytest


def _derive_module(package: str) -> Any:
    return importlib.import_module(f"{package}.derive")


@functools.cache
def derivation(package: str) -> Any:
    """``<package>.derive.derive()``: the unit's symbolic model (read, never changed, by its users)."""
    return _derive_module(package).derive()


@functools.cache
def python_source(package: str) -> str:
    """The text of ``<package>/generated.py`` as the derivation writes it now."""
    module = _derive_module(package)
    generate = getattr(module, "generate", None) or module.generate_source
    return generate(derivation(package))


@functools.cache
def c_unit(package: str) -> Any:
    """The unit's C (``codegen_c.CUnit``) as its derive.py generates it now."""
    return _derive_module(package).c_unit(derivation(package))


def same_derivation(package: str) -> pytest.MarkDecorator:
    """The xdist group of the tests that read ``package``'s derivation (module docstring)."""
    return pytest.mark.xdist_group(f"derivation-{package}")
