"""The coupling schemes are listed once, in master.algorithms.ALGORITHMS: the command line offers
exactly them, the names the product defaults to are registered, and no module holds a list of
their names of its own."""

from __future__ import annotations

import argparse
import ast
from pathlib import Path

import pytest

from master.algorithms import ALGORITHMS, DEFAULT_ALGORITHM
from nibble import defaults
from nibble.cli import build_parser
from nibble.engines import SCHEME

ROOT = Path(__file__).resolve().parents[2]


def _choices(command: str) -> list[str]:
    parser = build_parser()
    commands = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    sub = commands.choices[command]
    return list(next(a for a in sub._actions if "--algorithm" in a.option_strings).choices)


@pytest.mark.parametrize("command", ["run", "sweep"])
def test_the_command_line_offers_the_registered_schemes(command):
    assert _choices(command) == list(ALGORITHMS)


def test_the_names_the_product_uses_are_registered():
    assert defaults.ALGORITHM == DEFAULT_ALGORITHM in ALGORITHMS
    assert SCHEME in ALGORITHMS
    assert all(a.description and a.title for a in ALGORITHMS.values())


def _name_lists(path: Path) -> list[int]:
    """Lines of the literal lists, tuples, sets and dicts (nested ones included) that name two or
    more registered schemes."""
    found = []
    for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
        if isinstance(node, (ast.List, ast.Tuple, ast.Set, ast.Dict)):
            names = {c.value for c in ast.walk(node) if isinstance(c, ast.Constant) and c.value in ALGORITHMS}
            if len(names) >= 2:
                found.append(node.lineno)
    return found


def test_no_module_lists_the_schemes_but_the_registry():
    registry = ROOT / "master" / "algorithms.py"
    lists = {
        str(path.relative_to(ROOT)): lines
        for layer in ("master", "nibble")
        for path in sorted((ROOT / layer).rglob("*.py"))
        if path != registry and (lines := _name_lists(path))
    }
    assert lists == {}
    assert _name_lists(registry)  # the check sees the registry's own list


def test_the_check_sees_a_list_of_names(tmp_path):
    module = tmp_path / "m.py"
    module.write_text('SCHEMES = (("gauss-seidel", "constant"), ("jacobi", "linear"))\nX = ["jacobi", "x"]\n')
    assert _name_lists(module) == [1]
